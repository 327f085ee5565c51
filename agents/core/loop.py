"""What the training loops share: per-epoch statistics and the seeded init."""

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

Array = jax.Array


def masked_sum(x: Array, mask: Array) -> Array:
    """The sum of x where mask holds, float32."""
    return jnp.sum(jnp.where(mask, x.astype(jnp.float32), 0.0))


def ratio(num: Array, den: Array) -> Array:
    """num / den, NaN where den is 0 (no data this epoch)."""
    return jnp.where(den > 0, num / jnp.maximum(den, 1), jnp.nan)


def seeded_init(init: Callable[[Array], Any], seed: int) -> Callable[..., Any]:
    """`init` jitted, as `init_fn(key=None)`: the key defaults to PRNGKey(seed)."""
    init_jit = jax.jit(init)

    def init_fn(key: Array | None = None) -> Any:
        """A fresh loop state; key defaults to PRNGKey(config.seed)."""
        return init_jit(jax.random.PRNGKey(seed) if key is None else key)

    return init_fn
