"""Sensor faults injected into the raw samples, before the filters: what `eval.py --fault` evaluates under.

A fault starts `onset_s` after power-on (eval.py: the end of the warm-up, so the filters have
aligned on healthy sensors) and lasts to the end of the episode. It acts on the samples, so the
attitude filters, the low-level layers and every controller only ever see worse readings:

- `imu-frozen`: both IMUs' gyro and accelerometer outputs stuck at their last sample before the
  onset (a hung sensor bus whose driver keeps serving the last register values);
- `imu-delayed`: both IMUs' samples `delay_steps` control steps late (100 ms at the 50 Hz
  control rate; a stalled bus or a driver FIFO backlog), the same values, shifted;
- `imu-biased`: both IMUs offset beyond their datasheet, `gyro_bias` (2 deg/s, twice the +-1 deg/s
  typical zero-rate offset of `ImuParams`) and `accel_bias` (30 mg, ten times the calibrated 3 mg
  residual: an uncalibrated or shocked part) on the body x and y axes, which the filter mistakes
  for tilt (30 mg: 1.7 deg);
- `gps-dropout`: no new GNSS fix (position and Doppler velocity held at the last fix before the
  onset, as an autopilot holds a stale fix); the compass goes on.

Both IMUs fail alike: `SensorSuite.imu` is one part on both mounts. The vessel's sensors only: the
UAV's navigation sensors (`nest_mjx.uav.nav_sensors`) stay healthy. Left out: intermittent faults,
faults of one axis, and any detection or fallback (none of the controllers has one).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.sensors.imu import STANDARD_GRAVITY

_DEG = math.pi / 180.0
KINDS = ("none", "imu-frozen", "imu-delayed", "imu-biased", "gps-dropout")


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class SensorFault:
    """One fault of the suite's sensors (static: hashed into the jit cache); `none` leaves every sample as it is."""

    kind: str = "none"
    onset_s: float = 0.0  # after power-on
    delay_steps: int = 5  # imu-delayed
    gyro_bias: float = 2.0 * _DEG  # imu-biased, rad/s on body x and y
    accel_bias: float = 30e-3 * STANDARD_GRAVITY  # imu-biased, m/s^2 on body x and y

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"fault kind {self.kind!r} is not one of {KINDS}")
        if not (math.isfinite(self.onset_s) and self.onset_s >= 0.0):
            raise ValueError(f"onset_s must be finite and >= 0, got {self.onset_s}")
        if self.delay_steps < 1:
            raise ValueError(f"delay_steps must be >= 1, got {self.delay_steps}")

    @property
    def device(self) -> str | None:
        """Which samples it acts on: `imu` (both IMUs' gyro and accelerometer), `gps` (position, velocity) or None."""
        return None if self.kind == "none" else self.kind.split("-")[0]


#: The named faults of `eval.py --fault` (onset set by eval.py to its warm-up).
FAULTS: dict[str, SensorFault] = {kind: SensorFault(kind) for kind in KINDS}


class FaultState(NamedTuple):
    """What a fault remembers: the samples taken since power-on, the held samples, the samples in the delay line."""

    count: jax.Array  # () int32, the next sample's number (0 at power-on)
    held: jax.Array  # (C, 3) the last sample before the onset (imu-frozen, gps-dropout)
    line: jax.Array  # (delay_steps, C, 3) the last samples, oldest first (imu-delayed)


def fault_init(fault: SensorFault, samples: jax.Array) -> FaultState:
    """The fault's state at power-on, whose first samples (C, 3) fill the hold and the delay line."""
    line = jnp.broadcast_to(samples, (fault.delay_steps if fault.kind == "imu-delayed" else 0, *samples.shape))
    return FaultState(count=jnp.zeros((), jnp.int32), held=samples, line=line)


def fault_apply(fault: SensorFault, state: FaultState, samples: jax.Array, dt: float) -> tuple[FaultState, jax.Array]:
    """(new state, the samples (C, 3) as the faulty sensors give them), one sample `dt` (static) after the last.

    IMU samples are (gyro, accelerometer) pairs, C = 2 per IMU; GPS samples (position, velocity)."""
    on = state.count >= round(fault.onset_s / dt)  # counted, not summed in float32: exact for any episode length
    count = state.count + 1
    if fault.kind in ("imu-frozen", "gps-dropout"):
        out = jnp.where(on, state.held, samples)
        return FaultState(count, out, state.line), out
    if fault.kind == "imu-delayed":
        out = jnp.where(on, state.line[0], samples)
        return FaultState(count, state.held, jnp.concatenate([state.line[1:], samples[None]])), out
    if fault.kind == "imu-biased":
        gyro = jnp.array([fault.gyro_bias, fault.gyro_bias, 0.0], jnp.float32)
        accel = jnp.array([fault.accel_bias, fault.accel_bias, 0.0], jnp.float32)
        bias = jnp.tile(jnp.stack([gyro, accel]), (samples.shape[0] // 2, 1))
        return state._replace(count=count), jnp.where(on, samples + bias, samples)
    return state._replace(count=count), samples


__all__ = ["FAULTS", "KINDS", "FaultState", "SensorFault", "fault_apply", "fault_init"]
