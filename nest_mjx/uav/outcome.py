"""How a landing episode ends: the outcome codes, the ground truth they are judged on, and the monitor that judges.

Call `monitor_update` at every physics step (it is cheap), so that first contact and the
touchdown speed are caught at the step they happen. Rules (`LandingTask`), first match wins:
1. crashed_water: any check point (`UavLayout.check_points`) below the local wave surface;
2. crashed_hull: any check point inside the hull's box (`hull_strike`);
3. crashed_touchdown: at first contact (any foot within `CONTACT_TOL` of the pad's top
   face, over the pad), the speed relative to the pad exceeds the limits along the pad
   normal or across it; or, `settle_s` after first contact, not every foot is touching
   the pad or the UAV tilts more than `upright_deg` from world up;
4. landed: `settle_s` after first contact, every foot touching and upright;
5. lost (before first contact): the marker unseen for over `lost_unseen_s`, or the UAV
   over `lost_distance` from the pad centre;
6. timed_out: no first contact by `timeout_s`.
An outcome, once decided, stays; `center_distance` (pad frame, at the settle check),
`settle` (the feet touching the pad and the tilt there: which part of rule 3 failed) and
`mission_time` (start to first contact) are recorded with it.
"""

from __future__ import annotations

import enum
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.rotations import as_matrix, tilt
from nest_mjx.uav.task import LandingTask, center_distance, to_pad_frame

Array = jax.Array

CONTACT_TOL = 0.005  # m: a foot whose lowest point is this close to the pad's top face touches it


class LandingOutcome(enum.IntEnum):
    """Outcome codes (int32 in JAX arrays); FLYING while undecided."""

    FLYING = 0
    LANDED = 1
    CRASHED_WATER = 2
    CRASHED_HULL = 3
    CRASHED_TOUCHDOWN = 4
    LOST = 5
    TIMED_OUT = 6


class LandingTruth(NamedTuple):
    """Ground truth at one instant, from the simulator (scoring only: never in an observation)."""

    time: Array  # () s since the episode's start
    uav_pos: Array  # (3,) world
    uav_vel: Array  # (3,) world
    uav_quat: Array  # (4,)
    pad_pos: Array  # (3,) centre of the pad's top face (`UavLayout.pad_pose`)
    pad_rot: Array  # (3, 3) or (4,): the pad frame
    pad_vel: Array  # (3,) world velocity of the pad centre (`UavLayout.pad_velocity`)
    feet: Array  # (4, 3) world foot-sphere centres
    water_clearance: Array  # () lowest check point's height above the local wave surface, m
    hull_strike: Array  # () bool (`hull_strike`)
    marker_seen: Array  # () bool: the marker is in some sensor's view this instant


class LandingMonitor(NamedTuple):
    """The episode's verdict so far."""

    outcome: Array  # () int32, a LandingOutcome
    contact_time: Array  # () s of first contact, inf before
    last_seen: Array  # () s the marker was last seen
    touchdown_speed: Array  # (2,) speed relative to the pad at first contact: along the normal, across it
    center_distance: Array  # () m, nan until the settle check
    settle: Array  # (2,) at the settle check: feet touching the pad (of 4), tilt from world up (rad); nan before
    mission_time: Array  # () s, start to first contact, nan before


def monitor_init() -> LandingMonitor:
    """An episode just started (the marker counts as seen at t = 0: the start puts the pad in view)."""
    nan = jnp.asarray(jnp.nan, jnp.float32)
    return LandingMonitor(
        outcome=jnp.asarray(LandingOutcome.FLYING, jnp.int32),
        contact_time=jnp.asarray(jnp.inf, jnp.float32),
        last_seen=jnp.zeros((), jnp.float32),
        touchdown_speed=jnp.full(2, jnp.nan, jnp.float32),
        center_distance=nan,
        settle=jnp.full(2, jnp.nan, jnp.float32),
        mission_time=nan,
    )


def feet_touching(feet: Array, pad_pos: Array, pad_rot: Array, task: LandingTask, foot_radius: float) -> Array:
    """(4,) bool: each foot over the pad with its lowest point within `CONTACT_TOL` of the top face."""
    local = to_pad_frame(feet, pad_pos, pad_rot)
    over = jnp.linalg.norm(local[:, :2], axis=1) <= task.pad_radius
    return over & (local[:, 2] - foot_radius <= CONTACT_TOL)


def hull_strike(points: Array, hull_pos: Array, hull_rot: Array, half_length: float, half_beam: float, deck_z: float) -> Array:
    """() bool: any world point (n, 3) inside the hull's box (hull frame: |x| <= half_length, |y| <= half_beam, z <= deck_z).

    A box over the catamaran's demihulls and cross-deck, from the deck down (the water
    check catches what is below the surface); the Nest and the pad stand above it.
    """
    local = (points - hull_pos) @ as_matrix(hull_rot)
    inside = (jnp.abs(local[:, 0]) <= half_length) & (jnp.abs(local[:, 1]) <= half_beam) & (local[:, 2] <= deck_z)
    return jnp.any(inside)


def monitor_update(monitor: LandingMonitor, truth: LandingTruth, task: LandingTask, foot_radius: float) -> LandingMonitor:
    """The verdict after one more instant of ground truth (rules in the module docstring)."""
    touching = feet_touching(truth.feet, truth.pad_pos, truth.pad_rot, task, foot_radius)
    first = jnp.any(touching) & jnp.isinf(monitor.contact_time)
    normal = as_matrix(truth.pad_rot)[:, 2]
    rel = truth.uav_vel - truth.pad_vel
    along = rel @ normal
    speed = jnp.stack([jnp.abs(along), jnp.linalg.norm(rel - along * normal)])
    hard = first & ((speed[0] > task.touchdown_vertical) | (speed[1] > task.touchdown_horizontal))
    contact_time = jnp.where(first, truth.time, monitor.contact_time)
    last_seen = jnp.where(truth.marker_seen, truth.time, monitor.last_seen)
    settled = truth.time >= contact_time + task.settle_s - 1e-4
    uav_tilt = tilt(truth.uav_quat)
    upright = uav_tilt < math.radians(task.upright_deg)
    flying = jnp.isinf(contact_time)
    far = jnp.linalg.norm(truth.uav_pos - truth.pad_pos) > task.lost_distance
    lost = flying & ((truth.time - last_seen > task.lost_unseen_s) | far)
    code = jnp.select(
        [
            truth.water_clearance < 0.0,
            truth.hull_strike,
            hard,
            settled & ~(jnp.all(touching) & upright),
            settled,
            lost,
            flying & (truth.time >= task.timeout_s),
        ],
        [int(c) for c in (LandingOutcome.CRASHED_WATER, LandingOutcome.CRASHED_HULL, LandingOutcome.CRASHED_TOUCHDOWN,
                          LandingOutcome.CRASHED_TOUCHDOWN, LandingOutcome.LANDED, LandingOutcome.LOST,
                          LandingOutcome.TIMED_OUT)],
        int(LandingOutcome.FLYING),
    ).astype(jnp.int32)
    undecided = monitor.outcome == LandingOutcome.FLYING
    decided_now = undecided & (code != LandingOutcome.FLYING)
    keep = lambda new, old: jnp.where(undecided, new, old)  # noqa: E731
    return LandingMonitor(
        outcome=keep(code, monitor.outcome),
        contact_time=keep(contact_time, monitor.contact_time),
        last_seen=keep(last_seen, monitor.last_seen),
        touchdown_speed=jnp.where(undecided & first, speed, monitor.touchdown_speed),
        center_distance=jnp.where(
            decided_now & settled, center_distance(truth.uav_pos, truth.pad_pos, truth.pad_rot), monitor.center_distance
        ),
        settle=jnp.where(decided_now & settled, jnp.stack([jnp.sum(touching).astype(jnp.float32), uav_tilt]),
                         monitor.settle),
        mission_time=keep(jnp.where(flying, jnp.nan, contact_time), monitor.mission_time),
    )


__all__ = [
    "CONTACT_TOL",
    "LandingMonitor",
    "LandingOutcome",
    "LandingTruth",
    "feet_touching",
    "hull_strike",
    "monitor_init",
    "monitor_update",
]
