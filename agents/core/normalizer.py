"""Running observation normaliser: count, mean and sum of squared deviations, merged batch by batch.

A batch (any leading axes, features last) is reduced to its own count, mean and
M2 = sum (x - mean)^2, then merged with the running statistics by the parallel
formula of Chan, Golub & LeVeque (1979), exact for any batch sizes:

    n = n_a + n_b,   d = mean_b - mean_a,
    mean = mean_a + d n_b / n,   M2 = M2_a + M2_b + d^2 n_a n_b / n.

Rows with mask False (e.g. non-finite physics states) are left out entirely, NaNs
included. Before any data, the variance reads as 1 (normalize is then x - 0). The
standard deviation is floored at STD_FLOOR so a constant feature cannot divide by
zero; `normalize` clips the result to +-clip. Statistics are float32: the count is
exact to 2^24 samples and then rounds by under 1e-7 relative, which only nudges
the merge weights.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

Array = jax.Array

STD_FLOOR = 1e-6


class NormalizerState(NamedTuple):
    """Samples seen, per-feature mean, and per-feature sum of squared deviations (M2)."""

    count: Array
    mean: Array
    m2: Array


def normalizer_init(dim: int) -> NormalizerState:
    """No samples yet."""
    zeros = jnp.zeros((dim,), jnp.float32)
    return NormalizerState(count=jnp.zeros((), jnp.float32), mean=zeros, m2=zeros)


def update(state: NormalizerState, x: Array, mask: Array | None = None) -> NormalizerState:
    """Merge a batch x (..., dim) into the statistics, skipping rows where mask (x.shape[:-1]) is False."""
    x = x.reshape(-1, x.shape[-1]).astype(jnp.float32)
    mask = jnp.ones(x.shape[:1], bool) if mask is None else jnp.asarray(mask, bool).reshape(-1)
    w = mask[:, None]
    n_b = jnp.sum(mask, dtype=jnp.float32)
    mean_b = jnp.sum(jnp.where(w, x, 0.0), axis=0) / jnp.maximum(n_b, 1.0)
    m2_b = jnp.sum(jnp.where(w, jnp.square(x - mean_b), 0.0), axis=0)
    n = state.count + n_b
    delta = mean_b - state.mean
    frac_b = n_b / jnp.maximum(n, 1.0)
    return NormalizerState(
        count=n,
        mean=state.mean + delta * frac_b,
        m2=state.m2 + m2_b + jnp.square(delta) * state.count * frac_b,
    )


def variance(state: NormalizerState) -> Array:
    """Population variance M2 / n (1 before any data)."""
    return jnp.where(state.count > 0, state.m2 / jnp.maximum(state.count, 1.0), 1.0)


def std(state: NormalizerState) -> Array:
    """Standard deviation, floored at STD_FLOOR."""
    return jnp.maximum(jnp.sqrt(variance(state)), STD_FLOOR)


def normalize(state: NormalizerState, x: Array, clip: float) -> Array:
    """(x - mean) / std, clipped to [-clip, clip]."""
    return jnp.clip((x - state.mean) / std(state), -clip, clip)
