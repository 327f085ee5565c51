"""The landers' interface (discrete actions -> twist commands) and the scripted reference lander on ground truth.

Actions (`ACTIONS`, index = action id): velocities in the UAV's heading frame (x along
its nose, y to port, z up; rotated into the world with the UAV's own estimated yaw,
since its cameras turn with it), m/s and rad/s; every action sets the whole twist, so
"descend" also stops any horizontal motion.

    0 hold             ( 0,    0,    0,   0  )
    1 forward / 2 back (+-1.0, 0,    0,   0  )   coarse approach
    3 left / 4 right   ( 0,   +-1.0, 0,   0  )
    5 forward_slow / 6 back_slow  (+-0.3, 0, 0, 0)   fine alignment
    7 left_slow / 8 right_slow    (0, +-0.3, 0, 0)
    9 descend          ( 0,    0,  -1.0,  0  )
   10 descend_slow     ( 0,    0,  -0.4,  0  )   flare and touchdown
   11 ascend           ( 0,    0,  +1.0,  0  )
   12 yaw_left / 13 yaw_right  (0, 0, 0, +-0.5)

Two reference landers share one guidance law (`guidance`: align, descend in a cone, flare):
the scripted lander (`scripted_lander`), the upper reference, feeds it the env's privileged
truth (`info["truth"]`), never available to a deployed policy; the classical sensor-based
lander (`sensor_lander`) feeds it what the observation shows: the heated marker's centroid
in the thermal image, the LiDAR's height and its own navigation velocity less the pad's (dead-reckoned low over the
pad, where the image no longer holds the whole marker; while the marker is out of the thermal camera's view higher
up, it heads for the vessel as the LiDAR sees it).
"""

from __future__ import annotations

import math
from typing import Mapping, NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.rendering import LidarSpec, RenderConfig
from nest_mjx.rotations import rpy_from_quat
from nest_mjx.uav.flight_controller import TwistCommand

#: (name, (vx, vy, vz, yaw rate)) per action id, heading frame (see the module docstring).
ACTIONS: tuple[tuple[str, tuple[float, float, float, float]], ...] = (
    ("hold", (0.0, 0.0, 0.0, 0.0)),
    ("forward", (1.0, 0.0, 0.0, 0.0)),
    ("back", (-1.0, 0.0, 0.0, 0.0)),
    ("left", (0.0, 1.0, 0.0, 0.0)),
    ("right", (0.0, -1.0, 0.0, 0.0)),
    ("forward_slow", (0.3, 0.0, 0.0, 0.0)),
    ("back_slow", (-0.3, 0.0, 0.0, 0.0)),
    ("left_slow", (0.0, 0.3, 0.0, 0.0)),
    ("right_slow", (0.0, -0.3, 0.0, 0.0)),
    ("descend", (0.0, 0.0, -1.0, 0.0)),
    ("descend_slow", (0.0, 0.0, -0.4, 0.0)),
    ("ascend", (0.0, 0.0, 1.0, 0.0)),
    ("yaw_left", (0.0, 0.0, 0.0, 0.5)),
    ("yaw_right", (0.0, 0.0, 0.0, -0.5)),
)
ACTION_IDS: dict[str, int] = {name: i for i, (name, _) in enumerate(ACTIONS)}
_TABLE = jnp.asarray([twist for _, twist in ACTIONS], jnp.float32)


def twist_command(action: jax.Array, yaw: jax.Array) -> TwistCommand:
    """The world-frame twist of a discrete action id (), given the UAV's estimated yaw () (rad)."""
    row = _TABLE[jnp.clip(jnp.asarray(action, jnp.int32), 0, len(ACTIONS) - 1)]
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    vel_xy = jnp.stack([c * row[0] - s * row[1], s * row[0] + c * row[1]])
    return TwistCommand(vel_xy=vel_xy, vel_z=row[2], yaw_rate=row[3])


# --- the scripted lander on ground truth ------------------------------------------------------
STAND_HEIGHT = 0.1  # m: the UAV's centre above the pad with its feet on it (QuadrotorParams feet)
LEAD_S = 0.6  # s: the offset is judged where it will be, given the relative velocity (the velocity loop's lag)
# m of predicted offset along an axis: coarse moves beyond, fine moves within; chosen by `bench/guidance_grid.py` on
# 1000 rough trials (bench/results/h100-guidance-grid: 0.1 lands 904 of 1000 inside a 0.05-0.5 grid, 0.5 722). A move
# comes only outside the alignment cone (0.15 m and more), so any switch up to 0.15 m, this one, makes every move coarse
FAST_BEYOND = 0.1
FLARE_HEIGHT = 1.0  # m of feet above the pad: below it, descend slowly
TOUCHDOWN_LIMIT = 0.8  # m/s: descend slowly only while its speed plus the pad's climb rate stay below this
COMMIT_HEIGHT = 0.1  # m of feet above the pad: below it, over the pad's middle, the descent is no longer given up
COMMIT_RADIUS = 0.3  # m from the pad centre within which a commit holds (feet ~0.2 m out: all on the 0.5 m pad)
PRESS_HEIGHT = 0.06  # m of feet above the pad: below it, committed, the fast descent presses the feet down


def _axis_move(offset: jax.Array, fast: str, slow: str, back_fast: str, back_slow: str,
               fast_beyond: float | jax.Array) -> jax.Array:
    big = jnp.abs(offset) > fast_beyond
    return jnp.where(offset > 0, jnp.where(big, ACTION_IDS[fast], ACTION_IDS[slow]),
                     jnp.where(big, ACTION_IDS[back_fast], ACTION_IDS[back_slow]))


def guidance(offset: jax.Array, rel_vel: jax.Array, height: jax.Array, pad_climb: jax.Array,
             fast_beyond: float | jax.Array = FAST_BEYOND) -> jax.Array:
    """The action id () for a pad at horizontal `offset` (2,) from the UAV, closing at -`rel_vel` (2,) (heading frame),
    the feet `height` () above it, the pad climbing at `pad_climb` () m/s; coarse moves beyond `fast_beyond` m of
    predicted offset along the axis (`bench/guidance_grid.py` scores other values).

    Move over the pad (the axis with the larger predicted offset first, coarse far away,
    fine near, which only a switch above the cone's 0.15 m leaves), descend once within a
    cone of tolerance (0.15 m + 10 % of the height), fast
    down to `FLARE_HEIGHT` and slowly below it, holding instead while the pad climbs so
    fast that a slow descent would touch down harder than `TOUCHDOWN_LIMIT`. Within
    `COMMIT_HEIGHT` over the pad's middle, and on the pad, it commits: it descends whatever
    the pad does, fast within `PRESS_HEIGHT`, so that the rotors' thrust falls and the feet
    carry the UAV's weight, which the flight controller's land detector needs to spool
    down. Measured on the rough paper trials (CPU, SAC deck): a move command there tilts
    a UAV standing on one foot in the wind and lifts it off, and the slow descent presses
    too lightly on a heaving pad for the detector.
    """
    predicted = offset - LEAD_S * rel_vel
    tolerance = 0.15 + 0.1 * jnp.maximum(height, 0.0)
    aligned = jnp.all(jnp.abs(predicted) <= tolerance)
    along_x = jnp.abs(predicted[0]) >= jnp.abs(predicted[1])
    move = jnp.where(
        along_x,
        _axis_move(predicted[0], "forward", "forward_slow", "back", "back_slow", fast_beyond),
        _axis_move(predicted[1], "left", "left_slow", "right", "right_slow", fast_beyond),
    )
    slow_ok = -ACTIONS[ACTION_IDS["descend_slow"]][1][2] + jnp.maximum(pad_climb, 0.0) < TOUCHDOWN_LIMIT
    down = jnp.where(height > FLARE_HEIGHT, ACTION_IDS["descend"],
                     jnp.where(slow_ok, ACTION_IDS["descend_slow"], ACTION_IDS["hold"]))
    committed = (height < 0.03) | ((height < COMMIT_HEIGHT) & (jnp.linalg.norm(offset) < COMMIT_RADIUS))
    press = jnp.where(height < PRESS_HEIGHT, ACTION_IDS["descend"], ACTION_IDS["descend_slow"])
    return jnp.where(committed, press, jnp.where(aligned, down, move)).astype(jnp.int32)


def scripted_lander(truth: Mapping[str, jax.Array], fast_beyond: float | jax.Array = FAST_BEYOND) -> jax.Array:
    """One env's action id () from the env's truth (`pad_offset`, `rel_vel` in the heading frame, `pad_vel` world)."""
    offset = truth["pad_offset"]
    return guidance(offset[:2], truth["rel_vel"][:2], -offset[2] - STAND_HEIGHT, truth["pad_vel"][2], fast_beyond)


# --- the classical sensor-based lander -------------------------------------------------------
HOT = 0.7  # thermal display level of the heated border (48 C on the -10..60 C span is 0.83; sea, hull, pad < 0.6)
VELOCITY_SMOOTHING = 0.3  # share of each new finite-difference measurement in the pad's filtered velocity
SOLID_ABOVE_SEA = 0.6  # m above the deepest LiDAR return that counts as the vessel (its deck stands ~0.9 m up)
#: s of flight on a dead-reckoned offset before it counts as stale (then, low, the lander climbs to look again): about
#: the final blind descent's length (0.34 m at 0.4 m/s) with a margin, and half the pad's sway period. Chosen, not tuned.
DEAD_RECKON_S = 1.5


class SensorLanderMemory(NamedTuple):
    """What the sensor-based lander remembers between decisions."""

    offset: jax.Array  # (2,) m heading frame: the marker's offset, measured or (below the full view) dead-reckoned
    height: jax.Array  # () m, feet above what the LiDAR sees below
    pad_vel: jax.Array  # (2,) m/s world: the pad's horizontal velocity, filtered from the marker's motion
    uav_vel: jax.Array  # (2,) m/s world: the UAV's own velocity (navigation estimate) at the last decision
    unseen_s: jax.Array  # () s since the marker was last measured (0: at the last decision; inf: never)


def sensor_lander_init() -> SensorLanderMemory:
    """Nothing seen yet."""
    return SensorLanderMemory(jnp.zeros(2), jnp.zeros(()), jnp.zeros(2), jnp.zeros(2), jnp.full((), jnp.inf))


def marker_offset(thermal: jax.Array, height: jax.Array, fov_deg: float,
                  border_half_side: float) -> tuple[jax.Array, jax.Array]:
    """(found (), offset (2,) heading frame m): the centre of the hot square border (outer half side
    `border_half_side`, m) in a nadir thermal image, back-projected to the ground `height` below (row 0 toward the
    nose, column 0 to port).

    The centre is the hot pixels' centroid while the border lies inside the image. Low over the pad the border runs
    off the image (all of it below a camera height of `border_half_side` / tan(fov / 2), 0.44 m for task v1): the
    centroid of what is left is pulled toward the image centre, so a lander would think itself over the middle while
    it is not. Along an axis where the border runs off one side only, the centre is half a border from its edge
    still in view instead; off both sides, the centroid again.
    """
    size = thermal.shape[0]
    weight = jnp.maximum(thermal - HOT, 0.0)
    total = jnp.sum(weight)
    centre = jnp.arange(size) + 0.5
    focal = 0.5 * size / jnp.tan(jnp.deg2rad(0.5 * fov_deg))
    half_px = border_half_side * focal / jnp.maximum(height, 1e-3)

    def along(profile: jax.Array) -> jax.Array:
        """The border's centre (continuous pixel coordinate) along one image axis, from the hot weight per line."""
        centroid = jnp.sum(profile * centre) / jnp.maximum(total, 1e-9)
        hot = profile > 0.0
        first, last = jnp.argmax(hot), size - 1 - jnp.argmax(hot[::-1])
        from_far_edge = jnp.where(hot[0], last + 1.0 - half_px, first + half_px)  # the edge in view, less half a border
        return jnp.where(hot[0] != hot[-1], from_far_edge, centroid)

    row, col = along(weight.sum(axis=1)), along(weight.sum(axis=0))
    offset = jnp.stack([0.5 * size - row, 0.5 * size - col]) / focal * height
    return total > 0.0, offset


def vessel_offset(lidar: jax.Array, spec: LidarSpec) -> tuple[jax.Array, jax.Array]:
    """(found (), offset (2,) heading frame m): the centroid of the LiDAR returns that stand `SOLID_ABOVE_SEA` above
    the deepest return (the sea), i.e. the vessel and its Nest, from the range image (rings, azimuths)."""
    theta = jnp.asarray(spec.off_nadir(), jnp.float32)[:, None]
    phi = 2.0 * jnp.pi * jnp.arange(spec.azimuths)[None, :] / spec.azimuths
    returned = lidar > 0.0
    drop = lidar * jnp.cos(theta)
    floor = jnp.max(jnp.where(returned, drop, -jnp.inf))
    weight = (returned & (drop < floor - SOLID_ABOVE_SEA)).astype(jnp.float32)
    reach = lidar * jnp.sin(theta)
    xy = jnp.stack([jnp.sum(weight * reach * jnp.cos(phi)), jnp.sum(weight * reach * jnp.sin(phi))])
    return jnp.sum(weight) >= 3.0, xy / jnp.maximum(jnp.sum(weight), 1.0)


def full_view_height(render: RenderConfig) -> float:
    """Camera height (m) above the pad below which the thermal image can no longer hold the whole heated border."""
    return render.marker.border_half_side / math.tan(math.radians(0.5 * render.thermal.fov_deg))


def world_to_heading(yaw: jax.Array) -> jax.Array:
    """The (2, 2) rotation of a horizontal world vector into the heading frame of a UAV at `yaw` (rad): x along the
    nose, y to port."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    return jnp.array([[c, s], [-s, c]])


def sensor_lander(
    obs: Mapping[str, jax.Array], memory: SensorLanderMemory, dt: float, render: RenderConfig,
    fast_beyond: float | jax.Array = FAST_BEYOND,
) -> tuple[jax.Array, SensorLanderMemory]:
    """One env's action id () and memory from its observation alone, `dt` s after the last (`fast_beyond`: its
    guidance's switch to coarse moves, m).

    The marker's centre in the thermal image (`marker_offset`) at the height the LiDAR's
    innermost ring gives (median return; the last height without one). The relative
    velocity is the UAV's own (its navigation estimate, `obs["nav"]`) less the pad's, and
    the pad's is filtered from successive marker offsets (their change is the relative
    motion over the interval), so the UAV's own manoeuvres show at once and the marker's
    noise only in the pad's slower sway. Below `full_view_height` the image holds only
    parts of the border, whose centre it cannot place (traced on the paper trials: the
    estimate jumped by up to 0.4 m there, and the marker was lost over the pad's middle,
    where the lander used to hover, lift off and drift away with the vessel), so it is not
    measured there. Unmeasured, the offset is dead-reckoned from the last measurement with
    that relative velocity for `DEAD_RECKON_S` (and on, once within `COMMIT_HEIGHT` of
    what is below), and `guidance` flies on it: the final descent and the touchdown. Once
    the reckoning is stale, below `FLARE_HEIGHT` it climbs to look again; higher up (or
    with the marker never seen, or the camera dropped) it heads for the vessel the LiDAR
    sees (`vessel_offset`); with neither, it holds.
    """
    ring = obs["lidar"][0]
    lidar_height = jnp.nanmedian(jnp.where(ring > 0.0, ring, jnp.nan)) - STAND_HEIGHT
    height = jnp.where(jnp.isfinite(lidar_height), lidar_height, memory.height)
    camera = height + STAND_HEIGHT
    found, offset = marker_offset(obs["thermal"], camera, render.thermal.fov_deg, render.marker.border_half_side)
    measured = found & (obs["mask"][1] > 0.0) & (camera >= full_view_height(render))
    to_heading = world_to_heading(rpy_from_quat(obs["nav"][6:10])[2])
    uav_vel = obs["nav"][3:5]
    closing = (memory.offset - offset) / dt  # the offset shrinks at the relative velocity (heading frame)
    pad_measured = 0.5 * (memory.uav_vel + uav_vel) - to_heading.T @ closing  # over the interval just flown
    pad_vel = jnp.where(measured & (memory.unseen_s == 0.0), memory.pad_vel + VELOCITY_SMOOTHING * (pad_measured - memory.pad_vel),
                        memory.pad_vel)
    rel_vel = to_heading @ (uav_vel - pad_vel)
    unseen_s = jnp.where(measured, 0.0, memory.unseen_s + dt)
    offset = jnp.where(measured, offset, memory.offset - rel_vel * dt)
    reckoned = ~measured & ((unseen_s <= DEAD_RECKON_S) | (jnp.isfinite(unseen_s) & (height < COMMIT_HEIGHT)))
    vessel_found, vessel = vessel_offset(obs["lidar"], render.lidar)
    toward_vessel = jnp.where(vessel_found, guidance(vessel, jnp.zeros(2), height, jnp.zeros(()), fast_beyond),
                              ACTION_IDS["hold"])
    look_again = jnp.where(height < FLARE_HEIGHT, ACTION_IDS["ascend"], toward_vessel)
    action = jnp.where(measured | reckoned, guidance(offset, rel_vel, height, jnp.zeros(()), fast_beyond), look_again)
    memory = SensorLanderMemory(jnp.where(measured | reckoned, offset, memory.offset), height, pad_vel, uav_vel, unseen_s)
    return action.astype(jnp.int32), memory


__all__ = [
    "ACTIONS",
    "ACTION_IDS",
    "DEAD_RECKON_S",
    "STAND_HEIGHT",
    "SensorLanderMemory",
    "full_view_height",
    "guidance",
    "marker_offset",
    "scripted_lander",
    "sensor_lander",
    "sensor_lander_init",
    "vessel_offset",
    "twist_command",
    "world_to_heading",
]
