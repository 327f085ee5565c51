"""Adam on parameter pytrees, with optional global-norm gradient clipping.

Kingma & Ba (2015), as optax.adam computes it: with t the step after this one,

    m <- b1 m + (1 - b1) g,      v <- b2 v + (1 - b2) g^2,
    p <- p - lr * (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps).
"""

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

Array = jax.Array
PyTree = Any


class AdamState(NamedTuple):
    """Step count and the first and second moment estimates (same structure as the params)."""

    count: Array
    mu: PyTree
    nu: PyTree


def adam_init(params: PyTree) -> AdamState:
    """Zero moments and a zero step count."""
    zeros = jax.tree.map(jnp.zeros_like, params)
    return AdamState(count=jnp.zeros((), jnp.int32), mu=zeros, nu=zeros)


def global_norm(tree: PyTree) -> Array:
    """sqrt of the sum of squares of every leaf."""
    return jnp.sqrt(sum(jnp.sum(jnp.square(x)) for x in jax.tree.leaves(tree)))


def clip_by_global_norm(grads: PyTree, max_norm: float) -> PyTree:
    """Scale grads down so that their global norm is at most max_norm (unchanged if already below)."""
    scale = jnp.minimum(1.0, max_norm / jnp.maximum(global_norm(grads), 1e-12))
    return jax.tree.map(lambda g: g * scale, grads)


def adam_update(
    grads: PyTree,
    state: AdamState,
    params: PyTree,
    lr: float | Array,
    b1: float = 0.9,
    b2: float = 0.999,
    eps: float = 1e-8,
    max_grad_norm: float | None = None,
) -> tuple[PyTree, AdamState]:
    """One bias-corrected Adam step (grads clipped to max_grad_norm first if given): (new_params, new_state)."""
    if max_grad_norm is not None:
        grads = clip_by_global_norm(grads, max_grad_norm)
    count = state.count + 1
    mu = jax.tree.map(lambda m, g: b1 * m + (1.0 - b1) * g, state.mu, grads)
    nu = jax.tree.map(lambda v, g: b2 * v + (1.0 - b2) * jnp.square(g), state.nu, grads)
    t = count.astype(jnp.float32)
    c1 = 1.0 - b1**t
    c2 = 1.0 - b2**t
    new_params = jax.tree.map(
        lambda p, m, v: p - lr * (m / c1) / (jnp.sqrt(v / c2) + eps), params, mu, nu
    )
    return new_params, AdamState(count=count, mu=mu, nu=nu)
