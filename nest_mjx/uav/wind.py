"""The air the UAV flies in: the sea state's mean wind with a log profile plus Dryden gusts (MIL-F-8785C).

Mean wind: `SeaState.wind_speed` is U10 (m/s at 10 m) blowing toward `wind_direction`;
at height z above mean sea level it is U10 ln(z / z0) / ln(10 / z0), the neutral
log profile over open sea with roughness z0 = 2e-4 m (the vessel's windage uses the
same profile, `hydrostatics.WindParams`), with z held at 1 m and above.

Gusts: the Dryden model in MIL-F-8785C's low-altitude form (h < 1000 ft), h in ft:
  L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
  sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,
with W20 the mean wind at 20 ft (6.1 m); u along the mean wind, v across it, w up.
Shaping filters, with T = L / V and V the speed at which the turbulence is carried past
the vehicle (Taylor's frozen field: the mean wind there, at least `min_airspeed`, since a
hovering UAV has no airspeed of its own):
  H_u = sigma_u sqrt(2 T / pi) / (1 + T s),
  H_v,w = sigma sqrt(T / pi) (1 + sqrt(3) T s) / (1 + T s)^2,
discretised exactly (the transition and the noise covariance of each filter over one
step in closed form, so any dt keeps each component's variance at sigma^2). The spec
holds h at 10 ft and above; so does this. The gust is uniform over the vehicle
(no rotational gusts, no spatial gradient across the 0.5 m airframe).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

Array = jax.Array

_FT = 0.3048


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class AirParams:
    """Wind-profile and turbulence settings (see the module docstring for their sources)."""

    roughness: float = 2e-4  # m, open sea
    reference_height: float = 10.0  # m, the height of U10
    min_height: float = 1.0  # m, the profile is held below this
    gust_min_height: float = 10.0 * _FT  # MIL-F-8785C's lowest altitude
    min_airspeed: float = 1.0  # m/s, floor of the speed that carries the turbulence past
    turbulence: float = 1.0  # scales every sigma (0: mean wind only)


class GustState(NamedTuple):
    """Dryden filter states: u (first order), v and w (second order, two states each), m/s."""

    u: Array  # ()
    v: Array  # (2,)
    w: Array  # (2,)


def profile_factor(height: Array, params: AirParams) -> Array:
    """U(z) / U10 of the log profile at `height` above mean sea level."""
    z = jnp.maximum(height, params.min_height)
    return jnp.log(z / params.roughness) / math.log(params.reference_height / params.roughness)


def mean_wind(wind_speed: Array, wind_direction: Array, height: Array, params: AirParams) -> Array:
    """World-frame mean wind (3,) at `height`, from the sea state's U10 and direction of travel."""
    speed = wind_speed * profile_factor(height, params)
    return jnp.stack([speed * jnp.cos(wind_direction), speed * jnp.sin(wind_direction), jnp.zeros_like(speed)])


def _dryden_scales(wind_speed: Array, height: Array, params: AirParams) -> tuple[Array, Array, Array, Array]:
    """(sigma_uv, sigma_w, T_uv, T_w) of MIL-F-8785C's low-altitude model at `height`."""
    h_ft = jnp.maximum(height, params.gust_min_height) / _FT
    w20 = wind_speed * profile_factor(jnp.asarray(20.0 * _FT), params)
    base = 0.177 + 0.000823 * h_ft
    sigma_w = params.turbulence * 0.1 * w20
    sigma_uv = sigma_w / base**0.4
    carried = jnp.maximum(wind_speed * profile_factor(height, params), params.min_airspeed)
    return sigma_uv, sigma_w, h_ft * _FT / base**1.2 / carried, h_ft * _FT / carried


def _second_order_noise(step: Array) -> Array:
    """Cholesky factor (2, 2) of the one-step noise covariance of the unit-variance (1 + sqrt3 Ts)/(1 + Ts)^2 chain.

    With a = dt / T the covariance is [[J0, J1], [J1, J2]], J_n = integral_0^a u^n e^(-2u) du
    (stationary: [[1/2, 1/4], [1/4, 1/4]], output variance 1).
    """
    e = jnp.exp(-2.0 * step)
    j0 = (1.0 - e) / 2.0
    j1 = (1.0 - e * (1.0 + 2.0 * step)) / 4.0
    j2 = (1.0 - e * (1.0 + 2.0 * step + 2.0 * step**2)) / 4.0
    l11 = jnp.sqrt(j0)
    l21 = j1 / jnp.maximum(l11, 1e-12)
    l22 = jnp.sqrt(jnp.maximum(j2 - l21**2, 0.0))
    return jnp.array([[l11, 0.0], [l21, l22]])


def _second_order_output(x: Array) -> Array:
    """y = x2 + sqrt(3) (x1 - x2): the (1 + sqrt3 T s) numerator applied to the chain's states."""
    return x[1] + math.sqrt(3.0) * (x[0] - x[1])


def gust_init(key: Array) -> GustState:
    """Unit-variance stationary filter states (scaled by sigma when read)."""
    k_u, k_v, k_w = jax.random.split(key, 3)
    chol = jnp.array([[math.sqrt(0.5), 0.0], [0.25 / math.sqrt(0.5), math.sqrt(0.25 - 0.125)]])
    return GustState(
        u=jax.random.normal(k_u, ()),
        v=chol @ jax.random.normal(k_v, (2,)),
        w=chol @ jax.random.normal(k_w, (2,)),
    )


def gust_step(state: GustState, key: Array, wind_speed: Array, height: Array, dt: float, params: AirParams) -> GustState:
    """Advance the unit-variance Dryden filters by dt at `height` (exact discretisation)."""
    _, _, t_uv, t_w = _dryden_scales(wind_speed, height, params)
    k_u, k_v, k_w = jax.random.split(key, 3)
    a_u = dt / t_uv
    u = jnp.exp(-a_u) * state.u + jnp.sqrt(1.0 - jnp.exp(-2.0 * a_u)) * jax.random.normal(k_u, ())

    def chain(x: Array, step: Array, k: Array) -> Array:
        phi = jnp.exp(-step) * jnp.array([[1.0, 0.0], [step, 1.0]])
        return phi @ x + _second_order_noise(step) @ jax.random.normal(k, (2,))

    return GustState(u=u, v=chain(state.v, dt / t_uv, k_v), w=chain(state.w, dt / t_w, k_w))


def gust_velocity(state: GustState, wind_speed: Array, wind_direction: Array, height: Array, params: AirParams) -> Array:
    """World-frame gust velocity (3,): (u, v, w) scaled by their sigmas, u along the mean wind."""
    sigma_uv, sigma_w, _, _ = _dryden_scales(wind_speed, height, params)
    u, v, w = sigma_uv * state.u, sigma_uv * _second_order_output(state.v), sigma_w * _second_order_output(state.w)
    c, s = jnp.cos(wind_direction), jnp.sin(wind_direction)
    return jnp.stack([c * u - s * v, s * u + c * v, w])


__all__ = ["GustState", "AirParams", "gust_init", "gust_step", "gust_velocity", "mean_wind", "profile_factor"]
