"""The UAV's navigation estimator: attitude, position and velocity from its own sensors only, from power-on.

- Attitude: the project's Mahony filter (`sensors.attitude_filter`) with PX4's
  attitude_estimator_q weights (ATT_W_ACC 0.2 rad/s, ATT_W_GYRO_BIAS 0.1 rad/s^2) as
  the steady gains and the filter's own power-on schedule; the yaw, which gravity does
  not observe, is pulled toward the compass with `heading_gain`.
  A multirotor's accelerometer reads its thrust and drag, not gravity: while it
  accelerates it reads "level" at any tilt. So the reference it is compared with is
  the accelerometer minus the world acceleration that the GNSS velocity shows
  (differenced between fixes, held), rotated into the body: PX4 attitude_estimator_q's
  ATT_ACC_COMP. Without it a hover drifts at metres in 10 s. Unfiltered: its lag, not
  its noise, is what costs (measured: a 0.3 s low-pass makes the rms velocity error of a
  1.4 m/s step command 4x larger; the Mahony loop averages the noise).
- Position and velocity: a third-order complementary filter per world axis (ArduCopter's
  pre-EKF AP_InertialNav: time constants 2.5 s horizontal, 5 s vertical), driven by the
  accelerometer rotated into the world frame with the estimated attitude, corrected by
  the held GNSS fix (x, y) and the barometric altitude minus its estimated offset (z).
  With e = measurement - estimate and poles at -1/tau (k1, k2, k3 = 3/tau, 3/tau^2, 1/tau^3),
  plus the GNSS Doppler velocity as a second measurement (e_v = its error, as PX4's EKF2
  fuses it; gains kv = 2 omega_v, kb = omega_v^2, a critically damped velocity loop):
      b' = k3 e + kb e_v,   v' = a + b + k2 e + kv e_v,   x' = v + k1 e
  (b absorbs the accelerometer bias and the attitude error's share of gravity). The
  position-only filter's triple pole lets an initial velocity error linger for many
  seconds (~(t / tau)^2 e^(-t / tau)); the velocity aiding removes it within ~2 / omega_v.
- Barometer offset: a first-order estimate of (baro - GNSS altitude), `baro_offset_tau`,
  so the altitude follows the barometer's short-term precision and the GNSS's long-term
  reference (and inherits its 2 m vertical drift).
  After power-on the time constants grow from `align_tau` at `align_rate` s per s up to
  their steady values, as the gains of a Kalman filter started from a large uncertainty
  fall (the attitude filter's power-on schedule plays the same part): the unknown
  accelerometer bias would otherwise cost ~b tau of velocity error for tens of seconds.
Power-on (`nav_power_on`): level with the first accelerometer sample at the compass
heading (`attitude_power_on`), position at the first GNSS fix, velocity at its Doppler
velocity, the barometer offset from the first samples; never the true state.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.rotations import quat_from_rpy, quat_multiply, quat_to_mat, rpy_from_quat
from nest_mjx.sensors.attitude_filter import AttitudeParams, AttitudeState, attitude_power_on, attitude_update
from nest_mjx.sensors.suite import BodyMotion
from nest_mjx.uav.nav_sensors import NavSample, NavSensorParams, NavSensorState, nav_sample, nav_sensors_init

Array = jax.Array


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class NavParams:
    """Estimator gains (see the module docstring for their sources) and the sensors they run on."""

    sensors: NavSensorParams = NavSensorParams()
    attitude: AttitudeParams = AttitudeParams(kp=0.2, ki=0.1)
    heading_gain: float = 0.5  # rad/s toward the compass heading
    tau_xy: float = 2.5  # s
    tau_z: float = 5.0  # s
    vel_omega: float = 0.5  # rad/s, the GNSS-velocity loop's natural frequency
    baro_offset_tau: float = 30.0  # s
    align_tau: float = 0.5  # s, the position filters' time constant at power-on
    align_rate: float = 0.25  # s per s of its growth toward tau_xy, tau_z


class NavState(NamedTuple):
    """The sensors' state and the estimator's: attitude filter, world position, velocity, acceleration correction."""

    sensors: NavSensorState
    attitude: AttitudeState
    pos: Array  # (3,) m
    vel: Array  # (3,) m/s
    accel_correction: Array  # (3,) m/s^2, the filters' b
    baro_offset: Array  # () m
    gnss_accel: Array  # (3,) world acceleration from the last two GNSS velocity fixes, m/s^2
    sample: NavSample  # the latest raw sample


class NavEstimate(NamedTuple):
    """What the flight controller (and the policy's navigation token) sees: the UAV's own estimate."""

    pos: Array  # (3,) world, m
    vel: Array  # (3,) world, m/s
    quat: Array  # (4,) world from body
    rate: Array  # (3,) body angular velocity, bias-corrected gyro, rad/s
    specific_force: Array  # (3,) the latest accelerometer sample, body frame, m/s^2


def nav_power_on(
    key: Array, motion: BodyMotion, accel_world: Array, dt: float, params: NavParams = NavParams()
) -> NavState:
    """Sensors switched on and sampled once; the estimate starts from that sample alone (see the module docstring)."""
    k_init, k_sample = jax.random.split(key)
    sensors, sample = nav_sample(nav_sensors_init(k_init, params.sensors), k_sample, params.sensors, motion, accel_world, dt)
    return NavState(
        sensors=sensors,
        attitude=attitude_power_on(sample.gyro, sample.accel, sample.heading),
        pos=sample.gps_pos,
        vel=sample.gps_vel,
        accel_correction=jnp.zeros(3, jnp.float32),
        baro_offset=sample.baro_altitude - sample.gps_pos[2],
        gnss_accel=jnp.zeros(3, jnp.float32),
        sample=sample,
    )


def _toward_heading(quat: Array, heading: Array, gain: float, dt: float) -> Array:
    """Rotate the estimate about world z by gain x dt x (compass heading - estimated yaw)."""
    error = heading - rpy_from_quat(quat)[2]
    error = jnp.arctan2(jnp.sin(error), jnp.cos(error))
    zero = jnp.zeros((), quat.dtype)
    return quat_multiply(quat_from_rpy(zero, zero, gain * dt * error), quat)


def nav_step(state: NavState, key: Array, motion: BodyMotion, accel_world: Array, dt: float, params: NavParams = NavParams()) -> NavState:
    """One estimator step: sample the sensors (from the true motion), update attitude, then position and velocity."""
    sensors, sample = nav_sample(state.sensors, key, params.sensors, motion, accel_world, dt)
    period = 1.0 / params.sensors.gps.rate_hz
    gnss_accel = jnp.where(sample.gps_fresh, (sample.gps_vel - state.sample.gps_vel) / period, state.gnss_accel)
    reference = sample.accel - quat_to_mat(state.attitude.quat).T @ gnss_accel
    attitude = attitude_update(state.attitude, sample.gyro, reference, dt, params.attitude)
    attitude = attitude._replace(quat=_toward_heading(attitude.quat, sample.heading, params.heading_gain, dt))
    gravity = params.sensors.imu.gravity
    accel = quat_to_mat(attitude.quat) @ sample.accel - jnp.array([0.0, 0.0, gravity], jnp.float32)
    offset = state.baro_offset + dt / params.baro_offset_tau * (sample.baro_altitude - sample.gps_pos[2] - state.baro_offset)
    measured = jnp.concatenate([sample.gps_pos[:2], (sample.baro_altitude - offset)[None]])
    steady = jnp.array([params.tau_xy, params.tau_xy, params.tau_z], jnp.float32)
    tau = jnp.minimum(steady, params.align_tau + params.align_rate * state.attitude.age)
    error = measured - state.pos
    vel_error = sample.gps_vel - state.vel
    w = params.vel_omega
    correction = state.accel_correction + dt * (error / tau**3 + w**2 * vel_error)
    vel = state.vel + dt * (accel + correction + 3.0 * error / tau**2 + 2.0 * w * vel_error)
    pos = state.pos + dt * (vel + 3.0 * error / tau)
    return NavState(
        sensors=sensors, attitude=attitude, pos=pos, vel=vel, accel_correction=correction, baro_offset=offset,
        gnss_accel=gnss_accel, sample=sample,
    )


def nav_estimate(state: NavState) -> NavEstimate:
    """The current estimate."""
    return NavEstimate(
        pos=state.pos, vel=state.vel, quat=state.attitude.quat, rate=state.attitude.rate, specific_force=state.sample.accel
    )


__all__ = ["NavEstimate", "NavParams", "NavState", "nav_estimate", "nav_power_on", "nav_step"]
