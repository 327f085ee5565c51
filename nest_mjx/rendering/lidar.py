"""The LiDAR's range image: distance to the first surface along each ray of the scan pattern, 0 for no return.

Returns are lost beyond `max_range` and, on water, at random with the incidence-angle
law of `LidarSpec` (the sea mirrors the laser away unless a facet faces the sensor).
Range noise, fog and the other degradations are applied afterwards (`degradation`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from nest_mjx.rendering.camera import LidarSpec
from nest_mjx.rendering.geometry import SEA, SKY
from nest_mjx.rendering.surface import Surface


def water_return_probability(spec: LidarSpec, cos_incidence: jax.Array) -> jax.Array:
    """Chance of a return off the sea at incidence cosine `cos_incidence` (to the local normal)."""
    incidence = jnp.arccos(jnp.clip(cos_incidence, -1.0, 1.0))
    return spec.water_return * jnp.exp(-((incidence / np.radians(spec.water_lobe_deg)) ** 2))


def lidar_ranges(spec: LidarSpec, surface: Surface, dirs: jax.Array, key: jax.Array) -> jax.Array:
    """Range image (rings, azimuths) in m, 0 where nothing returned."""
    cos_incidence = -jnp.sum(surface.normal * dirs, axis=-1)
    p_return = jnp.where(surface.material == SEA, water_return_probability(spec, cos_incidence), 1.0)
    returned = (
        (jax.random.uniform(key, surface.t.shape) < p_return)
        & (surface.material != SKY)
        & (surface.t <= spec.max_range)
    )
    return jnp.where(returned, surface.t, 0.0).reshape(spec.rings, spec.azimuths)


__all__ = ["lidar_ranges", "water_return_probability"]
