"""Omnidirectional wind-wave spectra S(k) in m^3, as functions of wavenumber k (rad/m).

Every spectrum here satisfies: surface-elevation variance = integral of S(k) dk over
k > 0. They are pure jax.numpy functions, safe under jit, vmap and grad, and accept
numpy or jax arrays (broadcasting `k` against the sea-state parameters). All use
deep-water gravity waves, w = sqrt(g k), except ECKV, which keeps the capillary
correction in the phase speed as Elfouhaily et al. define it.

Wind heights: `eckv` and `jonswap` take U10 (wind at 10 m); `pierson_moskowitz`
takes the wind at 19.5 m, the height of the classic fit (Hs = 0.21 U19.5^2 / g).
"""

from __future__ import annotations

import jax.numpy as jnp
from jax.typing import ArrayLike

GRAVITY = 9.81  # m/s^2: the one g of the project (the MJCF's opt.gravity, the IMU's reference)
VON_KARMAN = 0.41

# Elfouhaily et al. (1997) constants.
ECKV_CM = 0.23  # m/s, minimum phase speed (gravity-capillary)
ECKV_KM = 370.0  # rad/m, wavenumber of the phase-speed minimum
OMEGA_C_FULLY_DEVELOPED = 0.84
OMEGA_C_RANGE = (0.84, 5.0)  # inverse wave age: fully developed .. very young sea

JONSWAP_FULLY_DEVELOPED_FETCH = 2.2e4  # dimensionless g F / U10^2


def _safe_k(k: ArrayLike) -> jnp.ndarray:
    """k clamped away from zero so that k^-n stays finite (S -> 0 there anyway)."""
    return jnp.maximum(jnp.asarray(k, jnp.float32), 1e-6)


def eckv_friction_velocity(wind_speed: ArrayLike, omega_c: ArrayLike) -> jnp.ndarray:
    """Friction velocity u* (m/s) from U10 through the roughness length of ECKV eq. 66.

    z0 = 3.7e-5 (U10^2 / g) (U10 / c_p)^0.9, and U10 / c_p is the inverse wave age.
    """
    u = jnp.maximum(jnp.asarray(wind_speed, jnp.float32), 1e-3)
    z0 = 3.7e-5 * u**2 / GRAVITY * jnp.asarray(omega_c, jnp.float32) ** 0.9
    return VON_KARMAN * u / jnp.log(10.0 / z0)


def eckv_peak_wavenumber(wind_speed: ArrayLike, omega_c: ArrayLike = OMEGA_C_FULLY_DEVELOPED) -> jnp.ndarray:
    """Spectral peak k_p = g Omega_c^2 / U10^2 (rad/m)."""
    u = jnp.maximum(jnp.asarray(wind_speed, jnp.float32), 1e-3)
    return GRAVITY * jnp.asarray(omega_c, jnp.float32) ** 2 / u**2


def _eckv_phase_speed(k: jnp.ndarray) -> jnp.ndarray:
    return jnp.sqrt(GRAVITY / k * (1.0 + (k / ECKV_KM) ** 2))


def eckv(k: ArrayLike, wind_speed: ArrayLike, omega_c: ArrayLike = OMEGA_C_FULLY_DEVELOPED) -> jnp.ndarray:
    """Elfouhaily-Chapron-Katsaros-Vandemark (1997) spectrum, long- plus short-wave parts.

    S(k) = (B_l + B_h) / k^3 with the curvature spectra B_l (gravity range, JONSWAP-like
    peak) and B_h (capillary-gravity range). At low wind (U10 below ~2.7 m/s)
    alpha_m = 0.01 (1 + ln(u*/c_m)) turns negative; it is clamped at zero so S >= 0.
    """
    k = _safe_k(k)
    u = jnp.maximum(jnp.asarray(wind_speed, jnp.float32), 1e-3)
    omega_c = jnp.asarray(omega_c, jnp.float32)
    kp = eckv_peak_wavenumber(u, omega_c)
    cp = jnp.sqrt(GRAVITY / kp)
    c = _eckv_phase_speed(k)
    ustar = eckv_friction_velocity(u, omega_c)

    gamma = jnp.where(omega_c <= 1.0, 1.7, 1.7 + 6.0 * jnp.log10(jnp.maximum(omega_c, 1.0)))
    sigma = 0.08 * (1.0 + 4.0 * omega_c**-3)
    alpha_p = 6e-3 * omega_c**0.55
    ratio = jnp.log(ustar / ECKV_CM)
    alpha_m = 0.01 * jnp.where(ustar <= ECKV_CM, 1.0 + ratio, 1.0 + 3.0 * ratio)
    alpha_m = jnp.maximum(alpha_m, 0.0)

    l_pm = jnp.exp(-1.25 * (kp / k) ** 2)
    big_gamma = jnp.exp(-((jnp.sqrt(k / kp) - 1.0) ** 2) / (2.0 * sigma**2))
    j_p = gamma**big_gamma
    f_p = l_pm * j_p * jnp.exp(-omega_c / jnp.sqrt(10.0) * (jnp.sqrt(k / kp) - 1.0))
    f_m = l_pm * j_p * jnp.exp(-0.25 * (k / ECKV_KM - 1.0) ** 2)
    b_long = 0.5 * alpha_p * (cp / c) * f_p
    b_short = 0.5 * alpha_m * (ECKV_CM / c) * f_m
    return (b_long + b_short) / k**3


def _frequency_to_wavenumber(s_omega: jnp.ndarray, k: jnp.ndarray) -> jnp.ndarray:
    """S(k) = S(w) dw/dk for deep water, w = sqrt(g k)."""
    return s_omega * 0.5 * jnp.sqrt(GRAVITY / k)


def pierson_moskowitz(k: ArrayLike, wind_speed: ArrayLike) -> jnp.ndarray:
    """Fully developed Pierson-Moskowitz (1964) sea, wind at 19.5 m.

    S(w) = alpha g^2 w^-5 exp(-beta (g / (U w))^4), alpha = 8.1e-3, beta = 0.74, which
    gives Hs = 4 sqrt(m0) = 0.209 U^2 / g.
    """
    k = _safe_k(k)
    u = jnp.maximum(jnp.asarray(wind_speed, jnp.float32), 1e-3)
    w = jnp.sqrt(GRAVITY * k)
    s_omega = 8.1e-3 * GRAVITY**2 * w**-5 * jnp.exp(-0.74 * (GRAVITY / (u * w)) ** 4)
    return _frequency_to_wavenumber(s_omega, k)


def jonswap(k: ArrayLike, wind_speed: ArrayLike, fetch: ArrayLike, gamma: ArrayLike = 3.3) -> jnp.ndarray:
    """Fetch-limited JONSWAP (Hasselmann et al. 1973), U10 and fetch in m.

    w_p = 22 (g^2 / (U10 F))^(1/3), alpha = 0.076 (U10^2 / (F g))^0.22, peak width
    sigma = 0.07 below and 0.09 above w_p. The dimensionless fetch g F / U10^2 is capped
    at 2.2e4, where the sea is fully developed (the X_0 of ECKV): a longer fetch adds no
    energy, and the fetch laws extrapolated beyond it would.
    """
    k = _safe_k(k)
    u = jnp.maximum(jnp.asarray(wind_speed, jnp.float32), 1e-3)
    fetch = jnp.clip(jnp.asarray(fetch, jnp.float32), 1.0, JONSWAP_FULLY_DEVELOPED_FETCH * u**2 / GRAVITY)
    w = jnp.sqrt(GRAVITY * k)
    w_p = 22.0 * (GRAVITY**2 / (u * fetch)) ** (1.0 / 3.0)
    alpha = 0.076 * (u**2 / (fetch * GRAVITY)) ** 0.22
    sigma = jnp.where(w <= w_p, 0.07, 0.09)
    peak = jnp.asarray(gamma, jnp.float32) ** jnp.exp(-((w - w_p) ** 2) / (2.0 * sigma**2 * w_p**2))
    s_omega = alpha * GRAVITY**2 * w**-5 * jnp.exp(-1.25 * (w_p / w) ** 4) * peak
    return _frequency_to_wavenumber(s_omega, k)


def eckv_omega_c_from_fetch(wind_speed: ArrayLike, fetch_m: ArrayLike) -> jnp.ndarray:
    """Inverse wave age of a fetch-limited sea (ECKV eq. 37): Omega_c = 0.84 tanh((X / X0)^0.4)^-0.75.

    X = g x / U10^2 is the dimensionless fetch, X0 = 2.2e4; the result is clamped to
    the fully developed 0.84 (the formula dips a hair below it at very long fetch).
    A 6 m/s wind over 100 km of water gives 1.0, a 2 m/s wind 0.85.
    """
    u = jnp.asarray(wind_speed, jnp.float32)
    x = GRAVITY * jnp.asarray(fetch_m, jnp.float32) / (u * u)
    omega_c = OMEGA_C_FULLY_DEVELOPED * jnp.tanh((x / JONSWAP_FULLY_DEVELOPED_FETCH) ** 0.4) ** -0.75
    return jnp.clip(omega_c, OMEGA_C_FULLY_DEVELOPED, OMEGA_C_RANGE[1])


def significant_wave_height(spectrum_values: ArrayLike, k: ArrayLike) -> jnp.ndarray:
    """Hs = 4 sqrt(integral S dk), trapezoidal over the last axis of a sampled spectrum."""
    s = jnp.asarray(spectrum_values)
    return 4.0 * jnp.sqrt(jnp.trapezoid(s, jnp.asarray(k), axis=-1))


__all__ = [
    "GRAVITY",
    "OMEGA_C_RANGE",
    "eckv",
    "eckv_friction_velocity",
    "eckv_omega_c_from_fetch",
    "eckv_peak_wavenumber",
    "jonswap",
    "pierson_moskowitz",
    "significant_wave_height",
]
