"""What each ray sees: the nearest of the solids and the sea, merged into one `Surface`.

Every modality casts its rays through `cast`, then shades the result its own way; the
sun direction lives here because both cameras use it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.rendering.geometry import SEA, RenderGeometry, RenderScene, cast_solids
from nest_mjx.rendering.sea import SeaPatch, cast_sea

MIN_COSINE = 0.2  # footprint stretch is capped at 5x on grazing surfaces


class Surface(NamedTuple):
    """The surface point each ray meets (material SKY and t = MISS where none)."""

    t: jax.Array  # (P,) distance along the unit ray (m)
    material: jax.Array  # (P,) int32, geometry's SKY, SEA, HULL, DECK, PAD
    normal: jax.Array  # (P, 3) unit world normal, facing the ray
    pad_xy: jax.Array  # (P, 2) pad-frame point (meaningful on the pad)
    footprint: jax.Array  # (P,) side of the square the pixel covers on the surface (m)


def cast(
    geometry: RenderGeometry, scene: RenderScene, patch: SeaPatch, origin: jax.Array, dirs: jax.Array, pixel_angle: jax.Array
) -> Surface:
    """The nearest surface along each downward unit ray dirs (P, 3) from origin (3,); `pixel_angle` (P,) or () rad."""
    solids = cast_solids(geometry, scene, origin, dirs)
    sea = cast_sea(patch, origin, dirs)
    on_sea = (sea.t < solids.t) & (sea.t > 0.0)
    normal = jnp.where(on_sea[:, None], sea.normal, solids.normal)
    t = jnp.where(on_sea, sea.t, solids.t)
    cosine = jnp.maximum(jnp.abs(jnp.sum(normal * dirs, axis=-1)), MIN_COSINE)
    return Surface(
        t=t,
        material=jnp.where(on_sea, SEA, solids.material).astype(jnp.int32),
        normal=normal,
        pad_xy=solids.pad_xy,
        footprint=jnp.maximum(t, 1e-3) * pixel_angle / cosine,
    )


def sun_direction(elevation_deg: float, azimuth_deg: float) -> jax.Array:
    """Unit world vector toward the sun (azimuth counter-clockwise from +x)."""
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    return jnp.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)], jnp.float32)


def schlick(f0: float, cosine: jax.Array) -> jax.Array:
    """Schlick's Fresnel reflectance at incidence cosine `cosine`."""
    return f0 + (1.0 - f0) * (1.0 - jnp.clip(cosine, 0.0, 1.0)) ** 5


def reflected_elevation(dirs: jax.Array, normal: jax.Array) -> jax.Array:
    """Sine of the elevation (P,) of each ray mirrored off the surface, clipped at the horizon."""
    mirrored = dirs - 2.0 * jnp.sum(dirs * normal, axis=-1, keepdims=True) * normal
    return jnp.clip(mirrored[:, 2], 0.0, 1.0)


__all__ = ["MIN_COSINE", "Surface", "cast", "reflected_elevation", "schlick", "sun_direction"]
