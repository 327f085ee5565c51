"""The UAV's navigation sensors: its IMU and GNSS/compass (the vessel's models, `nest_mjx.sensors`) and a barometer.

All are sampled at the flight controller's rate (200 Hz); the GNSS and the barometer
hold their latest fix between fixes, as `gps.gps_measure` does.
- IMU: `ImuParams()` as on the vessel: a Pixhawk-class autopilot carries the same
  MPU-6000 / ICM-20602 / BMI088 parts. The accelerometer gets the body's true world
  acceleration (MuJoCo's qacc, contacts included).
- GNSS: `GpsParams(rate_hz=10)`: the same u-blox M8N-class receiver at the 10 Hz a
  multirotor autopilot runs it at (GPS + one constellation); its drift, a Gauss-Markov
  error of 1.0 m per horizontal axis (2.0 m vertical) with a 120 s correlation time, is
  what moves the UAV's idea of where it is over a landing (the paper's largest centre
  errors are blamed on it). Heading from the compass on the GNSS mast.
- Barometer (`BaroParams`): an MS5611 (the Pixhawk's): altitude + offset + drift + noise.
  White noise 0.1 m (the datasheet's 0.012 mbar RMS at the highest oversampling is
  0.10 m), sampled at 50 Hz. Drift: Gauss-Markov 0.5 m with a 300 s correlation time
  (sensor temperature drift and the weather's pressure changes over a flight). Offset:
  0.8 hPa = 7 m (1 sigma), the error of the sea-level pressure the altitude is referred
  to, drawn once per episode: the estimator has to learn it against the GNSS.
  Left out: the dynamic pressure of the wind and the rotor wash on the static port,
  ground effect near the deck, the lag of the sensor's own filter.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.rotations import rpy_from_quat
from nest_mjx.sensors.gps import GpsParams, GpsState, gps_init, gps_measure
from nest_mjx.sensors.imu import ImuParams, ImuState, imu_init, imu_measure
from nest_mjx.sensors.suite import BodyMotion

Array = jax.Array


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class BaroParams:
    """MS5611-class barometric altimeter (m, s; see the module docstring)."""

    rate_hz: float = 50.0
    white_sigma: float = 0.1
    drift_sigma: float = 0.5
    drift_tau: float = 300.0
    offset_sigma: float = 7.0


class BaroState(NamedTuple):
    """Barometer state: drift, per-episode offset, the held altitude reading, the age it will have at the next call."""

    drift: Array
    offset: Array
    altitude: Array
    age: Array


def baro_init(key: Array, params: BaroParams) -> BaroState:
    """A fresh episode: stationary drift, a new offset; the first measure call takes a sample."""
    k_drift, k_offset = jax.random.split(key)
    return BaroState(
        drift=params.drift_sigma * jax.random.normal(k_drift, ()),
        offset=params.offset_sigma * jax.random.normal(k_offset, ()),
        altitude=jnp.zeros((), jnp.float32),
        age=jnp.asarray(1.0 / params.rate_hz, jnp.float32),
    )


def baro_measure(state: BaroState, key: Array, params: BaroParams, altitude: Array, dt: float) -> tuple[BaroState, Array]:
    """One call: (new state, barometric altitude m); a new sample when the held one is a period old."""
    k_drift, k_white = jax.random.split(key)
    period = 1.0 / params.rate_hz
    fresh = state.age >= period - dt / 2
    phi = math.exp(-period / params.drift_tau)
    drift = phi * state.drift + params.drift_sigma * math.sqrt(1 - phi**2) * jax.random.normal(k_drift, ())
    reading = altitude + state.offset + drift + params.white_sigma * jax.random.normal(k_white, ())
    state = BaroState(
        drift=jnp.where(fresh, drift, state.drift),
        offset=state.offset,
        altitude=jnp.where(fresh, reading, state.altitude),
        age=jnp.where(fresh, state.age - period, state.age) + dt,
    )
    return state, state.altitude


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class NavSensorParams:
    """The UAV's navigation sensors (the models of the simulator: never tuned per controller)."""

    imu: ImuParams = ImuParams()
    gps: GpsParams = GpsParams(rate_hz=10.0)
    baro: BaroParams = BaroParams()


class NavSensorState(NamedTuple):
    """What the UAV's sensors remember between samples."""

    imu: ImuState
    gps: GpsState
    baro: BaroState


class NavSample(NamedTuple):
    """One sample of every navigation sensor (body-frame gyro rad/s and accelerometer m/s^2, world GNSS m and m/s)."""

    gyro: Array
    accel: Array
    gps_pos: Array
    gps_vel: Array
    heading: Array
    baro_altitude: Array
    gps_fresh: Array  # () bool: the GNSS fix is new at this sample


def nav_sensors_init(key: Array, params: NavSensorParams) -> NavSensorState:
    """Power-on: fresh turn-on biases, drifts and offsets."""
    k_imu, k_gps, k_baro = jax.random.split(key, 3)
    return NavSensorState(imu=imu_init(k_imu, params.imu), gps=gps_init(k_gps, params.gps), baro=baro_init(k_baro, params.baro))


def nav_sample(
    state: NavSensorState, key: Array, params: NavSensorParams, motion: BodyMotion, accel_world: Array, dt: float
) -> tuple[NavSensorState, NavSample]:
    """Sample every navigation sensor once, `dt` after the last sample, from the body's true motion."""
    k_imu, k_gps, k_baro = jax.random.split(key, 3)
    imu, gyro, accel = imu_measure(state.imu, k_imu, params.imu, motion.omega_body, accel_world, motion.quat, dt)
    yaw = rpy_from_quat(motion.quat)[2]
    gps, gps_pos, gps_vel, heading = gps_measure(state.gps, k_gps, params.gps, motion.pos, motion.vel, yaw, dt)
    baro, altitude = baro_measure(state.baro, k_baro, params.baro, motion.pos[2], dt)
    fresh = gps.fix_age < state.gps.fix_age
    return NavSensorState(imu=imu, gps=gps, baro=baro), NavSample(gyro, accel, gps_pos, gps_vel, heading, altitude, fresh)


__all__ = [
    "BaroParams",
    "BaroState",
    "NavSample",
    "NavSensorParams",
    "NavSensorState",
    "baro_init",
    "baro_measure",
    "nav_sample",
    "nav_sensors_init",
]
