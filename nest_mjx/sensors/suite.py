"""The vessel's sensor suite: two MEMS IMUs with attitude filters, GPS and compass.

One IMU sits at the hull frame origin (the design CoM), one on the Nest's top plate;
both are sampled at the control rate. Their accelerometers get the mean acceleration
of the sensor point over the last control interval (finite difference of its velocity:
a boxcar anti-alias filter, as a real IMU's digital low-pass does). Everything starts
from power-on (`init_sensors`): the filters level from their own accelerometers with a
zero gyro-bias estimate, so an episode's first readings are sensor readings and the
filters converge within the episode (`attitude_filter` has the schedule; the cost of
that cold start is measured by `bench/cold_start.py`). A suite may carry a fault
(`nest_mjx.sensors.faults`, `with_fault`), applied to the raw samples before the filters.
Metrics never read these: they use ground truth.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.sensors.attitude_filter import (
    AttitudeParams,
    AttitudeState,
    attitude_init,
    attitude_power_on,
    attitude_update,
    roll_pitch,
    roll_pitch_rates,
)
from nest_mjx.sensors.faults import FAULTS, FaultState, SensorFault, fault_apply, fault_init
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
    fault: FaultState | None = None  # the suite's fault (`SensorSuite.fault`); None without one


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
    #: (3,) deck-relative roll, pitch, heave of the top plate from the leg encoders' forward
    #: kinematics; filled by the simulator (`nest_mjx.sim.nest_attitude`), None straight from `sense`.
    encoder_rph: jax.Array | None = None


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class SensorSuite:
    """The sensor models' settings (one IMU part for both mounts). Part of the simulator,
    never of a controller: they fix what any controller can achieve."""

    imu: ImuParams = ImuParams()
    attitude: AttitudeParams = AttitudeParams()
    gps: GpsParams = GpsParams()
    #: Weight of the vessel filter (x) leg encoders in the platform's roll/pitch estimate
    #: (0 = the platform filter alone; `nest_mjx.sim.nest_attitude`). An estimator setting:
    #: the sensors stay as they are.
    encoder_weight: float = 0.7
    #: A fault of the sensors (`nest_mjx.sensors.faults`; `eval.py --fault`), none as built.
    fault: SensorFault = SensorFault()


#: The named suites `eval.py --sensors` and `train.py --sensors` choose from: the sensors as
#: built; the same with the accelerometers' turn-on offset calibrated away; noiseless,
#: bias-free IMUs (the attitude filter still runs, so the wave-induced accelerations it
#: mistakes for tilt remain; Gazebo's IMU, which the paper used, reports the true attitude).
SENSOR_SUITES: dict[str, SensorSuite] = {
    "as-built": SensorSuite(),
    "no-offset": SensorSuite(imu=ImuParams(accel_turn_on_sigma=0.0)),
    "ideal": SensorSuite(imu=ImuParams.noiseless()),
}


def with_fault(name: str, fault: str = "none", onset_s: float = 0.0) -> SensorSuite:
    """The named suite (`SENSOR_SUITES`) with the named fault (`faults.FAULTS`) from `onset_s` after power-on;
    the named suite itself (equal, so its compilations are reused) for `none`."""
    if fault == "none":
        return SENSOR_SUITES[name]
    return dataclasses.replace(SENSOR_SUITES[name], fault=dataclasses.replace(FAULTS[fault], onset_s=float(onset_s)))


class Samples(NamedTuple):
    """One raw sample of every sensor (body-frame gyro rad/s and accelerometer m/s^2; GPS and compass)."""

    gyro_v: jax.Array
    accel_v: jax.Array
    gyro_p: jax.Array
    accel_p: jax.Array
    gps_pos: jax.Array
    gps_vel: jax.Array
    heading: jax.Array


#: The samples each `SensorFault.device` acts on, in the order `fault_apply` takes them.
_FAULTY = {"imu": ("gyro_v", "accel_v", "gyro_p", "accel_p"), "gps": ("gps_pos", "gps_vel")}


def sample(
    state: SensorState, key: jax.Array, vessel: BodyMotion, platform: BodyMotion, dt: float, suite: SensorSuite
) -> tuple[SensorState, Samples]:
    """Sample both IMUs and the GPS once, `dt` after the last sample, through the suite's fault (the filters are
    not touched). `state.fault` None (power-on): the fault starts from this sample."""
    k_v, k_p, k_g = jax.random.split(key, 3)
    vessel_imu, gyro_v, accel_v = imu_measure(
        state.vessel_imu, k_v, suite.imu, vessel.omega_body, (vessel.vel - state.vessel_vel) / dt, vessel.quat, dt
    )
    platform_imu, gyro_p, accel_p = imu_measure(
        state.platform_imu, k_p, suite.imu, platform.omega_body, (platform.vel - state.platform_vel) / dt, platform.quat, dt
    )
    yaw = rpy_from_quat(vessel.quat)[2]
    gps, gps_pos, gps_vel, heading = gps_measure(state.gps, k_g, suite.gps, vessel.pos, vessel.vel, yaw, dt)
    samples = Samples(gyro_v, accel_v, gyro_p, accel_p, gps_pos, gps_vel, heading)
    fault = state.fault
    if suite.fault.device is not None:
        names = _FAULTY[suite.fault.device]
        clean = jnp.stack([getattr(samples, n) for n in names])
        fault, faulty = fault_apply(suite.fault, fault_init(suite.fault, clean) if fault is None else fault, clean, dt)
        samples = samples._replace(**dict(zip(names, faulty)))
    state = state._replace(
        vessel_imu=vessel_imu, platform_imu=platform_imu, gps=gps, vessel_vel=vessel.vel, platform_vel=platform.vel,
        fault=fault,
    )
    return state, samples


def _readings(state: SensorState, samples: Samples, suite: SensorSuite) -> Readings:
    """What the controllers see, from the filters' estimates and the latest raw samples."""
    vessel_att, platform_att = state.vessel_attitude, state.platform_attitude
    return Readings(
        vessel_rp=roll_pitch(vessel_att),
        vessel_rates=roll_pitch_rates(vessel_att),
        platform_rp=roll_pitch(platform_att),
        platform_rates=roll_pitch_rates(platform_att),
        vertical_accel=(quat_to_mat(vessel_att.quat) @ samples.accel_v)[2] - suite.imu.gravity,
        gps_pos=samples.gps_pos,
        gps_vel=samples.gps_vel,
        heading=samples.heading,
        yaw_rate=vessel_att.rate[2],
    )


def init_sensors(
    key: jax.Array, vessel: BodyMotion, platform: BodyMotion, dt: float, suite: SensorSuite
) -> tuple[SensorState, Readings]:
    """Power-on: fresh biases and drifts, one sample of every sensor, the filters aligned from it.

    Each attitude filter starts level with its own first accelerometer sample (at the
    compass heading), with a zero gyro-bias estimate and its power-on gain schedule
    (`attitude_filter`): no ground truth reaches the estimate. The first readings are
    that sample. The vessel is at rest at power-on (`vessel.vel` is its velocity).
    """
    k_v, k_p, k_g, k_sample = jax.random.split(key, 4)
    blank = attitude_init(jnp.array([1.0, 0.0, 0.0, 0.0], jnp.float32))
    state = SensorState(
        vessel_imu=imu_init(k_v, suite.imu),
        platform_imu=imu_init(k_p, suite.imu),
        vessel_attitude=blank,
        platform_attitude=blank,
        gps=gps_init(k_g, suite.gps),
        vessel_vel=vessel.vel,
        platform_vel=platform.vel,
    )
    state, samples = sample(state, k_sample, vessel, platform, dt, suite)
    state = state._replace(
        vessel_attitude=attitude_power_on(samples.gyro_v, samples.accel_v, samples.heading),
        platform_attitude=attitude_power_on(samples.gyro_p, samples.accel_p, samples.heading),
    )
    return state, _readings(state, samples, suite)


def sense(
    state: SensorState, key: jax.Array, vessel: BodyMotion, platform: BodyMotion, dt: float, suite: SensorSuite
) -> tuple[SensorState, Readings]:
    """Sample every sensor once (one control interval `dt` after the last sample) and update the filters."""
    state, samples = sample(state, key, vessel, platform, dt, suite)
    state = state._replace(
        vessel_attitude=attitude_update(state.vessel_attitude, samples.gyro_v, samples.accel_v, dt, suite.attitude),
        platform_attitude=attitude_update(state.platform_attitude, samples.gyro_p, samples.accel_p, dt, suite.attitude),
    )
    return state, _readings(state, samples, suite)


__all__ = ["SENSOR_SUITES", "BodyMotion", "Readings", "Samples", "SensorState", "SensorSuite", "init_sensors", "sample",
           "sense", "with_fault"]
