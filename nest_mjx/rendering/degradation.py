"""Sensor degradations: which are drawn per episode and per modality, and how a drawn one spoils a render.

As the stabiliser's `SensorSuite` does for its IMUs, a frozen `RenderSuite` names what is
simulated: one `ModalityFaults` per modality (None: the modality is not rendered at all
and always arrives dropped), holding its nominal noise and the per-episode chances of
each degradation. `draw_degradation` turns a key into a `Degradation` (arrays only, so
the env keeps it in its state and puts it in its info); the `degrade_*` functions apply
it to each clean render, with a per-render key for the noise:
- contrast (glare or fog): cameras blend toward a veil, c I + (1 - c) veil (a bright
  haze in RGB, the scene mean in thermal); the LiDAR keeps a return at range r with
  probability c^(r / FOG_RANGE_M);
- occlusion: a soft disc (dirt or a droplet on the window) at a drawn place, showing
  the occluder's value in the cameras and no returns in the LiDAR;
- noise: Gaussian, the nominal sigma times `noisy_gain` when the episode is noisy;
- dropout: the whole modality blank (zeros) and its mask bit 0.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

MODALITIES = ("rgb", "thermal", "lidar")
FOG_RANGE_M = 10.0  # a fogged LiDAR keeps the fraction `contrast` of its returns at this range
OCCLUDER_EDGE = 0.04  # soft edge of an occluder, in image fractions


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class ModalityFaults:
    """One modality's nominal noise (1 sigma, output units) and per-episode degradation chances."""

    noise: float = 0.0
    p_noisy: float = 0.0
    noisy_gain: float = 5.0
    p_occluded: float = 0.0
    occluder_radius: tuple[float, float] = (0.15, 0.35)  # fractions of the image side
    p_fogged: float = 0.0
    fog_contrast: tuple[float, float] = (0.2, 0.6)  # contrast kept under glare or fog
    p_dropped: float = 0.0


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class RenderSuite:
    """What is simulated for each modality; None leaves it unrendered (always dropped)."""

    rgb: ModalityFaults | None = ModalityFaults()
    thermal: ModalityFaults | None = ModalityFaults()
    lidar: ModalityFaults | None = ModalityFaults()

    def faults(self) -> tuple[ModalityFaults | None, ...]:
        """The modalities' faults in `MODALITIES` order."""
        return self.rgb, self.thermal, self.lidar


_AS_BUILT = (ModalityFaults(noise=0.01), ModalityFaults(noise=0.003), ModalityFaults(noise=0.02))


def _degraded(nominal: ModalityFaults) -> ModalityFaults:
    return dataclasses.replace(nominal, p_noisy=0.2, p_occluded=0.2, p_fogged=0.2, p_dropped=0.1)


#: The named suites: noiseless and fault-free; the sensors' nominal noise (RGB 1 % of full
#: scale, thermal 0.2 K on the 70 K span, LiDAR 2 cm) with no faults; nominal noise plus
#: every degradation (noisy, occluded, fogged 20 % of episodes each, dropped 10 %) drawn
#: independently per modality; and the as-built cameras without a LiDAR.
RENDER_SUITES: dict[str, RenderSuite] = {
    "ideal": RenderSuite(),
    "as-built": RenderSuite(*_AS_BUILT),
    "degraded": RenderSuite(*(_degraded(f) for f in _AS_BUILT)),
    "no-lidar": RenderSuite(_AS_BUILT[0], _AS_BUILT[1], None),
}


class Degradation(NamedTuple):
    """One episode's draw for every modality (leading axis: `MODALITIES`)."""

    dropped: jax.Array  # (3,) bool
    noise_gain: jax.Array  # (3,) multiplies the nominal noise
    occluder: jax.Array  # (3, 3) centre row, centre column, radius as image fractions; radius 0: none
    contrast: jax.Array  # (3,) 1 = clear


def no_degradation() -> Degradation:
    """The draw of a clear episode: nothing dropped, occluded or fogged, nominal noise."""
    return Degradation(
        dropped=jnp.zeros(3, bool), noise_gain=jnp.ones(3), occluder=jnp.zeros((3, 3)), contrast=jnp.ones(3)
    )


def draw_degradation(suite: RenderSuite, key: jax.Array) -> Degradation:
    """Draw one episode's degradations, independently per modality; unsimulated modalities are dropped."""
    u = jax.random.uniform(key, (len(MODALITIES), 8))  # per modality: 4 flags, radius, centre (2), contrast
    rows = []
    for faults, (*flags, radius, row, col, contrast) in zip(suite.faults(), u):
        if faults is None:
            rows.append((True, 1.0, jnp.zeros(3), 1.0))
            continue
        chances = (faults.p_noisy, faults.p_occluded, faults.p_fogged, faults.p_dropped)
        noisy, occluded, fogged, dropped = (flag < p for flag, p in zip(flags, chances))
        lo, hi = faults.occluder_radius
        fog_lo, fog_hi = faults.fog_contrast
        centre = 0.15 + 0.7 * jnp.stack([row, col])
        rows.append((
            dropped,
            jnp.where(noisy, faults.noisy_gain, 1.0),
            jnp.concatenate([centre, jnp.where(occluded, lo + (hi - lo) * radius, 0.0)[None]]),
            jnp.where(fogged, fog_lo + (fog_hi - fog_lo) * contrast, 1.0),
        ))
    dtypes = (jnp.bool_, jnp.float32, jnp.float32, jnp.float32)  # strong types: one jit cache entry for every draw
    return Degradation(*(jnp.stack([jnp.asarray(row[f]) for row in rows]).astype(dtypes[f]) for f in range(4)))


def _occluder_weight(shape: tuple[int, int], occluder: jax.Array) -> jax.Array:
    """Soft disc (H, W) in [0, 1]: 1 inside the occluder, 0 outside (image-fraction coordinates)."""
    rows = (jnp.arange(shape[0]) + 0.5) / shape[0]
    cols = (jnp.arange(shape[1]) + 0.5) / shape[1]
    dist = jnp.hypot(rows[:, None] - occluder[0], cols[None, :] - occluder[1])
    return jnp.where(occluder[2] > 0.0, jnp.clip((occluder[2] - dist) / OCCLUDER_EDGE + 0.5, 0.0, 1.0), 0.0)


def _modality(draw: Degradation, index: int) -> Degradation:
    return Degradation(*(x[index] for x in draw))


def degrade_camera(
    image: jax.Array, faults: ModalityFaults, draw: Degradation, index: int, key: jax.Array, veil: jax.Array, occluder_value: jax.Array | float
) -> jax.Array:
    """A camera image (H, W) or (H, W, C) in [0, 1] after modality `index`'s draw."""
    own = _modality(draw, index)
    image = own.contrast * image + (1.0 - own.contrast) * veil
    weight = _occluder_weight(image.shape[:2], own.occluder).reshape(image.shape[:2] + (1,) * (image.ndim - 2))
    image = image + weight * (occluder_value - image)
    image = image + faults.noise * own.noise_gain * jax.random.normal(key, image.shape)
    return jnp.where(own.dropped, 0.0, jnp.clip(image, 0.0, 1.0))


def degrade_lidar(ranges: jax.Array, faults: ModalityFaults, draw: Degradation, index: int, key: jax.Array) -> jax.Array:
    """A range image (rings, azimuths) in m (0 = no return) after modality `index`'s draw."""
    own = _modality(draw, index)
    k_fog, k_noise = jax.random.split(key)
    kept = jax.random.uniform(k_fog, ranges.shape) < own.contrast ** (ranges / FOG_RANGE_M)
    kept &= _occluder_weight(ranges.shape, own.occluder) < 0.5
    noisy = ranges + faults.noise * own.noise_gain * jax.random.normal(k_noise, ranges.shape)
    return jnp.where(own.dropped | ~kept | (ranges <= 0.0), 0.0, jnp.maximum(noisy, 1e-3))


__all__ = [
    "FOG_RANGE_M",
    "MODALITIES",
    "RENDER_SUITES",
    "Degradation",
    "ModalityFaults",
    "RenderSuite",
    "degrade_camera",
    "degrade_lidar",
    "draw_degradation",
    "no_degradation",
]

