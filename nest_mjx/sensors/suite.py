"""The vessel's sensor suite: two MEMS IMUs with attitude filters, GPS and compass.

One IMU sits at the hull frame origin (the design CoM), one on the Nest's top plate;
both are sampled at the control rate. Their accelerometers get the mean acceleration
of the sensor point over the last control interval (finite difference of its velocity:
a boxcar anti-alias filter, as a real IMU's digital low-pass does). Filters start
converged on the true attitude and gyro bias, as if the boat's estimator had been
running before the episode (they take 60-90 s to converge from scratch). Metrics never
read these: they use ground truth.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.sensors.attitude_filter import AttitudeParams, AttitudeState, attitude_init, attitude_update, roll_pitch, roll_pitch_rates
from nest_mjx.sensors.gps import GpsParams, GpsState, gps_init, gps_measure
from nest_mjx.sensors.imu import ImuParams, ImuState, imu_init, imu_measure
from nest_mjx.rotations import quat_to_mat, rpy_from_quat


class BodyMotion(NamedTuple):
    """Ground-truth motion of a sensor point: MuJoCo quat, world velocity, body angular velocity."""

    quat: jax.Array  # (4,) w, x, y, z
    pos: jax.Array  # (3,) world
    vel: jax.Array  # (3,) world
    omega_body: jax.Array  # (3,)


class SensorState(NamedTuple):
    """Everything the sensors and their filters remember between samples."""

    vessel_imu: ImuState
    platform_imu: ImuState
    vessel_attitude: AttitudeState
    platform_attitude: AttitudeState
    gps: GpsState
    vessel_vel: jax.Array  # (3,) world velocity at the last sample (for the accelerometer)
    platform_vel: jax.Array


class Readings(NamedTuple):
    """What the controllers see, estimated from the sensors (rad, rad/s, m, m/s, m/s^2)."""

    vessel_rp: jax.Array  # (2,) roll, pitch
    vessel_rates: jax.Array  # (2,)
    platform_rp: jax.Array  # (2,) world roll, pitch of the top plate
    platform_rates: jax.Array  # (2,)
    vertical_accel: jax.Array  # () vessel's world-z acceleration, gravity removed
    gps_pos: jax.Array  # (3,)
    gps_vel: jax.Array  # (3,)
    heading: jax.Array  # ()
    yaw_rate: jax.Array  # () gyro z, bias-corrected


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class SensorSuite:
    """The sensor models' settings (one IMU part for both mounts). Part of the simulator,
    never of a controller: they fix what any controller can achieve."""

    imu: ImuParams = ImuParams()
    attitude: AttitudeParams = AttitudeParams()
    gps: GpsParams = GpsParams()


#: The named suites `eval.py --sensors` and `train.py --sensors` choose from: the sensors as
#: built; the same with the accelerometers' turn-on offset calibrated away; noiseless,
#: bias-free IMUs (the attitude filter still runs, so the wave-induced accelerations it
#: mistakes for tilt remain; Gazebo's IMU, which the paper used, reports the true attitude).
SENSOR_SUITES: dict[str, SensorSuite] = {
    "as-built": SensorSuite(),
    "no-offset": SensorSuite(imu=ImuParams(accel_turn_on_sigma=0.0)),
    "ideal": SensorSuite(imu=ImuParams.noiseless()),
}


def init_sensors(key: jax.Array, vessel: BodyMotion, platform: BodyMotion, suite: SensorSuite) -> SensorState:
    """Fresh biases and drifts; attitude filters start converged on the truth."""
    k_v, k_p, k_g = jax.random.split(key, 3)
    vessel_imu, platform_imu = imu_init(k_v, suite.imu), imu_init(k_p, suite.imu)
    return SensorState(
        vessel_imu=vessel_imu,
        platform_imu=platform_imu,
        vessel_attitude=attitude_init(vessel.quat, vessel_imu.gyro_bias),
        platform_attitude=attitude_init(platform.quat, platform_imu.gyro_bias),
        gps=gps_init(k_g, suite.gps),
        vessel_vel=vessel.vel,
        platform_vel=platform.vel,
    )


def rest_readings(vessel: BodyMotion, platform: BodyMotion) -> Readings:
    """Noise-free readings of a vessel at rest: the first observation of an episode."""
    zero2 = jnp.zeros(2, jnp.float32)
    return Readings(
        vessel_rp=rpy_from_quat(vessel.quat)[:2],
        vessel_rates=zero2,
        platform_rp=rpy_from_quat(platform.quat)[:2],
        platform_rates=zero2,
        vertical_accel=jnp.zeros((), jnp.float32),
        gps_pos=vessel.pos,
        gps_vel=vessel.vel,
        heading=rpy_from_quat(vessel.quat)[2],
        yaw_rate=jnp.zeros((), jnp.float32),
    )


def sense(
    state: SensorState, key: jax.Array, vessel: BodyMotion, platform: BodyMotion, dt: float, suite: SensorSuite
) -> tuple[SensorState, Readings]:
    """Sample every sensor once (one control interval `dt` after the last sample)."""
    k_v, k_p, k_g = jax.random.split(key, 3)
    vessel_imu, gyro_v, accel_v = imu_measure(
        state.vessel_imu, k_v, suite.imu, vessel.omega_body, (vessel.vel - state.vessel_vel) / dt, vessel.quat, dt
    )
    platform_imu, gyro_p, accel_p = imu_measure(
        state.platform_imu, k_p, suite.imu, platform.omega_body, (platform.vel - state.platform_vel) / dt, platform.quat, dt
    )
    vessel_att = attitude_update(state.vessel_attitude, gyro_v, accel_v, dt, suite.attitude)
    platform_att = attitude_update(state.platform_attitude, gyro_p, accel_p, dt, suite.attitude)
    yaw = rpy_from_quat(vessel.quat)[2]
    gps, gps_pos, gps_vel, heading = gps_measure(state.gps, k_g, suite.gps, vessel.pos, vessel.vel, yaw, dt)
    vertical_accel = (quat_to_mat(vessel_att.quat) @ accel_v)[2] - suite.imu.gravity
    new_state = SensorState(vessel_imu, platform_imu, vessel_att, platform_att, gps, vessel.vel, platform.vel)
    readings = Readings(
        vessel_rp=roll_pitch(vessel_att),
        vessel_rates=roll_pitch_rates(vessel_att),
        platform_rp=roll_pitch(platform_att),
        platform_rates=roll_pitch_rates(platform_att),
        vertical_accel=vertical_accel,
        gps_pos=gps_pos,
        gps_vel=gps_vel,
        heading=heading,
        yaw_rate=vessel_att.rate[2],
    )
    return new_state, readings


__all__ = ["SENSOR_SUITES", "BodyMotion", "Readings", "SensorState", "SensorSuite", "init_sensors", "rest_readings", "sense"]
