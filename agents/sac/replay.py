"""Circular replay buffer: preallocated pytree of arrays, masked in-place insert, uniform sampling.

The buffer stores any pytree of per-transition arrays (normally a `Transition`);
every leaf is preallocated with a leading axis of capacity + 1. Rows 0..capacity-1
hold data; row `capacity` is a scratch row that nothing ever reads.

Insert writes a batch with one scatter (`.at[rows].set`) on computed row indices,
so under `jax.jit(insert, donate_argnums=0)` XLA updates the buffer in place: the
cost is the batch, never the buffer. The valid rows of the batch go, in batch
order, to consecutive slots from the write position on, modulo capacity (a batch
that crosses the end wraps around to slot 0, overwriting the oldest entries in
order); every invalid row (e.g. from a non-finite physics state) is routed to the
scratch row, so it never lands in a data slot and never moves the write position
or the size. Since writing starts at slot 0 and wraps, the filled part is always
slots 0..size-1, and `sample` draws uniformly from exactly those.

Truncation versus termination: `terminated` is 1 only for a true terminal state
(no future reward). A time-limit truncation is stored with terminated = 0 and
next_obs = the episode's real last observation (not the reset one), so the critic
bootstraps through it.
"""

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

Array = jax.Array
PyTree = Any


class Transition(NamedTuple):
    """One step (or a batch of them, leading axes): s, a, r, s', and whether s' is terminal (0/1 float)."""

    obs: Array
    action: Array
    reward: Array
    next_obs: Array
    terminated: Array


class ReplayBuffer(NamedTuple):
    """data: pytree of (capacity + 1, ...) arrays; pos: next slot to write; size: filled slots."""

    data: PyTree
    pos: Array
    size: Array


def buffer_capacity(buffer: ReplayBuffer) -> int:
    """Number of data slots (the scratch row excluded)."""
    return jax.tree.leaves(buffer.data)[0].shape[0] - 1


def replay_init(example: PyTree, capacity: int) -> ReplayBuffer:
    """Zeroed buffer of `capacity` slots shaped like one example transition."""
    data = jax.tree.map(lambda x: jnp.zeros((capacity + 1, *jnp.shape(x)), jnp.asarray(x).dtype), example)
    return ReplayBuffer(data=data, pos=jnp.zeros((), jnp.int32), size=jnp.zeros((), jnp.int32))


def insert(buffer: ReplayBuffer, batch: PyTree, valid: Array | None = None) -> ReplayBuffer:
    """Write the valid rows of `batch` (leading axis B <= capacity) after the newest entry, wrapping."""
    cap = buffer_capacity(buffer)
    n = jax.tree.leaves(batch)[0].shape[0]
    if n > cap:
        raise ValueError(f"batch of {n} transitions exceeds the buffer capacity {cap}")
    valid = jnp.ones((n,), bool) if valid is None else jnp.asarray(valid, bool)
    rank = jnp.cumsum(valid) - 1
    rows = jnp.where(valid, (buffer.pos + rank) % cap, cap)
    data = jax.tree.map(lambda d, x: d.at[rows].set(x.astype(d.dtype)), buffer.data, batch)
    n_valid = jnp.sum(valid, dtype=jnp.int32)
    return ReplayBuffer(data=data, pos=(buffer.pos + n_valid) % cap, size=jnp.minimum(buffer.size + n_valid, cap))


def sample(buffer: ReplayBuffer, key: Array, batch_size: int) -> PyTree:
    """batch_size transitions drawn uniformly, with replacement, from the filled slots (size must be > 0)."""
    rows = jax.random.randint(key, (batch_size,), 0, buffer.size)
    return jax.tree.map(lambda d: d[rows], buffer.data)
