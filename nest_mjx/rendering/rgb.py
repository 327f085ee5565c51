"""Visible-light shading: diffuse solids under sun and sky, the sea's body colour, sky reflection and sun glint.

Radiance is computed linearly (a white Lambertian plate facing the sun reads about
`sky_ambient + sun`) and gamma-encoded into [0, 1] at the end. The sea is a Fresnel
mirror (Schlick, F0 = 0.02) of a sky that brightens toward the horizon over a dark
upwelling body colour, plus the Cox-Munk glint of the sun off the facets the wave
spectrum does not carry: their mean square slope s2 is Cox and Munk's clean-surface
0.003 + 0.00512 U10 less what the simulated modes already tilt the surface by
(`glint_slope_variance`, at least `glint_min_slope_var`), so the glitter widens with the
wind beyond what the resolved waves spread it:

    L_glint = F(v . h) E_sun p(h) / (4 (n . v) (n . h)^4),  p = exp(-tan^2 b / s2) / (pi s2)

with h the half vector of view and sun and b its angle to the resolved normal. No shadows.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from nest_mjx.rendering.geometry import DECK, HULL, PAD, SEA
from nest_mjx.rendering.marker import MarkerSpec, marker_coverage
from nest_mjx.rendering.surface import Surface, reflected_elevation, schlick

GAMMA = 2.2
WATER_F0 = 0.02
COX_MUNK_MSS = (0.003, 0.00512)  # clean sea: mean square slope = a + b U10 (Cox and Munk 1954)


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class RgbLook:
    """Colours (linear RGB reflectance or radiance) and the light of the visible scene."""

    sun: float = 0.8  # sun irradiance on a surface facing it (radiance of a white Lambertian plate)
    sky_ambient: float = 0.3  # sky irradiance on an upward surface, same units
    zenith: tuple[float, float, float] = (0.20, 0.33, 0.60)  # sky radiance straight up
    horizon: tuple[float, float, float] = (0.65, 0.72, 0.80)
    water: tuple[float, float, float] = (0.006, 0.025, 0.055)  # upwelling body colour of open sea
    hull: tuple[float, float, float] = (0.80, 0.80, 0.78)  # white GRP
    deck: tuple[float, float, float] = (0.30, 0.31, 0.33)  # grey non-slip deck
    pad: tuple[float, float, float] = (0.10, 0.45, 0.20)  # the MJCF pad's green
    white: float = 0.85  # marker's white cells
    black: float = 0.03
    glint_min_slope_var: float = 0.002


def glint_slope_variance(look: RgbLook, wind_speed: jax.Array, resolved: jax.Array) -> jax.Array:
    """Mean square slope of the unresolved facets: Cox-Munk's total at U10 `wind_speed` less the `resolved` one."""
    return jnp.maximum(COX_MUNK_MSS[0] + COX_MUNK_MSS[1] * wind_speed - resolved, look.glint_min_slope_var)


def shade_rgb(
    look: RgbLook, marker: MarkerSpec, surface: Surface, dirs: jax.Array, sun: jax.Array, glint_var: jax.Array
) -> jax.Array:
    """Gamma-encoded colours (P, 3) in [0, 1] of the surfaces rays dirs (P, 3) meet; `glint_var` from `glint_slope_variance`."""
    n = surface.normal
    view = -dirs
    lit = look.sky_ambient * (0.5 + 0.5 * n[:, 2:3]) + look.sun * jnp.maximum(n @ sun, 0.0)[:, None]

    square, white, _ = marker_coverage(marker, surface.pad_xy, surface.footprint)
    pad_albedo = (
        white[:, None] * look.white + (square - white)[:, None] * look.black + (1.0 - square)[:, None] * jnp.asarray(look.pad)
    )
    material = surface.material[:, None]
    albedo = jnp.where(
        material == PAD, pad_albedo, jnp.where(material == HULL, jnp.asarray(look.hull), jnp.asarray(look.deck))
    )
    solid = albedo * lit

    cos_v = jnp.clip(jnp.sum(n * view, axis=-1), 1e-3, 1.0)
    up = reflected_elevation(dirs, n)[:, None]
    sky = jnp.asarray(look.horizon) + (jnp.asarray(look.zenith) - jnp.asarray(look.horizon)) * jnp.sqrt(up)
    half = view + sun
    half = half / jnp.linalg.norm(half, axis=-1, keepdims=True)
    cos_h = jnp.clip(jnp.sum(n * half, axis=-1), 1e-3, 1.0)
    tan2 = (1.0 - cos_h**2) / cos_h**2
    s2 = glint_var
    facets = jnp.exp(-tan2 / s2) / (jnp.pi * s2)
    glint = schlick(WATER_F0, jnp.sum(view * half, axis=-1)) * look.sun * facets / (4.0 * cos_v * cos_h**4)
    glint = jnp.where(sun[2] > 0.0, glint, 0.0)
    sea = jnp.asarray(look.water) + schlick(WATER_F0, cos_v)[:, None] * sky + glint[:, None]

    linear = jnp.where(material == SEA, sea, jnp.where((material == DECK) | (material == HULL) | (material == PAD), solid, sky))
    return jnp.clip(linear, 0.0, 1.0) ** (1.0 / GAMMA)


__all__ = ["COX_MUNK_MSS", "GAMMA", "RgbLook", "glint_slope_variance", "shade_rgb"]
