"""Consumer GNSS receiver and compass model: noisy, slowly drifting, low-rate fixes.

Position fix = truth + drift + white noise. The drift (ionosphere, troposphere,
orbit/clock and multipath errors, which a single-frequency receiver cannot cancel)
is a first-order Gauss-Markov process per axis, started from its stationary spread
(the receiver has been running before the episode). Velocity (Doppler) fixes carry
white noise only. Fixes come at `rate_hz` and are held between fixes, whatever the
call rate. The compass (heading = yaw, world x towards world y, wrapped to
(-pi, pi]) is sampled at every call: white noise of a given density plus a
per-episode bias.

Left out: fix latency (50-100 ms on u-blox parts), outages and multipath jumps near
the superstructure, the correlation between the axes, and the receiver's own
smoothing of the white part.
"""

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

Array = jax.Array

_DEG = math.pi / 180.0


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class GpsParams:
    """Noise figures of a u-blox M8N/M9N class receiver with a magnetometer compass.

    - rate_hz 5 Hz: M8N's update rate with concurrent GNSS (10-25 Hz are possible
      with fewer constellations; 5 Hz is the common autopilot setting).
    - pos_white_sigma_h / _v 0.1 / 0.2 m: fix-to-fix scatter; vertical is about
      twice horizontal (VDOP ~ 2 HDOP).
    - drift_sigma_h / _v 1.0 / 2.0 m with drift_tau 120 s: the slow error. A
      1.0 m-per-axis Gauss-Markov error moves 0.9 m rms in a minute and 1.4 m over
      many minutes, and has a CEP of 1.2 m, inside the M8N datasheet's 2.5 m CEP
      (measured over 24 h, which includes slower errors than an episode sees).
    - vel_sigma_h / _v 0.05 / 0.1 m/s: M8N datasheet velocity accuracy 0.05 m/s.
    - heading_noise_density 0.15 deg/sqrt(Hz): 1 deg rms at 50 Hz, a magnetometer
      (IST8310/HMC5883 class, ~0.3 uT noise in a ~25 uT horizontal field) next to
      thruster motors and their currents.
    - heading_bias_sigma 2 deg: residual hard/soft-iron calibration and declination
      error, constant over an episode.
    """

    rate_hz: float = 5.0
    pos_white_sigma_h: float = 0.1
    pos_white_sigma_v: float = 0.2
    drift_sigma_h: float = 1.0
    drift_sigma_v: float = 2.0
    drift_tau: float = 120.0
    vel_sigma_h: float = 0.05
    vel_sigma_v: float = 0.1
    heading_noise_density: float = 0.15 * _DEG
    heading_bias_sigma: float = 2.0 * _DEG


class GpsState(NamedTuple):
    """Receiver state: position drift, the held fix, the compass bias, and fix_age,
    the age the held fix will have at the next call (s)."""

    drift: Array
    pos: Array
    vel: Array
    fix_age: Array
    heading_bias: Array


def _per_axis(horizontal: float, vertical: float) -> Array:
    return jnp.array([horizontal, horizontal, vertical], jnp.float32)


def gps_init(key: Array, params: GpsParams) -> GpsState:
    """A fresh episode: stationary drift, compass bias; the first measure call takes a fix."""
    k_drift, k_heading = jax.random.split(key)
    drift_sigma = _per_axis(params.drift_sigma_h, params.drift_sigma_v)
    return GpsState(
        drift=drift_sigma * jax.random.normal(k_drift, (3,)),
        pos=jnp.zeros(3, jnp.float32),
        vel=jnp.zeros(3, jnp.float32),
        fix_age=jnp.asarray(1.0 / params.rate_hz, jnp.float32),
        heading_bias=params.heading_bias_sigma * jax.random.normal(k_heading, ()),
    )


def gps_measure(
    state: GpsState,
    key: Array,
    params: GpsParams,
    pos_world: Array,
    vel_world: Array,
    yaw: Array,
    dt: Array | float,
) -> tuple[GpsState, Array, Array, Array]:
    """One call: (new state, position m, velocity m/s, heading rad), world frame.

    A new fix is taken when the held one is a fix period old (to within dt/2),
    so fixes keep the exact average rate for any dt; otherwise the old one is returned.
    """
    k_drift, k_pos, k_vel, k_heading = jax.random.split(key, 4)
    period = 1.0 / params.rate_hz
    fresh = state.fix_age >= period - dt / 2
    phi = math.exp(-period / params.drift_tau)
    drift_sigma = _per_axis(params.drift_sigma_h, params.drift_sigma_v)
    drift = phi * state.drift + drift_sigma * math.sqrt(1 - phi**2) * jax.random.normal(k_drift, (3,))
    pos_white = _per_axis(params.pos_white_sigma_h, params.pos_white_sigma_v)
    pos_fix = pos_world + drift + pos_white * jax.random.normal(k_pos, (3,))
    vel_fix = vel_world + _per_axis(params.vel_sigma_h, params.vel_sigma_v) * jax.random.normal(k_vel, (3,))
    state = GpsState(
        drift=jnp.where(fresh, drift, state.drift),
        pos=jnp.where(fresh, pos_fix, state.pos),
        vel=jnp.where(fresh, vel_fix, state.vel),
        fix_age=jnp.where(fresh, state.fix_age - period, state.fix_age) + dt,
        heading_bias=state.heading_bias,
    )
    heading_noise = params.heading_noise_density / jnp.sqrt(dt) * jax.random.normal(k_heading, ())
    heading = yaw + state.heading_bias + heading_noise
    return state, state.pos, state.vel, jnp.arctan2(jnp.sin(heading), jnp.cos(heading))
