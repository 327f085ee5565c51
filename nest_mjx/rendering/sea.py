"""The sea surface at render quality: the wave mode sum on a fine patch under the UAV, and rays against it.

The simulator's 64 x 64 FFT grid, sampled bilinearly, misses ~30 % of the rms slope: glint
and LiDAR incidence would be faceted. Evaluating the mode sum at every ray's hit points
(a few thousand rays x ~2000 modes x the intersection's iterations, per env) costs tens
of times more than needed, so the renderer evaluates the exact mode sum once per render
on a `patch` x `patch` grid centred under the UAV and wide enough for every ray (the
wave amplitude bounded by 4 rms heights), as a separable DFT, two small complex matmuls:

    eta(x_i, y_j) = Re sum_{ky} e^{i ky y_j} sum_{kx >= 0} w_kx H(kx, ky, t) e^{i kx x_i}

(w = 1 on the kx = 0 column, 2 elsewhere: the half spectrum's Hermitian partners), and
the same for the slopes i kx H and i ky H. At 12 m altitude the default 128-node patch
has ~0.28 m spacing, finer than an RGB pixel's footprint (0.375 m at nadir), so
bilinear reads of it are at pixel quality. A ray meets the surface after a few Newton
steps on f(s) = z(s) - eta(xy(s)) from the mean plane, with the patch's analytic slopes
as f's derivative; normals come from the same slopes. On the rough test sea the hits lie
within 1.4 mm of the surface and their slopes are off by 0.9 % of the rms slope, against
31 % for the simulator's grid sampled bilinearly (tests/test_rendering.py). Linear
(non-choppy) seas only.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from waves.field import WaveGrid, WaveSpectrum, dispersion_cycles, wrap_time

NEWTON_STEPS = 4
AMPLITUDE_SIGMAS = 4.0  # wave crests and troughs the patch must hold, in rms heights


class SeaPatch(NamedTuple):
    """Height and slopes of the sea on a square grid of nodes; [channel, iy, ix], node [0, 0] at `origin`."""

    origin: jax.Array  # (2,) world xy
    spacing: jax.Array  # () m
    channels: jax.Array  # (3, M, M) height, d eta/dx, d eta/dy
    amplitude: jax.Array  # () bound on |eta| (AMPLITUDE_SIGMAS rms heights)
    slope_variance: jax.Array  # () mean square slope of the tile's modes (what the patch resolves at most)


def mode_amplitudes(grid: WaveGrid, spectrum: WaveSpectrum, t: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Integer wavenumbers (my (N, 1), mx (1, N//2+1)) and the complex amplitudes H(k, t) of one sea state.

    `spectrum` is one sea state's (no batch axis): h0 and h0_neg_conj (N, N//2+1), tile ().
    """
    n = grid.n
    my = np.fft.fftfreq(n, 1.0 / n).astype(np.float32)[:, None]
    mx = np.fft.rfftfreq(n, 1.0 / n).astype(np.float32)[None, :]
    kmag = jnp.asarray(np.hypot(mx, my)) * (2.0 * jnp.pi / spectrum.tile)
    cycles = dispersion_cycles(grid, kmag)
    frac = jnp.mod(cycles * (wrap_time(jnp.asarray(t, jnp.float32), grid) / grid.repeat_period_s), 1.0)
    rotor = jnp.exp(-2j * jnp.pi * frac)
    return jnp.asarray(my), jnp.asarray(mx), spectrum.h0 * rotor + spectrum.h0_neg_conj * jnp.conj(rotor)


def sea_patch(
    grid: WaveGrid, spectrum: WaveSpectrum, t: jax.Array, centre: jax.Array, reach: jax.Array, nodes: int
) -> SeaPatch:
    """The sea on a `nodes` x `nodes` patch centred on `centre` (2,), covering every ray below `reach`.

    `reach` is the tan of the widest ray times the camera height above the mean sea; the
    patch extends it by the wave amplitude bound so rays that meet a trough stay inside.
    """
    if grid.choppiness > 0.0:
        raise ValueError("the renderer draws linear seas only (WaveGrid.choppiness must be 0)")
    my, mx, h = mode_amplitudes(grid, spectrum, t)
    weight = jnp.where(mx == 0, 1.0, 2.0)
    rms = jnp.sqrt(jnp.sum(weight * jnp.abs(h) ** 2))
    amplitude = AMPLITUDE_SIGMAS * rms
    half = reach + amplitude + 0.5
    spacing = 2.0 * half / (nodes - 1)
    origin = centre - half
    offsets = jnp.arange(nodes, dtype=jnp.float32) * spacing
    tile = spectrum.tile

    def basis(m: jax.Array, start: jax.Array) -> jax.Array:
        """e^{i 2 pi m x / L} for the patch's coordinates, phases reduced mod the tile."""
        x = jnp.mod(start, tile) + offsets
        return jnp.exp(2j * jnp.pi * jnp.mod(m[:, None] * x[None, :] / tile, 1.0))  # (modes, nodes)

    ex = basis(mx[0], origin[0])  # (N//2+1, M)
    ey = basis(my[:, 0], origin[1])  # (N, M)
    dk = 2.0 * jnp.pi / tile
    weighted = weight * h
    spectra = jnp.stack([weighted, 1j * dk * mx * weighted, 1j * dk * my * weighted])  # (3, N, N//2+1)
    channels = jnp.real(jnp.einsum("yj,cyx,xi->cji", ey, spectra, ex))
    slope_variance = jnp.sum(weight * (mx**2 + my**2) * dk**2 * jnp.abs(h) ** 2)
    return SeaPatch(
        origin=origin, spacing=spacing, channels=channels.astype(jnp.float32), amplitude=amplitude, slope_variance=slope_variance
    )


def sample_patch(patch: SeaPatch, xy: jax.Array) -> jax.Array:
    """Bilinear height and slopes (P, 3) at world points xy (P, 2); points off the patch read its edge."""
    m = patch.channels.shape[-1]
    u = jnp.clip((xy - patch.origin) / patch.spacing, 0.0, m - 1.001)
    i0 = jnp.floor(u).astype(jnp.int32)
    w = u - i0
    flat = patch.channels.reshape(3, m * m)

    def at(ix: jax.Array, iy: jax.Array) -> jax.Array:
        return jnp.take(flat, iy * m + ix, axis=1).T

    wx, wy = w[:, 0:1], w[:, 1:2]
    ix, iy = i0[:, 0], i0[:, 1]
    return (
        at(ix, iy) * (1 - wx) * (1 - wy)
        + at(ix + 1, iy) * wx * (1 - wy)
        + at(ix, iy + 1) * (1 - wx) * wy
        + at(ix + 1, iy + 1) * wx * wy
    )


class SeaHits(NamedTuple):
    """Where each ray meets the sea."""

    t: jax.Array  # (P,) distance along the unit ray
    normal: jax.Array  # (P, 3) unit upward surface normal


def cast_sea(patch: SeaPatch, origin: jax.Array, dirs: jax.Array) -> SeaHits:
    """Newton steps on z(s) - eta(xy(s)) = 0 along downward unit rays dirs (P, 3) from origin (3,)."""
    dz = jnp.minimum(dirs[:, 2], -1e-3)
    s = origin[2] / -dz  # the mean plane

    def step(s: jax.Array, _: None) -> tuple[jax.Array, None]:
        xy = origin[:2] + s[:, None] * dirs[:, :2]
        eta, gx, gy = sample_patch(patch, xy).T
        f = origin[2] + s * dz - eta
        df = jnp.minimum(dz - gx * dirs[:, 0] - gy * dirs[:, 1], -0.1)  # the ray always descends through the surface
        return s - f / df, None

    s, _ = jax.lax.scan(step, s, None, length=NEWTON_STEPS)
    _, gx, gy = sample_patch(patch, origin[:2] + s[:, None] * dirs[:, :2]).T
    normal = jnp.stack([-gx, -gy, jnp.ones_like(gx)], axis=-1)
    return SeaHits(t=s, normal=normal / jnp.linalg.norm(normal, axis=-1, keepdims=True))


__all__ = ["AMPLITUDE_SIGMAS", "NEWTON_STEPS", "SeaHits", "SeaPatch", "cast_sea", "mode_amplitudes", "sample_patch", "sea_patch"]
