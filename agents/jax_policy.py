"""The exported policy files run in JAX: the same functions as `agents.inference.Policy` and the lander's, jittable.

Evaluation runs a trained policy inside the jitted, batched simulator, where numpy
cannot go; this applies the validated file's arrays with jax.numpy, with the formula
`agents.inference` documents (normalise, clip, MLP, tanh, rescale), in the same order
of operations. Its matmuls run in full float32 (`Precision.HIGHEST`, per call, not a
global flag): at JAX's default precision a GPU rounds their inputs to TF32 (10-bit
mantissa), and the evaluated policy would no longer be the exported one. With it the
actions match the numpy policy to ~1e-6 (tests/test_inference_numpy_only.py).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import jax
import jax.numpy as jnp

from agents.core.networks import ACTIVATIONS
from agents.inference import Policy, base_command
from agents.lander_inference import LanderPolicy, LanderSpec, lander_step


class PolicyParams(NamedTuple):
    """A policy file's arrays as jax arrays (a pytree: it can ride through jit and vmap)."""

    weights: tuple[jax.Array, ...]
    biases: tuple[jax.Array, ...]
    obs_mean: jax.Array
    obs_std: jax.Array
    obs_clip: jax.Array
    action_low: jax.Array
    action_high: jax.Array
    base: tuple[jax.Array, jax.Array, jax.Array] | None = None  # (A, B, C) of a residual policy's base controller


def policy_params(policy: Policy) -> tuple[PolicyParams, str]:
    """The arrays of a loaded (validated) policy, and its activation name."""
    as_jax = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    params = PolicyParams(
        weights=tuple(as_jax(w) for w in policy.weights),
        biases=tuple(as_jax(b) for b in policy.biases),
        obs_mean=as_jax(policy.obs_mean),
        obs_std=as_jax(policy.obs_std),
        obs_clip=as_jax(policy.obs_clip),
        action_low=as_jax(policy.action_low),
        action_high=as_jax(policy.action_high),
        base=None if policy.base is None else tuple(as_jax(g) for g in policy.base),
    )
    return params, policy.activation


def apply_policy(params: PolicyParams, obs: jax.Array, activation: str) -> jax.Array:
    """Deterministic action for a raw observation (..., obs_dim)."""
    x = jnp.clip((obs - params.obs_mean) / params.obs_std, -params.obs_clip, params.obs_clip)
    last = len(params.weights) - 1
    for i, (w, b) in enumerate(zip(params.weights, params.biases)):
        x = jnp.matmul(x, w, precision=jax.lax.Precision.HIGHEST) + b
        if i < last:
            x = ACTIVATIONS[activation](x)
    unit = jnp.tanh(x)
    return params.action_low + (unit + 1.0) * 0.5 * (params.action_high - params.action_low)


def policy_step(params: PolicyParams, obs: jax.Array, memory: jax.Array, activation: str) -> tuple[jax.Array, jax.Array]:
    """(the command(s), the next memory): `agents.inference.Policy.step` in jax.numpy, full float32."""
    action = apply_policy(params, obs, activation)
    if params.base is None:
        return action, memory
    with jax.default_matmul_precision("highest"):
        return base_command(jnp, params.base, obs, memory, action)


def lander_action(params: Mapping[str, jax.Array], obs: Mapping[str, jax.Array], memory: jax.Array, spec: LanderSpec
                  ) -> tuple[jax.Array, jax.Array]:
    """(greedy action ids (...), next memory) of a lander file's weights (as jax arrays) for (batched) observations
    and the memory the previous decision left, full float32 (`agents.lander_inference.lander_step`)."""
    with jax.default_matmul_precision("highest"):
        logits, memory = lander_step(params, obs, memory, spec, jnp)
    return jnp.argmax(logits, axis=-1).astype(jnp.int32), memory


class JaxLander:
    """A lander file as the mission's lander (`nest_mjx.evaluation.mission.Lander`: `init(n)`, `act(obs, memory)`):
    greedy, jittable, full float32, each trial's memory carried from one decision to the next; hashed by identity."""

    def __init__(self, lander: LanderPolicy) -> None:
        self.params = {k: jnp.asarray(v) for k, v in lander.params.items()}
        self.spec, self.memory_size = lander.spec, lander.memory_size

    def init(self, n: int) -> jax.Array:
        """Every trial's memory before its first decision."""
        return jnp.zeros((n, self.memory_size), jnp.float32)

    def act(self, obs: Mapping[str, jax.Array], memory: jax.Array) -> tuple[jax.Array, jax.Array]:
        return lander_action(self.params, obs, memory, self.spec)


__all__ = ["JaxLander", "PolicyParams", "apply_policy", "lander_action", "policy_params", "policy_step"]
