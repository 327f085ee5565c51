"""Long-wave infrared shading: apparent temperatures of sea, hull, deck, pad and the heated marker.

The sea is a near-blackbody at its bulk temperature that mirrors a cold sky: apparent
T = e T_sea + (1 - e) T_sky(reflected ray), with the emissivity e = 1 - F falling toward
grazing incidence (Schlick, F0 = 0.02 in the 8-14 um band) and the sky's brightness
temperature rising from `sky_zenith_c` overhead to the air's at the horizon. Solids sit
at the air's temperature plus solar heating on their sunlit faces; the marker's heated
border adds `MarkerSpec.heated_kelvin`. Temperatures are linear in radiance here (a fine
approximation over tens of kelvin) and the image is the apparent temperature scaled
linearly from `span_c` onto [0, 1].
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from nest_mjx.rendering.geometry import DECK, HULL, PAD, SEA
from nest_mjx.rendering.marker import MarkerSpec, marker_coverage
from nest_mjx.rendering.surface import Surface, reflected_elevation, schlick

WATER_LWIR_F0 = 0.02


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class ThermalLook:
    """Temperatures (deg C) of the infrared scene and the camera's display span."""

    air_c: float = 15.0
    sea_c: float = 14.0
    sky_zenith_c: float = -30.0  # clear-sky brightness temperature straight up
    hull_c: float = 16.0  # GRP, before the sun
    deck_c: float = 17.0
    pad_c: float = 18.0
    solar_kelvin: float = 12.0  # heating of a surface facing the sun
    span_c: tuple[float, float] = (-10.0, 60.0)  # apparent temperatures mapped to 0 and 1


def apparent_temperature(
    look: ThermalLook, marker: MarkerSpec, surface: Surface, dirs: jax.Array, sun: jax.Array
) -> jax.Array:
    """Apparent temperature (P,) in deg C of the surfaces rays dirs (P, 3) meet."""
    n = surface.normal
    solar = look.solar_kelvin * jnp.maximum(n @ sun, 0.0)
    _, _, heated = marker_coverage(marker, surface.pad_xy, surface.footprint)
    material = surface.material
    solid = solar + jnp.where(
        material == PAD, look.pad_c + heated * marker.heated_kelvin, jnp.where(material == HULL, look.hull_c, look.deck_c)
    )
    reflectance = schlick(WATER_LWIR_F0, -jnp.sum(n * dirs, axis=-1))
    sky = look.air_c + (look.sky_zenith_c - look.air_c) * reflected_elevation(dirs, n)
    sea = (1.0 - reflectance) * look.sea_c + reflectance * sky
    return jnp.where(material == SEA, sea, jnp.where((material == DECK) | (material == HULL) | (material == PAD), solid, look.air_c))


def to_display(look: ThermalLook, celsius: jax.Array) -> jax.Array:
    """Apparent temperature scaled from `span_c` onto [0, 1] (clipped)."""
    lo, hi = look.span_c
    return jnp.clip((celsius - lo) / (hi - lo), 0.0, 1.0)


__all__ = ["ThermalLook", "apparent_temperature", "to_display"]
