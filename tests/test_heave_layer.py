"""The heave layer does not park the Nest at a stroke end on the vertical accelerometer's offset.

Found in notebooks/stabiliser_sweep.ipynb (size "full", H100): every active controller spent exactly 20 % of the
scored time at a stroke end at U10 = 2 m/s (Omega_c 0.84) and 7 m/s (Omega_c 5), nearly flat seas, because 2 of each
point's 10 trials drew a vessel-IMU z offset past 4.2 mg (the 3 mg turn-on sigma): the leaky velocity integrator
held a constant offset b at heave_leak_tau * b instead of zero, and the loop turned that into a heave setpoint of
-heave_gain * heave_leak_tau * heave_centering_tau * b = -2.4 s^2 * b, past the 0.10 m half stroke (clipped there).
`low_level.update_setpoint` now subtracts the reading's slow mean (`ACCEL_OFFSET_TAU`) before the leaky integrator;
both tests failed before that.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from nest_mjx.nest.kinematics import NestGeometry
from nest_mjx.sensors.imu import STANDARD_GRAVITY
from nest_mjx.sim.low_level import LowLevelParams, init_setpoint, update_setpoint

DT = 0.02  # s, the simulator's control step


def _heave(vertical_accel: np.ndarray) -> np.ndarray:
    """The heave setpoint (m) at every step of the heave layer alone (no rate command) fed `vertical_accel`."""
    geom, params = NestGeometry(), LowLevelParams()

    def step(setpoint, accel):
        setpoint = update_setpoint(setpoint, jnp.zeros(2), jnp.ones(()), accel, DT, geom, params)
        return setpoint, setpoint.heave

    return np.asarray(jax.jit(lambda a: jax.lax.scan(step, init_setpoint(), a)[1])(jnp.asarray(vertical_accel, jnp.float32)))


@pytest.mark.parametrize("offset_mg", [-6.1, 7.7])  # the two pinned trials of the U10 = 2 m/s, Omega_c 0.84 point
def test_accelerometer_offset_does_not_hold_the_heave_at_a_stroke_end(offset_mg: float) -> None:
    t = np.arange(round(60.0 / DT)) * DT
    heave = _heave(np.full(t.size, offset_mg * 1e-3 * STANDARD_GRAVITY))
    scored = t >= 40.0  # the trials' warm-up
    assert np.max(np.abs(heave[scored])) < 0.01  # m: within 10 % of the half stroke of mid-stroke, not at its end


def test_an_offset_leaves_the_wave_band_heave_as_without_it() -> None:
    """A 0.05 m, 4 s vertical oscillation: the layer as built swings the heave setpoint 0.036 m with no offset,
    0.010 m around -0.095 m with a 6 mg one (pinned at the end); it must swing as without the offset."""
    t = np.arange(round(60.0 / DT)) * DT
    omega = 2.0 * np.pi / 4.0
    wave = -0.05 * omega**2 * np.sin(omega * t)
    swing = lambda h: 0.5 * (h.max() - h.min())  # noqa: E731
    clean = _heave(wave)[t >= 40.0]
    biased = _heave(wave + 6e-3 * STANDARD_GRAVITY)[t >= 40.0]
    assert abs(np.mean(biased)) < 0.01
    assert swing(biased) == pytest.approx(swing(clean), rel=0.15)
