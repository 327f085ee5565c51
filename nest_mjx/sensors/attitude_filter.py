"""Mahony complementary attitude filter (gyro + accelerometer) run inside the simulation.

The quaternion q (w, x, y, z, world from body) integrates the bias-corrected gyro;
the accelerometer, taken as a measurement of "up" in the body frame, pulls it back:

    e     = a/|a|  x  R(q)^T e_z          (body-frame tilt error)
    b'    = -ki e                          (gyro-bias estimate)
    q'    = q (x) (omega_gyro - b + kp e) / 2

For small errors this is a second-order loop, natural frequency sqrt(ki), damping
kp / (2 sqrt(ki)): the accelerometer is trusted below ~kp rad/s, the gyro above.

Why the accelerometer correction must be weak on a vessel: the accelerometer reads
specific force, not gravity. A small hull that rides the waves accelerates
horizontally by about g times the local wave slope, in phase with its tilt, so its
specific force stays close to the deck normal: the accelerometer reports "level"
while the deck rolls and pitches (a level platform on the same hull sees the
opposite: a 3 deg apparent tilt). Through the loop, that error reaches the estimate
attenuated by |H(jw)| = |kp jw + ki| / |ki - w^2 + kp jw| ~ kp / w at wave frequency w.
With the defaults (kp = 0.1 rad/s, ki = 0.005 rad/s^2: crossover 0.1 rad/s, damping
0.71) a 3 deg, 5 s roll gives 0.24 deg amplitude (0.17 deg rms) of roll error in that
worst case; shorter, smaller calm-sea motion gives less. kp = 0.2 would double it.
On top comes the accelerometer bias, which tilts the estimate by b/g (3 mg: 0.17 deg
rms per axis), and gyro noise, which adds only N / sqrt(2 kp) = 0.02 deg. Measured
in tests/test_sensors.py on that motion with the default IMU at 50 Hz: 0.19-0.31 deg
rms per axis over 8 episodes (0.5 deg in an episode with a 2-sigma accelerometer
bias), against the stated bound of 0.5 deg; Euler-rate error 1.05x the gyro noise.
The price of the weak gains is convergence: the error envelope decays as
exp(-kp t / 2) (20 s), so a 5 deg initial error and a 0.5 deg/s gyro bias need
60-90 s to reach the wave-induced floor (under 1 deg after 60 s). An episode should
start the filter from a previous run's state or accept that warm-up.

Yaw is gyro-only here (no magnetometer term): the bias about the vertical is not
observable from gravity, so the yaw estimate drifts; use the compass in `gps.py`.
"""

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.rotations import euler_rates, quat_integrate, quat_from_rpy, quat_to_mat, rpy_from_quat

Array = jax.Array


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class AttitudeParams:
    """Mahony gains: kp (rad/s) sets the accelerometer crossover, ki (rad/s^2) the bias loop."""

    kp: float = 0.1
    ki: float = 0.005


class AttitudeState(NamedTuple):
    """Filter state: attitude estimate, gyro-bias estimate, last bias-corrected body rate."""

    quat: Array
    gyro_bias: Array
    rate: Array


def attitude_init(quat: Array, gyro_bias: Array | None = None) -> AttitudeState:
    """Start the filter at attitude `quat` with a gyro-bias estimate (zero if None).

    The last rate starts at zero, so the first step integrates half a sample of
    rotation too little (under 0.05 deg for a vessel at 50 Hz), then the loop absorbs it.
    """
    bias = jnp.zeros(3, jnp.float32) if gyro_bias is None else jnp.asarray(gyro_bias, jnp.float32)
    return AttitudeState(quat=jnp.asarray(quat, jnp.float32), gyro_bias=bias, rate=jnp.zeros(3, jnp.float32))


def quat_from_accel(accel: Array, yaw: Array | float = 0.0) -> Array:
    """Levelling: the attitude whose "up" matches one accelerometer sample, at a given yaw."""
    roll = jnp.arctan2(accel[1], accel[2])
    pitch = jnp.arctan2(-accel[0], jnp.sqrt(accel[1] ** 2 + accel[2] ** 2))
    return quat_from_rpy(roll, pitch, jnp.asarray(yaw, jnp.float32))


def attitude_update(
    state: AttitudeState, gyro: Array, accel: Array, dt: Array | float, params: AttitudeParams
) -> AttitudeState:
    """One filter step from a gyro (rad/s) and accelerometer (m/s^2) sample, body frame."""
    up_estimated = quat_to_mat(state.quat)[2]  # R^T e_z
    up_measured = accel / jnp.maximum(jnp.linalg.norm(accel), 1e-6)
    error = jnp.cross(up_measured, up_estimated)
    gyro_bias = state.gyro_bias - params.ki * dt * error
    rate = gyro - gyro_bias
    # Trapezoidal: the mean of the last two samples is the rate at mid-interval;
    # the latest sample alone would run the estimate dt/2 ahead of the truth.
    quat = quat_integrate(state.quat, (state.rate + rate) / 2 + params.kp * error, dt)
    return AttitudeState(quat=quat, gyro_bias=gyro_bias, rate=rate)


def roll_pitch(state: AttitudeState) -> Array:
    """Estimated (roll, pitch), rad."""
    return rpy_from_quat(state.quat)[:2]


def roll_pitch_rates(state: AttitudeState) -> Array:
    """Estimated (roll rate, pitch rate), rad/s: the bias-corrected gyro as Euler rates."""
    roll, pitch = roll_pitch(state)
    return euler_rates(state.rate, roll, pitch)[:2]
