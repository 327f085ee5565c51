"""Sampling the wave field at arbitrary world points: height and surface normal.

The one sampling API of the project: hydrostatics, the water-contact check and the
sensors' ray casting all call `sample_surface`. Periodic bilinear interpolation of
the FFT nodes; with choppiness on, the displaced grid x = x0 + D(x0) is inverted by a
few fixed-point iterations x0 <- x - D(x0) before the height is read at x0.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from waves.field import DISP_X, DISP_Y, HEIGHT, SLOPE_X, SLOPE_Y, WaveField

CHOPPY_ITERATIONS = 4


def _bilinear(channels: jax.Array, cell: jax.Array, xy: jax.Array) -> jax.Array:
    """Periodic bilinear interpolation of (C, N, N) node values at (P, 2) points -> (P, C)."""
    n = channels.shape[-1]
    u = xy / cell
    base = jnp.floor(u)
    w = u - base
    i0 = jnp.mod(base.astype(jnp.int32), n)
    i1 = jnp.mod(i0 + 1, n)
    flat = channels.reshape(channels.shape[0], n * n)

    def at(ix: jax.Array, iy: jax.Array) -> jax.Array:
        return jnp.take(flat, iy * n + ix, axis=1).T  # (P, C)

    wx, wy = w[:, 0:1], w[:, 1:2]
    return (
        at(i0[:, 0], i0[:, 1]) * (1 - wx) * (1 - wy)
        + at(i1[:, 0], i0[:, 1]) * wx * (1 - wy)
        + at(i0[:, 0], i1[:, 1]) * (1 - wx) * wy
        + at(i1[:, 0], i1[:, 1]) * wx * wy
    )


def _undisplaced(channels: jax.Array, cell: jax.Array, xy: jax.Array) -> jax.Array:
    """The undisplaced grid point x0 whose choppy surface point lies over xy."""
    if channels.shape[0] <= DISP_X:
        return xy
    disp = channels[jnp.array([DISP_X, DISP_Y])]
    x0 = xy
    for _ in range(CHOPPY_ITERATIONS):
        x0 = xy - _bilinear(disp, cell, x0)
    return x0


def _sample_one(channels: jax.Array, tile: jax.Array, xy: jax.Array) -> tuple[jax.Array, jax.Array]:
    cell = tile / channels.shape[-1]
    values = _bilinear(channels[: SLOPE_Y + 1], cell, _undisplaced(channels, cell, xy))
    height = values[:, HEIGHT]
    normal = jnp.stack([-values[:, SLOPE_X], -values[:, SLOPE_Y], jnp.ones_like(height)], axis=-1)
    return height, normal / jnp.linalg.norm(normal, axis=-1, keepdims=True)


def sample_surface(field: WaveField, points: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Surface height (B, P) and unit upward normal (B, P, 3) under world points.

    `points` is (B, P, 2) or (B, P, 3) (z is ignored): one point set per sea state.
    """
    return jax.vmap(_sample_one)(field.channels, field.tile, points[..., :2])


def sample_height(field: WaveField, points: jax.Array) -> jax.Array:
    """Surface height (B, P) under world points (B, P, 2 or 3); works on height-only fields."""

    def one(channels: jax.Array, tile: jax.Array, xy: jax.Array) -> jax.Array:
        cell = tile / channels.shape[-1]
        return _bilinear(channels[HEIGHT : HEIGHT + 1], cell, _undisplaced(channels, cell, xy))[:, 0]

    return jax.vmap(one)(field.channels, field.tile, points[..., :2])


def sample_channels(field: WaveField, points: jax.Array) -> jax.Array:
    """Every channel (B, P, C) of a linear (non-choppy) field under world points (B, P, 2 or 3).

    For fields whose channels are all heights of one kind, e.g. `pressure_heads_at`.
    """
    return jax.vmap(lambda ch, tile, xy: _bilinear(ch, tile / ch.shape[-1], xy))(field.channels, field.tile, points[..., :2])


__all__ = ["CHOPPY_ITERATIONS", "sample_channels", "sample_height", "sample_surface"]
