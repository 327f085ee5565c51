"""Low-level control layers of the paper, as pure functions on explicit state.

* The platform setpoint integrator: roll- and pitch-rate commands (the stabiliser's
  action, in [-1, 1] times `max_rate`) are integrated into a deck-relative (roll, pitch)
  setpoint; with the heave setpoint it is projected onto the 3-RPU workspace (tilt has
  priority over heave) and the projected value is what is stored, so the integrator can
  never wind up past the workspace edge (anti-windup).
* The heave layer: a PI loop on the platform's vertical velocity, estimated from the
  vessel IMU (gravity-removed vertical specific force, integrated through a leaky
  integrator, after the accelerometer's offset is taken out: a slow mean of the same reading,
  as the vessel's own vertical acceleration averages to zero), plus a centering term toward
  mid-stroke. The leak alone bounds a bias b's velocity at tau b, not at zero: the loop then
  parked the heave at -heave_gain tau centering_tau b (2.4 s^2 b: 71 mm per 3 mg sigma), at a
  stroke end for ~15 % of the IMUs.
* The USV position hold: cascaded PID position -> velocity -> force on x, y and heading
  -> yaw rate -> moment, from the GPS and compass, allocated to the four "+" thrusters.

`low_level_step` runs all three once per control step from a stabiliser's `Command` and
the sensors' `Readings`: this is what the stabiliser sits on.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.nest.kinematics import NestGeometry, inverse_kinematics, project_to_workspace
from nest_mjx.sensors.suite import Readings
from nest_mjx.vessel.mjcf import VesselConfig


#: s, the time constant of the vertical accelerometer's offset estimate (the reading's slow mean: the vessel's own
#: vertical acceleration averages to zero over the 1-10 s waves). Signal processing of the vessel IMU, as its
#: attitude filter is, not a gain of the layers below: a locked Nest never reads it.
ACCEL_OFFSET_TAU = 10.0


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class LowLevelParams:
    """Gains and limits of the low-level layers (SI units, rad).

    max_rate 0.6 rad/s (34 deg/s): above the vessel's roll/pitch rates in the rough
    preset and below what the legs can follow (0.25 m/s over the 0.3 m joint radius).
    Heave: the vertical acceleration less its slow mean (`ACCEL_OFFSET_TAU`: the accelerometer's
    offset) is integrated into a velocity estimate that leaks with a 2 s time constant
    (high-pass), the loop cancels that velocity with gain 0.8 and pulls the heave setpoint
    back to mid-stroke with a 1.5 s time constant, so the stroke is spent on the wave band only.
    Position hold: 0.3 1/s position gain into a velocity setpoint capped at 0.5 m/s,
    then 940 N per m/s (plus 156 N per m integral); heading 0.8 1/s into a yaw-rate
    setpoint capped at 0.3 rad/s, then 2900 N m per rad/s. For the 1170 kg vessel
    (yaw inertia ~2600 kg m^2) that is a ~0.8 1/s velocity loop and a ~1.1 1/s yaw-rate
    loop.
    """

    max_rate: float = 0.6
    heave_leak_tau: float = 2.0
    heave_gain: float = 0.8
    heave_centering_tau: float = 1.5
    pos_gain: float = 0.3
    max_speed: float = 0.5
    vel_gain: float = 940.0
    vel_integral_gain: float = 156.0
    max_integral: float = 625.0  # N, anti-windup of the velocity loop's integrator
    heading_gain: float = 0.8
    max_yaw_rate: float = 0.3
    yaw_rate_gain: float = 2900.0


class Command(NamedTuple):
    """What a stabiliser sends each control step."""

    platform_rate: jax.Array  # (2,) roll-rate, pitch-rate commands in [-1, 1] (times max_rate)
    heave_enabled: jax.Array  # () 1 = heave layer on, 0 = heave held (the `locked` baseline)


def locked_command() -> Command:
    """Platform held at mid-stroke: no rate command, heave layer off."""
    return Command(jnp.zeros(2, jnp.float32), jnp.zeros((), jnp.float32))


class NestSetpoint(NamedTuple):
    """Deck-relative platform setpoint and the heave layer's velocity estimate."""

    roll: jax.Array
    pitch: jax.Array
    heave: jax.Array
    vertical_velocity: jax.Array  # high-passed estimate of the deck's vertical velocity, m/s
    accel_bias: jax.Array  # the vertical acceleration's slow mean: the accelerometer's offset, m/s^2


class HoldState(NamedTuple):
    """Integrator of the position hold's velocity loop (world x, y force, N)."""

    force_integral: jax.Array  # (2,)


def init_setpoint() -> NestSetpoint:
    """Level, mid-stroke setpoint with zero velocity and accelerometer-offset estimates."""
    zero = jnp.zeros((), jnp.float32)
    return NestSetpoint(zero, zero, zero, zero, zero)


def init_hold() -> HoldState:
    """Position hold with an empty integrator."""
    return HoldState(jnp.zeros(2, jnp.float32))


def update_setpoint(
    setpoint: NestSetpoint,
    rate_command: jax.Array,
    heave_enabled: jax.Array,
    vertical_accel: jax.Array,
    dt: float,
    geom: NestGeometry,
    params: LowLevelParams,
) -> NestSetpoint:
    """Integrate the rate command and the heave layer, then project onto the workspace.

    rate_command (2,) in [-1, 1] (clipped here); vertical_accel: the vessel's estimated
    vertical acceleration (world z, gravity removed), m/s^2; heave_enabled: 0 or 1.
    """
    rate = jnp.clip(rate_command, -1.0, 1.0) * params.max_rate
    leak = jnp.exp(-dt / params.heave_leak_tau)
    bias = setpoint.accel_bias + (1.0 - jnp.exp(-dt / ACCEL_OFFSET_TAU)) * (vertical_accel - setpoint.accel_bias)
    velocity = leak * setpoint.vertical_velocity + dt * (vertical_accel - bias)
    heave_rate = -params.heave_gain * velocity - setpoint.heave / params.heave_centering_tau
    roll, pitch, heave = project_to_workspace(
        geom,
        setpoint.roll + dt * rate[0],
        setpoint.pitch + dt * rate[1],
        setpoint.heave + dt * heave_rate * heave_enabled,
    )
    return NestSetpoint(roll, pitch, heave, velocity, bias)


def allocate_thrust(force_body: jax.Array, moment_z: jax.Array, arm_x: float, arm_y: float) -> jax.Array:
    """Thrusts (bow, stern, port, starboard) for a body-frame force (2,) and yaw moment.

    Bow and stern push along y, port and starboard along x; each pair takes half the
    yaw moment: M_z = arm_x (T_bow - T_stern) + arm_y (T_starboard - T_port).
    """
    fx, fy = force_body[0], force_body[1]
    return 0.5 * jnp.stack([
        fy + 0.5 * moment_z / arm_x,
        fy - 0.5 * moment_z / arm_x,
        fx - 0.5 * moment_z / arm_y,
        fx + 0.5 * moment_z / arm_y,
    ])


def position_hold(
    hold: HoldState,
    gps_pos: jax.Array,
    gps_vel: jax.Array,
    heading: jax.Array,
    yaw_rate: jax.Array,
    dt: float,
    params: LowLevelParams,
) -> tuple[HoldState, jax.Array, jax.Array]:
    """Cascaded PID toward the origin, heading 0: returns (state, body force (2,), yaw moment)."""
    v_set = -params.pos_gain * gps_pos[:2]
    v_set = v_set * jnp.minimum(1.0, params.max_speed / (jnp.linalg.norm(v_set) + 1e-6))
    v_err = v_set - gps_vel[:2]
    integral = jnp.clip(hold.force_integral + dt * params.vel_integral_gain * v_err, -params.max_integral, params.max_integral)
    force_world = params.vel_gain * v_err + integral
    c, s = jnp.cos(heading), jnp.sin(heading)
    force_body = jnp.stack([c * force_world[0] + s * force_world[1], -s * force_world[0] + c * force_world[1]])
    heading_err = jnp.arctan2(jnp.sin(-heading), jnp.cos(-heading))
    rate_set = jnp.clip(params.heading_gain * heading_err, -params.max_yaw_rate, params.max_yaw_rate)
    moment = params.yaw_rate_gain * (rate_set - yaw_rate)
    return HoldState(integral), force_body, moment


def low_level_step(
    setpoint: NestSetpoint,
    hold: HoldState,
    command: Command,
    readings: Readings,
    dt: float,
    vessel: VesselConfig,
    params: LowLevelParams,
) -> tuple[NestSetpoint, HoldState, jax.Array, jax.Array]:
    """One control step of the plant's own layers: (setpoint, hold state, leg targets (3,), thrusts (4,))."""
    setpoint = update_setpoint(
        setpoint, command.platform_rate, command.heave_enabled, readings.vertical_accel, dt, vessel.nest, params
    )
    leg_targets, _ = inverse_kinematics(vessel.nest, setpoint.roll, setpoint.pitch, setpoint.heave)
    hold, force_body, moment = position_hold(
        hold, readings.gps_pos, readings.gps_vel, readings.heading, readings.yaw_rate, dt, params
    )
    thrust = allocate_thrust(force_body, moment, vessel.thruster_arm_x, vessel.thruster_arm_y)
    return setpoint, hold, leg_targets, jnp.clip(thrust, -vessel.thrust_max, vessel.thrust_max)


__all__ = [
    "ACCEL_OFFSET_TAU",
    "Command",
    "HoldState",
    "LowLevelParams",
    "NestSetpoint",
    "allocate_thrust",
    "init_hold",
    "init_setpoint",
    "locked_command",
    "low_level_step",
    "position_hold",
    "update_setpoint",
]
