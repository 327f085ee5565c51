"""Low-cost MEMS IMU model: gyro and accelerometer noise, turn-on bias and bias drift.

Each axis of each sensor reads truth + turn-on bias + drift + white noise:
- white noise: a density N (unit/sqrt(Hz)) sampled at the call rate 1/dt, so each
  sample has std N / sqrt(dt) (what an IMU with a ~1/(2 dt) anti-alias bandwidth does);
- turn-on bias: drawn once per episode (`imu_init`), then constant;
- drift: a first-order Gauss-Markov process started at zero, d' = -d / tau + K w,
  discretised exactly. For t << tau it is a random walk (std K sqrt(t)); it levels
  off at K sqrt(tau / 2), and its Allan-deviation floor ("bias instability") is
  about 0.62 K sqrt(tau / 2) (the structure of the Kalibr noise model and of the
  RotorS/PX4 Gazebo IMU plugin, with a correlation time so the drift stays bounded).
The gyro measures the body angular velocity; the accelerometer measures specific
force f = R^T (a - g_vec), g_vec = (0, 0, -g): +g along body z at rest, zero in free
fall, and the vessel's own wave-induced accelerations on top of gravity.

Left out: scale-factor and cross-axis errors, misalignment, g-sensitivity of the
gyro, temperature drift beyond the Gauss-Markov term, quantisation, saturation
(+-2000 deg/s, +-16 g are far from a vessel's motion), sample delay, and lever-arm
effects (the caller passes the acceleration of the sensor point itself).
"""

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.rotations import as_matrix
from waves import GRAVITY

Array = jax.Array

STANDARD_GRAVITY = 9.80665  # m/s^2, for datasheet "mg" and "ug" units
_DEG = math.pi / 180.0


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class ImuParams:
    """Noise figures of one MEMS IMU (static: hashed into the jit cache).

    Defaults are an MPU-6000 / ICM-20602 / BMI088 class part, per axis:
    - gyro_noise_density 0.01 deg/s/sqrt(Hz) (rad/s/sqrt(Hz)): datasheets give
      0.005 (MPU-6000), 0.004 (ICM-20602), 0.014 (BMI088); 0.01 adds a margin for
      board vibration from the thrusters. 0.14 deg/s per sample at 200 Hz.
    - gyro_turn_on_sigma 0.5 deg/s (rad/s): zero-rate offset after factory trim,
      +-1 deg/s typical (BMI088, ICM-20602) read as 2 sigma; a boat never sits
      still long enough for a power-on gyro calibration. Same value as the
      RotorS/PX4 Gazebo plugin (0.0087 rad/s).
    - gyro_bias_walk 2e-4 deg/s/sqrt(s) (rad/s/sqrt(s)) with gyro_bias_tau 1000 s:
      drift levels off at 4.5e-3 deg/s (16 deg/h), a bias instability of ~10 deg/h
      (BMI088 quotes 2 deg/h; MPU-6000-class parts measure 5-20 deg/h).
    - accel_noise_density 200 ug/sqrt(Hz) (m/s^2/sqrt(Hz)): 400 (MPU-6000),
      100 (ICM-20602), 160-190 (BMI088). 0.028 m/s^2 per sample at 200 Hz.
    - accel_turn_on_sigma 3 mg (m/s^2): residual after the usual six-orientation
      accelerometer calibration (raw zero-g offsets are +-20-50 mg). It maps one to
      one onto tilt (3 mg = 0.17 deg) and no filter can remove it: it is the floor
      of the attitude error.
    - accel_bias_walk 1.3e-4 m/s^2/sqrt(s) with accel_bias_tau 300 s: levels off
      at 0.16 mg, a bias instability of ~0.1 mg.
    - gravity: `waves.GRAVITY`, the simulator's |opt.gravity|, so that a body at rest
      reads exactly the gravity the simulator applies (datasheet mg convert with g0).
    """

    gyro_noise_density: float = 0.01 * _DEG
    gyro_turn_on_sigma: float = 0.5 * _DEG
    gyro_bias_walk: float = 2.0e-4 * _DEG
    gyro_bias_tau: float = 1000.0
    accel_noise_density: float = 200e-6 * STANDARD_GRAVITY
    accel_turn_on_sigma: float = 3e-3 * STANDARD_GRAVITY
    accel_bias_walk: float = 1.3e-4
    accel_bias_tau: float = 300.0
    gravity: float = GRAVITY

    @classmethod
    def noiseless(cls) -> "ImuParams":
        """A perfect IMU (no noise, offsets or drift): the reference for what the sensors cost."""
        return cls(
            gyro_noise_density=0.0, gyro_turn_on_sigma=0.0, gyro_bias_walk=0.0,
            accel_noise_density=0.0, accel_turn_on_sigma=0.0, accel_bias_walk=0.0,
        )


class ImuState(NamedTuple):
    """Per-episode biases of one IMU (body frame, rad/s and m/s^2)."""

    gyro_turn_on: Array
    gyro_drift: Array
    accel_turn_on: Array
    accel_drift: Array

    @property
    def gyro_bias(self) -> Array:
        """Total gyro bias now."""
        return self.gyro_turn_on + self.gyro_drift

    @property
    def accel_bias(self) -> Array:
        """Total accelerometer bias now."""
        return self.accel_turn_on + self.accel_drift


def imu_init(key: Array, params: ImuParams) -> ImuState:
    """Draw the turn-on biases of a fresh episode; drifts start at zero."""
    k_gyro, k_accel = jax.random.split(key)
    zeros = jnp.zeros(3, jnp.float32)
    return ImuState(
        gyro_turn_on=params.gyro_turn_on_sigma * jax.random.normal(k_gyro, (3,)),
        gyro_drift=zeros,
        accel_turn_on=params.accel_turn_on_sigma * jax.random.normal(k_accel, (3,)),
        accel_drift=zeros,
    )


def _gauss_markov(drift: Array, key: Array, walk: float, tau: float, dt: Array) -> Array:
    """Exact one-step update of d' = -d / tau + walk * w."""
    phi = jnp.exp(-dt / tau)
    step_std = walk * jnp.sqrt(tau / 2 * (1 - phi**2))
    return phi * drift + step_std * jax.random.normal(key, (3,))


def imu_measure(
    state: ImuState,
    key: Array,
    params: ImuParams,
    omega_body: Array,
    accel_world: Array,
    rot_world_from_body: Array,
    dt: Array | float,
) -> tuple[ImuState, Array, Array]:
    """One IMU sample: (new state, gyro rad/s, accel m/s^2), both in the body frame.

    omega_body: true angular velocity in the body frame (MuJoCo's free-joint qvel[3:6]);
    accel_world: true linear acceleration of the sensor point in the world frame;
    rot_world_from_body: (3, 3) matrix or (4,) quaternion (w, x, y, z);
    dt: time since the previous sample, which sets the white-noise std.
    """
    k_gw, k_gd, k_aw, k_ad = jax.random.split(key, 4)
    state = ImuState(
        gyro_turn_on=state.gyro_turn_on,
        gyro_drift=_gauss_markov(state.gyro_drift, k_gd, params.gyro_bias_walk, params.gyro_bias_tau, dt),
        accel_turn_on=state.accel_turn_on,
        accel_drift=_gauss_markov(state.accel_drift, k_ad, params.accel_bias_walk, params.accel_bias_tau, dt),
    )
    white = 1.0 / jnp.sqrt(dt)
    gyro_noise = params.gyro_noise_density * white * jax.random.normal(k_gw, (3,))
    gyro = omega_body + state.gyro_bias + gyro_noise
    gravity_world = jnp.array([0.0, 0.0, -params.gravity], jnp.float32)
    specific_force = as_matrix(rot_world_from_body).T @ (accel_world - gravity_world)
    accel_noise = params.accel_noise_density * white * jax.random.normal(k_aw, (3,))
    accel = specific_force + state.accel_bias + accel_noise
    return state, gyro, accel
