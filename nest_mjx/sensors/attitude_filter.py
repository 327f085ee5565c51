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
60-90 s to reach the wave-induced floor with the steady gains alone.

Power-on (`attitude_power_on`): the filter starts level with one accelerometer sample,
with a zero gyro-bias estimate, and runs a gain schedule, as a Kalman filter started
from a large uncertainty would (its gains fall as the data accumulate):

    kp(t) = max(kp, c_p / (t + 2 c_p dt))        ki(t) = max(ki, c_i / (t + t_b)^2)

c_p / t makes the tilt estimate a mean, in the gyro-propagated frame, of the
accelerometer samples since power-on over a window that grows with t (c_p = 1 would be
the plain running mean; at c_p = 4 the window is about t / 2, so from 20 s on the
levelling averages more than 10 s, several wave periods, which removes the
wave-induced part while the gyro carries the wave-frequency motion). The 1/t^2 bias
gain is what a least-squares line fit (a constant tilt plus a drift at the gyro bias)
gives, 4/t and 6/t^2; t_b keeps it from chasing the first samples' noise. The steady
gains take over at t = c_p / kp = 40 s and t = sqrt(c_i / ki) - t_b = 28 s.
`bench/cold_start.py` chose (c_p, c_i, t_b) = (`align_kp`, `align_ki`,
`bias_settle_s`) = (4, 4, 0.25 s) from a grid that brackets each of them (48 tuning
seas with the Nest locked: a mean roll/pitch error of 0.23 deg over the first 60 s;
the run and the steady gains' figure for comparison are in bench/results/cold-start/)
and measures what the cold start costs each controller.

Yaw is gyro-only here (no magnetometer term): the bias about the vertical is not
observable from gravity, so the yaw estimate drifts; use the compass in `gps.py`.
"""

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.rotations import euler_rates, quat_integrate, quat_from_rpy, quat_to_mat, rpy_from_quat

Array = jax.Array


@jax.tree_util.register_dataclass  # a pytree, so a sweep can vmap over the gains
@dataclasses.dataclass(frozen=True)
class AttitudeParams:
    """Mahony gains: kp (rad/s) sets the accelerometer crossover, ki (rad/s^2) the bias loop (steady values)."""

    kp: float = 0.1
    ki: float = 0.005
    align_kp: float = 4.0  # c_p of the power-on schedule (chosen by bench/cold_start.py)
    align_ki: float = 4.0  # c_i (ki = c_i / (t + t_b)^2, rad/s^2)
    bias_settle_s: float = 0.25  # t_b, s


class AttitudeState(NamedTuple):
    """Filter state: attitude estimate, gyro-bias estimate, last bias-corrected body rate, time since power-on."""

    quat: Array
    gyro_bias: Array
    rate: Array
    age: Array  # s; inf for a filter that starts converged (steady gains only)


def attitude_init(quat: Array, gyro_bias: Array | None = None, age: float = float("inf")) -> AttitudeState:
    """A filter at attitude `quat` with a gyro-bias estimate (zero if None), `age` s after power-on.

    The default age (inf) is a filter already past its power-on schedule (steady gains).
    The last rate starts at zero, so the first step integrates half a sample of
    rotation too little (under 0.05 deg for a vessel at 50 Hz), then the loop absorbs it.
    """
    bias = jnp.zeros(3, jnp.float32) if gyro_bias is None else jnp.asarray(gyro_bias, jnp.float32)
    return AttitudeState(
        quat=jnp.asarray(quat, jnp.float32), gyro_bias=bias, rate=jnp.zeros(3, jnp.float32), age=jnp.asarray(age, jnp.float32)
    )


def attitude_power_on(gyro: Array, accel: Array, yaw: Array | float) -> AttitudeState:
    """A filter just powered on: level with its first accelerometer sample, zero bias estimate, age 0."""
    state = attitude_init(quat_from_accel(accel, yaw), age=0.0)
    return state._replace(rate=jnp.asarray(gyro, jnp.float32))


def quat_from_accel(accel: Array, yaw: Array | float = 0.0) -> Array:
    """Levelling: the attitude whose "up" matches one accelerometer sample, at a given yaw."""
    roll = jnp.arctan2(accel[1], accel[2])
    pitch = jnp.arctan2(-accel[0], jnp.sqrt(accel[1] ** 2 + accel[2] ** 2))
    return quat_from_rpy(roll, pitch, jnp.asarray(yaw, jnp.float32))


def attitude_update(
    state: AttitudeState, gyro: Array, accel: Array, dt: Array | float, params: AttitudeParams
) -> AttitudeState:
    """One filter step from a gyro (rad/s) and accelerometer (m/s^2) sample, body frame."""
    kp = jnp.maximum(params.kp, params.align_kp / (state.age + 2.0 * params.align_kp * dt))
    ki = jnp.maximum(params.ki, params.align_ki / (state.age + params.bias_settle_s) ** 2)
    up_estimated = quat_to_mat(state.quat)[2]  # R^T e_z
    up_measured = accel / jnp.maximum(jnp.linalg.norm(accel), 1e-6)
    error = jnp.cross(up_measured, up_estimated)
    gyro_bias = state.gyro_bias - ki * dt * error
    rate = gyro - gyro_bias
    # Trapezoidal: the mean of the last two samples is the rate at mid-interval;
    # the latest sample alone would run the estimate dt/2 ahead of the truth.
    quat = quat_integrate(state.quat, (state.rate + rate) / 2 + kp * error, dt)
    return AttitudeState(quat=quat, gyro_bias=gyro_bias, rate=rate, age=state.age + dt)


def roll_pitch(state: AttitudeState) -> Array:
    """Estimated (roll, pitch), rad."""
    return rpy_from_quat(state.quat)[:2]


def roll_pitch_rates(state: AttitudeState) -> Array:
    """Estimated (roll rate, pitch rate), rad/s: the bias-corrected gyro as Euler rates."""
    roll, pitch = roll_pitch(state)
    return euler_rates(state.rate, roll, pitch)[:2]
