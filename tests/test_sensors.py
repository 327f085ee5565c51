"""Statistical and functional tests of the rotation helpers, IMU, attitude filter and GPS."""

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from nest_mjx import rotations as rot
from nest_mjx.sensors import attitude_filter as af
from nest_mjx.sensors import gps, imu
from nest_mjx.sensors import suite as sensing

G = 9.81
DEG = math.pi / 180.0
IMU = imu.ImuParams()
IMU_PERFECT = imu.ImuParams.noiseless()
FILTER = af.AttitudeParams()
GPS = gps.GpsParams()

# Synthetic small-boat motion in a rough sea: 3 deg roll and pitch at 5 s and 4.3 s,
# 0.3 m heave at 4.6 s, a slow yaw turn. The hull follows the wave surface, so it
# accelerates horizontally by g times its tilt (~0.5 m/s^2) and its specific force
# stays along the deck normal: the accelerometer reads "level", the worst case.
AMP = 3.0 * DEG
W_ROLL, W_PITCH, W_HEAVE = 2 * math.pi / 5.0, 2 * math.pi / 4.3, 2 * math.pi / 4.6
HEAVE, YAW_RATE, PITCH_PHASE = 0.3, 0.01, 1.0


def wave_truth(t):
    """(quat, body rate, world acceleration, (roll, pitch), (roll rate, pitch rate)) at t."""
    roll, pitch, yaw = AMP * jnp.sin(W_ROLL * t), AMP * jnp.sin(W_PITCH * t + PITCH_PHASE), 0.3 + YAW_RATE * t
    droll, dpitch = AMP * W_ROLL * jnp.cos(W_ROLL * t), AMP * W_PITCH * jnp.cos(W_PITCH * t + PITCH_PHASE)
    omega = jnp.stack([
        droll - YAW_RATE * jnp.sin(pitch),
        dpitch * jnp.cos(roll) + YAW_RATE * jnp.cos(pitch) * jnp.sin(roll),
        -dpitch * jnp.sin(roll) + YAW_RATE * jnp.cos(pitch) * jnp.cos(roll),
    ])
    quat = rot.quat_from_rpy(roll, pitch, yaw)
    heave_acc = -HEAVE * W_HEAVE**2 * jnp.sin(W_HEAVE * t)
    accel = (G + heave_acc) * rot.quat_to_mat(quat)[:, 2] - jnp.array([0.0, 0.0, G])
    return quat, omega, accel, jnp.stack([roll, pitch]), jnp.stack([droll, dpitch])


# ---------------------------------------------------------------- shared jitted runs


def _imu_series(key, params, omega, accel_world, quat, dt, n):
    """n samples of an IMU held at a constant truth: (states, gyro, accel) per step."""
    k_init, k_run = jax.random.split(key)

    def step(state, k):
        state, gyro, accel = imu.imu_measure(state, k, params, omega, accel_world, quat, dt)
        return state, (state, gyro, accel)

    return jax.lax.scan(step, imu.imu_init(k_init, params), jax.random.split(k_run, n))[1]


imu_series = jax.jit(_imu_series, static_argnames="n")
imu_series_batch = jax.jit(jax.vmap(_imu_series, in_axes=(0, None, None, None, None, None, None)), static_argnames="n")


@functools.partial(jax.jit, static_argnames=("imu_params", "filter_params", "n", "power_on"))
def wave_run(keys, imu_params, filter_params, dt, n, roll_error0, power_on=False):
    """Filter on the wave motion, one run per key; per step: roll/pitch error, rate error, gyro-bias error.

    Started converged (steady gains) `roll_error0` off in roll, or from `power_on` (first sample, schedule).
    """
    return jax.vmap(lambda k: _wave_run_one(k, imu_params, filter_params, dt, n, roll_error0, power_on))(keys)


def _wave_run_one(key, imu_params, filter_params, dt, n, roll_error0, power_on):
    k_init, k_run = jax.random.split(key)
    quat0 = rot.quat_multiply(wave_truth(0.0)[0], rot.quat_from_rpy(roll_error0, 0.0, 0.0))

    def step(carry, i):
        sensor, filt = carry
        quat, omega, accel, rp, rp_rate = wave_truth(i * dt)
        sensor, gyro, acc = imu.imu_measure(sensor, jax.random.fold_in(k_run, i), imu_params, omega, accel, quat, dt)
        filt = af.attitude_update(filt, gyro, acc, dt, filter_params)
        errors = (af.roll_pitch(filt) - rp, af.roll_pitch_rates(filt) - rp_rate, filt.gyro_bias - sensor.gyro_bias)
        return (sensor, filt), errors

    sensor = imu.imu_init(k_init, imu_params)
    if power_on:
        quat, omega, accel, _, _ = wave_truth(0.0)
        sensor, gyro, acc = imu.imu_measure(sensor, jax.random.fold_in(k_run, 0), imu_params, omega, accel, quat, dt)
        filt = af.attitude_power_on(gyro, acc, 0.0)  # no compass: roll and pitch do not depend on the start yaw
    else:
        filt = af.attitude_init(quat0)
    carry = (sensor, filt)
    return jax.lax.scan(step, carry, jnp.arange(1, n + 1))[1]


@functools.partial(jax.jit, static_argnames="n")
@functools.partial(jax.vmap, in_axes=(0, None, None, None, None, None))
def gps_series(key, pos, vel, yaw, dt, n):
    """n calls of the default GPS at a constant truth: (state, pos, vel, heading) per call."""
    k_init, k_run = jax.random.split(key)

    def step(state, k):
        state, p, v, h = gps.gps_measure(state, k, GPS, pos, vel, yaw, dt)
        return state, (state, p, v, h)

    return jax.lax.scan(step, gps.gps_init(k_init, GPS), jax.random.split(k_run, n))[1]


# ------------------------------------------------------------------------ rotations


def test_rotations_match_mujoco_and_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(5):
        q1, q2 = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 4)))
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, q1)
        np.testing.assert_allclose(rot.quat_to_mat(jnp.asarray(q1, jnp.float32)), mat.reshape(3, 3), atol=1e-6)
        prod = np.zeros(4)
        mujoco.mju_mulQuat(prod, q1, q2)
        np.testing.assert_allclose(rot.quat_multiply(jnp.asarray(q1), jnp.asarray(q2)), prod, atol=1e-6)
    rpy = jnp.array([0.3, -0.4, 2.5])
    quat = rot.quat_from_rpy(*rpy)
    np.testing.assert_allclose(rot.rpy_from_quat(quat), rpy, atol=1e-6)
    rx, ry, rz = (np.array(m) for m in (
        [[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]],
        [[np.cos(-0.4), 0, np.sin(-0.4)], [0, 1, 0], [-np.sin(-0.4), 0, np.cos(-0.4)]],
        [[np.cos(2.5), -np.sin(2.5), 0], [np.sin(2.5), np.cos(2.5), 0], [0, 0, 1]],
    ))
    np.testing.assert_allclose(rot.quat_to_mat(quat), rz @ ry @ rx, atol=1e-6)
    # Tilt ignores yaw and keeps resolution near level, where arccos would read 0.
    np.testing.assert_allclose(rot.tilt(quat), np.arccos(np.cos(0.3) * np.cos(0.4)), atol=1e-6)
    tiny = rot.quat_from_rpy(1e-4, 0.0, 1.0)
    np.testing.assert_allclose(rot.tilt(tiny), 1e-4, rtol=1e-3)
    np.testing.assert_allclose(rot.tilt(rot.quat_to_mat(tiny)), 1e-4, rtol=1e-3)


def test_quat_integrate_and_euler_rates():
    axis = jnp.array([0.6, 0.0, 0.8])
    quat = jnp.array([1.0, 0.0, 0.0, 0.0])
    for _ in range(100):
        quat = rot.quat_integrate(quat, 0.5 * axis, 0.01)
    np.testing.assert_allclose(quat, jnp.concatenate([jnp.cos(0.25)[None], jnp.sin(0.25) * axis]), atol=1e-6)
    np.testing.assert_allclose(rot.quat_integrate(quat, jnp.zeros(3), 0.01), quat, atol=1e-7)
    for t in (0.7, 3.1):
        _, omega, _, rp, rp_rate = wave_truth(t)
        rates = rot.euler_rates(omega, rp[0], rp[1])
        np.testing.assert_allclose(rates, jnp.concatenate([rp_rate, jnp.array([YAW_RATE])]), atol=1e-6)


# ------------------------------------------------------------------------------ IMU


@pytest.mark.parametrize("dt", [0.005, 0.02])
def test_imu_stationary_noise_and_bias(dt):
    n = 4000
    states, gyro, accel = imu_series(jax.random.key(1), IMU, jnp.zeros(3), jnp.zeros(3), jnp.array([1.0, 0, 0, 0]), dt, n)
    up = jnp.array([0.0, 0.0, G])
    gyro_noise = np.asarray(gyro - states.gyro_bias)
    accel_noise = np.asarray(accel - states.accel_bias - up)
    gyro_std, accel_std = IMU.gyro_noise_density / math.sqrt(dt), IMU.accel_noise_density / math.sqrt(dt)
    # The mean reading is the bias (and +g on z: specific force at rest points up).
    np.testing.assert_allclose(gyro.mean(0), states.gyro_bias.mean(0), atol=4 * gyro_std / math.sqrt(n))
    np.testing.assert_allclose(accel.mean(0), states.accel_bias.mean(0) + up, atol=4 * accel_std / math.sqrt(n))
    np.testing.assert_allclose(gyro_noise.std(0), gyro_std, rtol=0.1)
    np.testing.assert_allclose(accel_noise.std(0), accel_std, rtol=0.1)


def test_imu_specific_force():
    measure = jax.jit(imu.imu_measure)
    state = imu.imu_init(jax.random.key(0), IMU_PERFECT)
    key = jax.random.key(1)
    level = jnp.array([1.0, 0, 0, 0])
    omega = jnp.array([0.1, -0.2, 0.3])

    def read(accel_world, rot_world_from_body):
        _, gyro, accel = measure(state, key, IMU_PERFECT, omega, accel_world, rot_world_from_body, 0.01)
        np.testing.assert_allclose(gyro, omega, atol=1e-7)
        return np.asarray(accel)

    np.testing.assert_allclose(read(jnp.zeros(3), level), [0, 0, G], atol=1e-5)  # at rest: +g up
    np.testing.assert_allclose(read(jnp.array([0.0, 0.0, -G]), level), 0.0, atol=1e-5)  # free fall
    rolled = rot.quat_from_rpy(0.5, -0.2, 1.0)
    at_rest_rolled = read(jnp.zeros(3), rolled)
    np.testing.assert_allclose(at_rest_rolled, G * np.asarray(rot.quat_to_mat(rolled))[2], atol=1e-5)
    np.testing.assert_allclose(read(jnp.zeros(3), rot.quat_to_mat(rolled)), at_rest_rolled, atol=1e-5)
    # Accelerating forward at a, level, looks like a nose-up tilt of atan(a / g).
    a = 0.5
    forward = read(jnp.array([a, 0.0, 0.0]), level)
    np.testing.assert_allclose(forward, [a, 0, G], atol=1e-5)
    apparent = af.quat_from_accel(jnp.asarray(forward))
    np.testing.assert_allclose(rot.tilt(apparent), math.atan(a / G), rtol=1e-4)
    np.testing.assert_allclose(rot.rpy_from_quat(apparent)[1], -math.atan(a / G), rtol=1e-4)


def test_imu_bias_random_walk():
    dt, n, seeds = 0.05, 1600, 512
    keys = jax.random.split(jax.random.key(2), seeds)
    states, _, _ = imu_series_batch(keys, IMU, jnp.zeros(3), jnp.zeros(3), jnp.array([1.0, 0, 0, 0]), dt, n)
    for drift, walk, tau in (
        (states.gyro_drift, IMU.gyro_bias_walk, IMU.gyro_bias_tau),
        (states.accel_drift, IMU.accel_bias_walk, IMU.accel_bias_tau),
    ):
        drift = np.asarray(drift)
        var = {}
        for t in (20.0, 80.0):
            var[t] = drift[:, round(t / dt) - 1].var()
            expected = walk**2 * tau / 2 * (1 - math.exp(-2 * t / tau))
            np.testing.assert_allclose(var[t], expected, rtol=0.15)
    # For t << tau (1000 s) the gyro drift is a random walk: 4x the time, 2x the std.
    gyro_drift = np.asarray(states.gyro_drift)
    growth = gyro_drift[:, round(80 / dt) - 1].std() / gyro_drift[:, round(20 / dt) - 1].std()
    np.testing.assert_allclose(growth, 2.0, rtol=0.1)
    np.testing.assert_allclose(np.asarray(states.gyro_turn_on[:, 0]).std(), IMU.gyro_turn_on_sigma, rtol=0.1)
    np.testing.assert_allclose(np.asarray(states.accel_turn_on[:, 0]).std(), IMU.accel_turn_on_sigma, rtol=0.1)


# ------------------------------------------------------------------- attitude filter

DT_FILTER = 0.02  # 50 Hz, the stabiliser's control rate
SETTLED = round(150 / DT_FILTER)  # the error budget is measured from 150 s on


def _loop_gain(w):
    """|H(jw)| of the linearised Mahony loop: accelerometer error -> attitude error."""
    kp, ki = FILTER.kp, FILTER.ki
    return abs(kp * 1j * w + ki) / abs(ki - w**2 + kp * 1j * w)


def test_attitude_filter_converges_and_meets_error_bound():
    n = round(300 / DT_FILTER)
    errors = wave_run(jax.random.split(jax.random.key(3), 8), IMU, FILTER, DT_FILTER, n, 5.0 * DEG)
    att, rate, bias = (np.asarray(x) / DEG for x in errors)
    assert np.all(np.abs(att[:, 0, 0] - 5.0) < 0.1)  # started 5 deg off in roll
    assert np.abs(att[:, round(120 / DT_FILTER):]).max() < 1.0  # converged within two minutes
    # Documented bound: < 0.5 deg rms per axis (0.17 wave-induced + accel-bias floor).
    rms = np.sqrt((att[:, SETTLED:] ** 2).mean(axis=(0, 1)))
    assert np.all(rms < 0.5), rms
    # Gyro bias: the horizontal axes are estimated (turn-on sigma is 0.5 deg/s).
    assert np.abs(bias[:, -1, :2]).max() < 0.05, bias[:, -1]
    # Euler rates: the bias-corrected gyro, so the error is the gyro's white noise.
    noise = IMU.gyro_noise_density / math.sqrt(DT_FILTER) / DEG
    rate_rms = np.sqrt((rate[:, SETTLED:] ** 2).mean(axis=(0, 1)))
    np.testing.assert_allclose(rate_rms, noise, rtol=0.15)


def test_attitude_filter_wave_error_matches_loop_theory():
    """With a perfect IMU the only error is the wave-following accelerometer, filtered by H."""
    n = round(250 / DT_FILTER)
    att = np.asarray(wave_run(jax.random.split(jax.random.key(4), 1), IMU_PERFECT, FILTER, DT_FILTER, n, 0.0)[0][0])
    rms = np.sqrt((att[SETTLED:] ** 2).mean(0))
    predicted = np.array([AMP * _loop_gain(W_ROLL), AMP * _loop_gain(W_PITCH)]) / math.sqrt(2)
    np.testing.assert_allclose(rms, predicted, rtol=0.05)
    assert predicted[0] / DEG == pytest.approx(0.17, abs=0.01)  # the figure in the module docstring


def test_quat_from_accel_levels():
    quat = rot.quat_from_rpy(0.1, -0.2, 0.7)
    accel = G * rot.quat_to_mat(quat)[2]
    np.testing.assert_allclose(af.quat_from_accel(accel, 0.7), quat, atol=1e-6)


# ------------------------------------------------------------------------------ GPS


def test_gps_noise_drift_and_correlation_time():
    period = 1.0 / GPS.rate_hz
    seeds, n = 1024, 1200  # one call per fix, 240 s
    keys = jax.random.split(jax.random.key(5), seeds)
    _, pos, vel, heading = gps_series(keys, jnp.zeros(3), jnp.zeros(3), 0.5, period, n)
    pos, vel, heading = np.asarray(pos), np.asarray(vel), np.asarray(heading)
    phi = math.exp(-period / GPS.drift_tau)
    for axes, white, drift in (
        ([0, 1], GPS.pos_white_sigma_h, GPS.drift_sigma_h),
        ([2], GPS.pos_white_sigma_v, GPS.drift_sigma_v),
    ):
        err = pos[..., axes]
        # Total spread (the drift starts stationary) and fix-to-fix scatter.
        np.testing.assert_allclose(err.var(), drift**2 + white**2, rtol=0.1)
        step_var = np.diff(err, axis=1).var()
        np.testing.assert_allclose(step_var, 2 * white**2 + 2 * drift**2 * (1 - phi), rtol=0.1)
    # Correlation time (the same on every axis): the covariance at a lag of tau is sigma^2 / e.
    lag = round(GPS.drift_tau / period)
    cov = (pos[:, :-lag, :2] * pos[:, lag:, :2]).mean()
    np.testing.assert_allclose(cov / GPS.drift_sigma_h**2, math.exp(-1), atol=0.06)
    # Drift over a minute, the figure quoted in the docstring (0.9 m rms per axis).
    minute = round(60 / period)
    moved = np.sqrt((np.diff(pos[:, ::minute, :2], axis=1) ** 2).mean())
    np.testing.assert_allclose(moved, 0.9, rtol=0.1)
    np.testing.assert_allclose(vel.std(axis=(0, 1)), [GPS.vel_sigma_h, GPS.vel_sigma_h, GPS.vel_sigma_v], rtol=0.1)
    assert abs(np.corrcoef(vel[:, :-1, 0].ravel(), vel[:, 1:, 0].ravel())[0, 1]) < 0.02
    heading_err = heading - 0.5
    np.testing.assert_allclose(heading_err.mean(1).std(), GPS.heading_bias_sigma, rtol=0.1)
    heading_white = (heading_err - heading_err.mean(1, keepdims=True)).std()
    np.testing.assert_allclose(heading_white, GPS.heading_noise_density / math.sqrt(period), rtol=0.1)


def test_gps_holds_fixes_between_updates_and_wraps_heading():
    dt = 0.03  # does not divide the 0.2 s period
    n = 200
    keys = jax.random.split(jax.random.key(6), 2)
    _, pos, vel, heading = gps_series(keys, jnp.array([10.0, -5.0, 1.0]), jnp.zeros(3), math.pi - 0.001, dt, n)
    changed = np.any(np.diff(np.asarray(pos[0]), axis=0) != 0, axis=1)
    fix_calls = np.concatenate([[0], 1 + np.flatnonzero(changed)])
    assert np.all(np.any(np.diff(np.asarray(vel[0]), axis=0) != 0, axis=1) == changed)
    gaps = np.diff(fix_calls) * dt
    assert np.all((gaps > 0.2 - dt) & (gaps < 0.2 + dt))
    np.testing.assert_allclose(len(fix_calls), n * dt * GPS.rate_hz, atol=1)  # exact average rate
    assert np.all(np.abs(np.asarray(heading)) <= math.pi)
    wrapped = np.angle(np.exp(1j * (np.asarray(heading) - (math.pi - 0.001))))
    assert np.abs(wrapped).max() < 10 * DEG


# ------------------------------------------------------------------ jit and vmap


def test_batched_calls_equal_per_item_calls():
    keys = jax.random.split(jax.random.key(7), 3)
    omega = jnp.array([[0.1, 0.0, 0.0], [0.0, -0.2, 0.1], [0.0, 0.0, 0.3]])
    accel = jnp.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.2, -1.0]])
    quats = jax.vmap(rot.quat_from_rpy)(jnp.array([0.1, 0.0, -0.2]), jnp.array([0.0, 0.3, 0.1]), jnp.array([0.0, 1.0, 2.0]))
    imu_states = jax.vmap(imu.imu_init, in_axes=(0, None))(keys, IMU)
    imu_vmapped = jax.jit(jax.vmap(imu.imu_measure, in_axes=(0, 0, None, 0, 0, 0, None)))
    imu_batch = imu_vmapped(imu_states, keys, IMU, omega, accel, quats, 0.01)
    filt_states = jax.vmap(af.attitude_init)(quats)
    filt_vmapped = jax.jit(jax.vmap(af.attitude_update, in_axes=(0, 0, 0, None, None)))
    filt_batch = filt_vmapped(filt_states, imu_batch[1], imu_batch[2], 0.01, FILTER)
    gps_states = jax.vmap(gps.gps_init, in_axes=(0, None))(keys, GPS)
    gps_vmapped = jax.jit(jax.vmap(gps.gps_measure, in_axes=(0, 0, None, 0, 0, 0, None)))
    gps_batch = gps_vmapped(gps_states, keys, GPS, accel, omega, quats[:, 0], 0.01)
    outputs = jax.jit(lambda f: (jax.vmap(af.roll_pitch)(f), jax.vmap(af.roll_pitch_rates)(f)))(filt_batch)
    imu_one, filt_one, gps_one = jax.jit(imu.imu_measure), jax.jit(af.attitude_update), jax.jit(gps.gps_measure)
    for i in range(3):
        item = lambda tree: jax.tree.map(lambda x: x[i], tree)
        single_imu = imu_one(item(imu_states), keys[i], IMU, omega[i], accel[i], quats[i], 0.01)
        single_filt = filt_one(item(filt_states), single_imu[1], single_imu[2], 0.01, FILTER)
        single_gps = gps_one(item(gps_states), keys[i], GPS, accel[i], omega[i], quats[i, 0], 0.01)
        for batch, single in ((imu_batch, single_imu), (filt_batch, single_filt), (gps_batch, single_gps)):
            jax.tree.map(lambda b, s: np.testing.assert_allclose(b, s, rtol=1e-6, atol=1e-6), item(batch), single)
        np.testing.assert_allclose(outputs[0][i], af.roll_pitch(single_filt), atol=1e-6)
        np.testing.assert_allclose(outputs[1][i], af.roll_pitch_rates(single_filt), atol=1e-6)


def test_sensor_suite_sets_what_sense_reads():
    """A still, tilted vessel: noiseless IMUs read its true attitude; the built ones carry their offsets."""
    quat = rot.quat_from_rpy(3.0 * DEG, -2.0 * DEG, 0.5)
    still = sensing.BodyMotion(quat=quat, pos=jnp.zeros(3), vel=jnp.zeros(3), omega_body=jnp.zeros(3))

    @functools.partial(jax.jit, static_argnames="suite")
    def platform_reading(suite, key):
        state, _ = sensing.init_sensors(key, still, still, 0.02, suite)

        def body(state, k):
            state, readings = sensing.sense(state, k, still, still, 0.02, suite)
            return state, readings.platform_rp

        return jax.lax.scan(body, state, jax.random.split(key, 500))[1][-1]

    truth = np.array([3.0 * DEG, -2.0 * DEG])
    ideal = sensing.SensorSuite(imu=IMU_PERFECT)
    keys = jax.random.split(jax.random.key(3), 8)
    ideal_err = [np.abs(platform_reading(ideal, k) - truth).max() for k in keys]
    built_err = [np.abs(platform_reading(sensing.SensorSuite(), k) - truth).max() for k in keys]
    assert max(ideal_err) < 1e-3 * DEG  # float32 filter arithmetic only
    # 10 s after power-on the estimate sits on the offset accelerometers (3 mg = 0.17 deg, 1 sigma),
    # the gyro bias (0.5 deg/s) mostly learnt.
    assert 0.02 * DEG < np.median(built_err) < 0.6 * DEG


def test_power_on_starts_from_the_sensors_not_the_truth():
    """The first readings level from one accelerometer sample: exact for ideal IMUs, off by the offset otherwise."""
    quat = rot.quat_from_rpy(3.0 * DEG, -2.0 * DEG, 0.5)
    still = sensing.BodyMotion(quat=quat, pos=jnp.zeros(3), vel=jnp.zeros(3), omega_body=jnp.zeros(3))
    truth = np.array([3.0 * DEG, -2.0 * DEG])
    keys = jax.random.split(jax.random.key(5), 16)
    power_on = jax.jit(jax.vmap(lambda k, suite: sensing.init_sensors(k, still, still, 0.02, suite), in_axes=(0, None)),
                       static_argnums=1)
    _, ideal = power_on(keys, sensing.SENSOR_SUITES["ideal"])
    np.testing.assert_allclose(ideal.platform_rp, np.broadcast_to(truth, (16, 2)), atol=1e-5)
    states, built = power_on(keys, sensing.SENSOR_SUITES["as-built"])
    error = np.asarray(built.vessel_rp) - truth
    # One sample: accelerometer offset (3 mg = 0.17 deg rms) plus one sample of white noise.
    assert 0.05 * DEG < np.sqrt(np.mean(error**2)) < 0.5 * DEG
    first = jax.tree.map(lambda x: x[0], states)  # the first key's power-on state
    np.testing.assert_array_equal(first.vessel_attitude.gyro_bias, np.zeros(3))  # no bias knowledge at power-on
    assert float(first.vessel_attitude.age) == 0.0


def test_power_on_schedule_converges_faster_than_the_steady_gains():
    """From power-on (zero bias estimate; the gyro's is ~0.5 deg/s), the schedule nears the wave floor within 30 s."""
    n = round(60 / DT_FILTER)
    keys = jax.random.split(jax.random.key(6), 8)
    steady = dataclasses.replace(FILTER, align_kp=1e-3, align_ki=0.0)  # the steady gains from the second sample
    cold = np.asarray(wave_run(keys, IMU, FILTER, DT_FILTER, n, 0.0, True)[0]) / DEG
    slow = np.asarray(wave_run(keys, IMU, steady, DT_FILTER, n, 0.0, True)[0]) / DEG
    rms = lambda e, a, b: np.sqrt((e[:, round(a / DT_FILTER) : round(b / DT_FILTER)] ** 2).mean())  # noqa: E731
    # Measured (8 runs of the worst-case motion): 1.7 / 0.73 / 0.54 deg rms over 0-10 / 10-20 / 30-60 s,
    # against 2.2 / 3.0 / 1.1 deg for the steady gains alone, which need minutes to learn the bias.
    assert rms(cold, 30, 60) < 0.7
    assert rms(cold, 10, 20) < 0.5 * rms(slow, 10, 20)
    assert rms(cold, 30, 60) < 0.7 * rms(slow, 30, 60)
