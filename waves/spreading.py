"""Directional spreading functions D(k, theta), normalised so that the integral over theta is 1.

`theta` is the angle between a wave component's direction of travel and the wind's
direction of travel (radians). Both are pure jax.numpy, jit/vmap/grad-safe.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax.scipy.special import gammaln
from jax.typing import ArrayLike

from waves.spectra import ECKV_CM, _eckv_phase_speed, _safe_k, eckv_friction_velocity, eckv_peak_wavenumber


def cos_2s(theta: ArrayLike, s: ArrayLike = 5.0) -> jnp.ndarray:
    """Longuet-Higgins cos-2s spreading: C(s) cos^(2s)(theta / 2) over (-pi, pi].

    C(s) = Gamma(s + 1) / (2 sqrt(pi) Gamma(s + 1/2)). It puts no energy exactly
    upwind (theta = pi) but some on the upwind half-plane.
    """
    s = jnp.asarray(s, jnp.float32)
    log_c = gammaln(s + 1.0) - gammaln(s + 0.5) - jnp.log(2.0 * jnp.sqrt(jnp.pi))
    return jnp.exp(log_c) * jnp.abs(jnp.cos(0.5 * jnp.asarray(theta, jnp.float32))) ** (2.0 * s)


def eckv_spreading(
    k: ArrayLike,
    theta: ArrayLike,
    wind_speed: ArrayLike,
    omega_c: ArrayLike = 0.84,
    folded: bool = True,
) -> jnp.ndarray:
    """Elfouhaily et al. (1997) spreading, (1 + Delta(k) cos 2 theta) / (2 pi).

    Delta(k) = tanh(ln2/4 + 4 (c/c_p)^2.5 + 0.13 (u*/c_m) (c_m/c)^2.5). The function
    is symmetric front to back; `folded=True` moves the upwind half onto the downwind
    half-plane (doubling it there), so that no wave travels against the wind.
    """
    k = _safe_k(k)
    theta = jnp.asarray(theta, jnp.float32)
    kp = eckv_peak_wavenumber(wind_speed, omega_c)
    c = _eckv_phase_speed(k)
    cp = jnp.sqrt(9.81 / kp)
    ustar = eckv_friction_velocity(wind_speed, omega_c)
    a_m = 0.13 * ustar / ECKV_CM
    delta = jnp.tanh(jnp.log(2.0) / 4.0 + 4.0 * (c / cp) ** 2.5 + a_m * (ECKV_CM / c) ** 2.5)
    d = (1.0 + delta * jnp.cos(2.0 * theta)) / (2.0 * jnp.pi)
    if folded:
        d = jnp.where(jnp.cos(theta) >= 0.0, 2.0 * d, 0.0)
    return d


__all__ = ["cos_2s", "eckv_spreading"]
