"""The landing task, version 1: every number of it (`LandingTask`), its start sampler and the pad-frame centre distance.

Every landing figure is measured on this task; a change to any number here is a new
`version`, and old figures keep the version they were measured on (write
`task.record()` into every JSON). The cameras look down from a stabilised gimbal
(nadir): "the pad is in view" means the whole pad lies inside the cone of half the
RGB camera's field of view (the widest sensor; its inscribed circle, so at any yaw),
seen from the UAV's centre. The LiDAR's scan pattern belongs to the renderer.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.rotations import as_matrix

Array = jax.Array

_START_TRIES = 16  # rejection-sampling candidates (each accepted with probability ~0.8 over a level sea)


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class LandingTask:
    """The landing task (../shared/DESIGN.md, "The landing task (version 1)"); SI units, angles in degrees."""

    version: int = 1
    pad_radius: float = 0.5  # the Nest's 1.0 m pad, marker at its centre
    start_distance: tuple[float, float] = (2.0, 8.0)  # horizontal, from the pad centre, any bearing
    start_height: tuple[float, float] = (6.0, 12.0)  # above mean sea level; at rest, random yaw
    physics_hz: float = 200.0
    controller_hz: float = 200.0
    decision_hz: float = 10.0  # policy decisions; every sensor rendered at each
    rgb_shape: tuple[int, int] = (64, 64)
    rgb_fov_deg: float = 90.0
    thermal_shape: tuple[int, int] = (32, 32)
    thermal_fov_deg: float = 60.0
    lidar_shape: tuple[int, int] = (16, 64)  # range image, rows x columns
    touchdown_vertical: float = 1.0  # m/s, relative to the pad, at first contact
    touchdown_horizontal: float = 0.5  # m/s
    upright_deg: float = 20.0  # tilt limit at the settle check
    settle_s: float = 2.0  # on the pad and upright this long after first contact
    lost_unseen_s: float = 5.0  # the marker out of every sensor's view for longer: lost
    lost_distance: float = 20.0  # m from the pad centre: lost
    timeout_s: float = 90.0  # no first contact by then: timed out

    def record(self) -> dict:
        """Every number of the task, for the JSON of any figure measured on it."""
        return dataclasses.asdict(self)


class StartPose(NamedTuple):
    """Where an episode starts: UAV position (3,) world, yaw (); at rest."""

    pos: Array
    yaw: Array


def pad_in_view(camera_pos: Array, pad_pos: Array, fov_deg: float, pad_radius: float) -> Array:
    """Whether the whole pad lies in a nadir camera's cone of half-angle fov/2 (the pad taken level)."""
    offset = pad_pos - camera_pos
    depth = -offset[2]
    reach = jnp.linalg.norm(offset[:2]) + pad_radius
    return (depth > 0) & (reach <= depth * math.tan(math.radians(fov_deg) / 2))


def sample_start(key: Array, task: LandingTask, pad_pos: Array) -> StartPose:
    """A start given the pad centre (3,), world: uniform over the part of the task's distance x height box from
    which the pad is in the RGB camera's view (`pad_in_view`), any bearing, any yaw.

    Rejection sampling over `_START_TRIES` candidates; if every one is out of view
    (probability < 1e-10 with the pad near 1 m above the sea), the last one's distance is
    cut to the largest in view (never below the task's minimum).
    """
    k_d, k_h, k_b, k_y = jax.random.split(key, 4)
    distance = jax.random.uniform(k_d, (_START_TRIES,), minval=task.start_distance[0], maxval=task.start_distance[1])
    height = jax.random.uniform(k_h, (_START_TRIES,), minval=task.start_height[0], maxval=task.start_height[1])
    bearing = jax.random.uniform(k_b, (), minval=-math.pi, maxval=math.pi)
    reach = (height - pad_pos[2]) * math.tan(math.radians(task.rgb_fov_deg) / 2) - task.pad_radius
    ok = distance <= reach
    first = jnp.argmax(ok)
    chosen = jnp.where(jnp.any(ok), first, _START_TRIES - 1)
    d = jnp.where(jnp.any(ok), distance[chosen], jnp.clip(reach[chosen], task.start_distance[0], distance[chosen]))
    pos = jnp.stack([pad_pos[0] + d * jnp.cos(bearing), pad_pos[1] + d * jnp.sin(bearing), height[chosen]])
    return StartPose(pos=pos, yaw=jax.random.uniform(k_y, (), minval=-math.pi, maxval=math.pi))


def to_pad_frame(points: Array, pad_pos: Array, pad_rot: Array) -> Array:
    """World points (..., 3) in the pad frame: origin at the top face's centre, z along the pad normal."""
    return (points - pad_pos) @ as_matrix(pad_rot)


def center_distance(uav_pos: Array, pad_pos: Array, pad_rot: Array) -> Array:
    """The UAV's centre to the pad centre, horizontally in the pad's frame, m (pad_rot: matrix or quaternion)."""
    return jnp.linalg.norm(to_pad_frame(uav_pos, pad_pos, pad_rot)[..., :2], axis=-1)


__all__ = ["LandingTask", "StartPose", "center_distance", "pad_in_view", "sample_start", "to_pad_frame"]
