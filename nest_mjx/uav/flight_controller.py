"""The UAV's flight controller: twist command -> velocity loop -> attitude and thrust -> body rates -> rotor mixing.

PX4's multicopter cascade, on the UAV's own estimate (`navigation.NavEstimate`), never
the simulator's truth; a pure function of (state, estimate, command), run at 200 Hz:
1. velocity (world): PI to an acceleration setpoint (PX4 MPC_XY_VEL_P_ACC 1.8,
   MPC_XY_VEL_I_ACC 0.4, MPC_Z_VEL_P_ACC 4.0, MPC_Z_VEL_I_ACC 2.0), commands clipped at
   MPC_XY_VEL_MAX 12, MPC_Z_VEL_MAX_UP 3 and MPC_Z_VEL_MAX_DN 1.5 m/s;
2. thrust vector m (a_sp + g z), tilted at most `tilt_max` (35 deg; PX4's 45 deg is for
   aggressive flight), its collective the projection onto the estimated body z;
   attitude setpoint from that direction and the yaw setpoint (the integrated yaw-rate
   command);
3. attitude: geometric error e = vee(R^T R_sp - R_sp^T R) / 2 times PX4's MC_ROLL_P,
   MC_PITCH_P 6.5 and MC_YAW_P 2.8, plus the yaw-rate feedforward, clipped at
   MC_ROLLRATE_MAX / MC_PITCHRATE_MAX 220 deg/s and MC_YAWRATE_MAX 200 deg/s;
4. body rates: PI on angular acceleration (PX4's MC_*RATE_P / _I normalised gains times
   the Iris's torque authority, rounded: 15 / 15 / 5 1/s and 10 / 10 / 2 1/s^2), torque
   J alpha + omega x J omega;
5. mixing: rotor thrusts from the allocation matrix, with PX4's priorities when they
   saturate: the collective gives way to roll and pitch, yaw is scaled down to fit, then
   each rotor is clipped to its thrust range; rotor-speed commands sqrt(f / k).
6. ground contact (PX4's land detector, in its simplest form): while a descent is
   commanded and the accelerometer reads `contact_accel` more along body z than the
   rotors were commanded to give (something holds the UAV up), for a net `contact_s`
   (a leaky count: the evidence flickers on a heaving pad and while the motors lag a
   thrust cut), the collective
   goes to its minimum, the torques to zero and the integrators are reset: the UAV sits
   on the pad instead of fighting it. Any command other than a descent (a climb, a hold,
   a horizontal move) lets the count fall, and the cascade flies again at most `contact_s` later
   (PX4 stays landed until a takeoff; a latch until a climb changed none of the learned
   lander's paper-trial outcomes: BENCHMARKS.md, "Training the lander").
The controller knows its own airframe (`QuadrotorParams`: mass, inertia, allocation),
as a tuned autopilot does; what it never knows is the state it is in.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from nest_mjx.rotations import quat_to_mat, rpy_from_quat
from nest_mjx.uav.navigation import NavEstimate
from nest_mjx.uav.quadrotor import QuadrotorParams
from waves import GRAVITY

Array = jax.Array

_DEG = math.pi / 180.0


class TwistCommand(NamedTuple):
    """A twist setpoint: world-frame horizontal velocity (2,), vertical velocity (), yaw rate () (m/s, rad/s)."""

    vel_xy: Array
    vel_z: Array
    yaw_rate: Array


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class ControllerParams:
    """Cascade gains and limits (sources in the module docstring)."""

    vel_p: tuple[float, float, float] = (1.8, 1.8, 4.0)  # 1/s
    vel_i: tuple[float, float, float] = (0.4, 0.4, 2.0)  # 1/s^2
    vel_int_limit: tuple[float, float, float] = (3.0, 3.0, 5.0)  # m/s^2
    vel_max_xy: float = 12.0
    vel_max_up: float = 3.0
    vel_max_down: float = 1.5
    tilt_max: float = 35.0 * _DEG
    collective_min: float = 0.12  # of the full collective thrust (PX4 MPC_THR_MIN)
    att_p: tuple[float, float, float] = (6.5, 6.5, 2.8)  # 1/s
    rate_max: tuple[float, float, float] = (220.0 * _DEG, 220.0 * _DEG, 200.0 * _DEG)
    rate_p: tuple[float, float, float] = (15.0, 15.0, 5.0)  # 1/s
    rate_i: tuple[float, float, float] = (10.0, 10.0, 2.0)  # 1/s^2
    rate_int_limit: tuple[float, float, float] = (10.0, 10.0, 3.0)  # rad/s^2
    yaw_lead_limit: float = 0.5  # rad: the yaw setpoint stays this close to the estimate
    contact_accel: float = 2.0  # m/s^2 of specific force beyond the rotors' command
    contact_s: float = 0.2  # s of it before the UAV counts as on the ground


class ControllerState(NamedTuple):
    """Integrators and the yaw setpoint."""

    vel_int: Array  # (3,) m/s^2
    rate_int: Array  # (3,) rad/s^2
    yaw_sp: Array  # () rad
    collective: Array  # () N, the rotors' last thrust command, summed
    ground_time: Array  # () s, leaky count of ground-contact evidence (up with it, down without)


def controller_init(estimate: NavEstimate) -> ControllerState:
    """Zero integrators, yaw setpoint at the estimated yaw."""
    zeros = jnp.zeros(3, jnp.float32)
    zero = jnp.zeros((), jnp.float32)
    return ControllerState(
        vel_int=zeros, rate_int=zeros, yaw_sp=rpy_from_quat(estimate.quat)[2], collective=zero, ground_time=zero
    )


def _wrap(angle: Array) -> Array:
    return jnp.arctan2(jnp.sin(angle), jnp.cos(angle))


def _attitude_setpoint(force: Array, yaw: Array) -> Array:
    """Rotation with body z along `force` and body x as close to heading `yaw` as that allows."""
    z = force / jnp.linalg.norm(force)
    heading = jnp.stack([jnp.cos(yaw), jnp.sin(yaw), jnp.zeros_like(yaw)])
    y = jnp.cross(z, heading)
    y = y / jnp.linalg.norm(y)
    return jnp.stack([jnp.cross(y, z), y, z], axis=1)


def _vee(m: Array) -> Array:
    return jnp.stack([m[2, 1], m[0, 2], m[1, 0]])


def mix(wrench: Array, params: QuadrotorParams) -> Array:
    """Rotor thrusts (4,) for (collective, roll, pitch, yaw torque), with PX4's desaturation priorities."""
    inverse = jnp.asarray(np.linalg.inv(params.allocation()), jnp.float32)
    low, high = params.min_rotor_thrust, params.max_rotor_thrust
    tilt = inverse @ wrench.at[3].set(0.0)
    # the collective gives way to roll and pitch: shift all rotors into the range when the spread fits
    tilt = tilt - jnp.maximum(jnp.max(tilt) - high, 0.0) + jnp.maximum(low - jnp.min(tilt), 0.0)
    yaw = inverse @ jnp.zeros(4, jnp.float32).at[3].set(wrench[3])
    room = jnp.where(yaw > 0, (high - tilt) / jnp.maximum(yaw, 1e-9), (low - tilt) / jnp.minimum(yaw, -1e-9))
    scale = jnp.clip(jnp.min(jnp.where(jnp.abs(yaw) > 1e-9, room, 1.0)), 0.0, 1.0)
    return jnp.clip(tilt + scale * yaw, low, high)


def controller_step(
    state: ControllerState,
    estimate: NavEstimate,
    command: TwistCommand,
    dt: float,
    params: ControllerParams = ControllerParams(),
    quad: QuadrotorParams = QuadrotorParams(),
) -> tuple[ControllerState, Array]:
    """One 200 Hz step: (new state, rotor-speed commands (4,) rad/s)."""
    speed_xy = jnp.linalg.norm(command.vel_xy)
    vel_xy = command.vel_xy * jnp.minimum(1.0, params.vel_max_xy / jnp.maximum(speed_xy, 1e-6))
    vel_sp = jnp.concatenate([vel_xy, jnp.clip(command.vel_z, -params.vel_max_down, params.vel_max_up)[None]])
    error = vel_sp - estimate.vel
    limit = jnp.asarray(params.vel_int_limit, jnp.float32)
    vel_int = jnp.clip(state.vel_int + jnp.asarray(params.vel_i, jnp.float32) * error * dt, -limit, limit)
    accel_sp = jnp.asarray(params.vel_p, jnp.float32) * error + vel_int
    full = 4.0 * quad.max_rotor_thrust
    force_z = jnp.clip(quad.mass * (accel_sp[2] + GRAVITY), params.collective_min * full, full)
    horizontal = quad.mass * accel_sp[:2]
    h_max = force_z * math.tan(params.tilt_max)
    horizontal = horizontal * jnp.minimum(1.0, h_max / jnp.maximum(jnp.linalg.norm(horizontal), 1e-6))
    force = jnp.concatenate([horizontal, force_z[None]])

    rot = quat_to_mat(estimate.quat)
    yaw = rpy_from_quat(estimate.quat)[2]
    lead = jnp.clip(_wrap(state.yaw_sp + command.yaw_rate * dt - yaw), -params.yaw_lead_limit, params.yaw_lead_limit)
    yaw_sp = _wrap(yaw + lead)
    rot_sp = _attitude_setpoint(force, yaw_sp)
    att_error = 0.5 * _vee(rot.T @ rot_sp - rot_sp.T @ rot)
    rate_max = jnp.asarray(params.rate_max, jnp.float32)
    rate_sp = jnp.asarray(params.att_p, jnp.float32) * att_error + command.yaw_rate * rot[2]
    rate_sp = jnp.clip(rate_sp, -rate_max, rate_max)

    rate_error = rate_sp - estimate.rate
    r_limit = jnp.asarray(params.rate_int_limit, jnp.float32)
    rate_int = jnp.clip(state.rate_int + jnp.asarray(params.rate_i, jnp.float32) * rate_error * dt, -r_limit, r_limit)
    alpha = jnp.asarray(params.rate_p, jnp.float32) * rate_error + rate_int
    inertia = jnp.asarray(quad.inertia, jnp.float32)
    torque = inertia * alpha + jnp.cross(estimate.rate, inertia * estimate.rate)

    excess = estimate.specific_force[2] - state.collective / quad.mass
    evidence = (command.vel_z < 0.0) & (excess > params.contact_accel)
    ground_time = jnp.clip(state.ground_time + jnp.where(evidence, dt, -dt), 0.0, 2.0 * params.contact_s)
    grounded = ground_time >= params.contact_s
    collective = jnp.where(grounded, params.collective_min * full, jnp.maximum(force @ rot[:, 2], params.collective_min * full))
    torque = jnp.where(grounded, 0.0, torque)
    thrusts = mix(jnp.concatenate([collective[None], torque]), quad)
    omega_cmd = jnp.sqrt(thrusts / quad.motor_constant)
    state = ControllerState(
        vel_int=jnp.where(grounded, 0.0, vel_int), rate_int=jnp.where(grounded, 0.0, rate_int), yaw_sp=yaw_sp,
        collective=jnp.sum(thrusts), ground_time=ground_time,
    )
    return state, omega_cmd


__all__ = ["ControllerParams", "ControllerState", "TwistCommand", "controller_init", "controller_step", "mix"]
