"""MLPs as plain pytrees: init and apply, the tanh-squashed Gaussian actor, and the stacked twin Q critics.

Parameters are dicts and lists of jax arrays (no flax). A layer is {"w": (fan_in,
fan_out), "b": (fan_out,)} and applies as x @ w + b in full float32 (`Precision.HIGHEST`):
JAX's default on a GPU rounds matmul inputs to TF32 (10-bit mantissa), noise that swamps
the small action-dependent part of Q (~1e-3 of |Q|) a precise regulator learns from.

Init: LeCun-uniform weights, U(-sqrt(3 / fan_in), +sqrt(3 / fan_in)) (unit gain:
variance 1 / fan_in, what Brax's MLPs use), zero biases. The actor's two heads are
scaled down by `HEAD_SCALE`, so an untrained actor starts with mean ~ 0 (actions
near the middle of their range) and log-std ~ the middle of its bounds (-1.5,
std 0.22): no saturated tanh and no collapsed exploration at step 0.

Actor: obs -> hidden MLP (activation after every hidden layer) -> a mean head and a
log-std head (linear, action_dim each). The default hidden sizes give the paper's
10 -> 128 -> 128 -> 64 -> 64 -> 2 on the mean path. The log-std is squashed
smoothly into [LOG_STD_MIN, LOG_STD_MAX] = [-5, 2] (std 0.0067 .. 7.4 before tanh)
with a scaled tanh rather than a hard clip, so its gradient never vanishes at the
bounds. Actions are a = tanh(u), u ~ N(mean, std), so they lie in (-1, 1).

Critics: n identical MLPs (obs ++ action -> 1) whose parameters are stacked on a
leading axis of size n; one vmap evaluates all of them.
"""

import math
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp

Array = jax.Array
Params = dict
Layers = list[dict[str, Array]]

LOG_STD_MIN = -5.0
LOG_STD_MAX = 2.0
HEAD_SCALE = 0.01

ACTIVATIONS: dict[str, Callable[[Array], Array]] = {
    "relu": jax.nn.relu,
    "tanh": jnp.tanh,
    "elu": jax.nn.elu,
    "silu": jax.nn.silu,
}


def _layer_init(key: Array, fan_in: int, fan_out: int, scale: float = 1.0) -> dict[str, Array]:
    limit = scale * math.sqrt(3.0 / fan_in)
    w = jax.random.uniform(key, (fan_in, fan_out), jnp.float32, -limit, limit)
    return {"w": w, "b": jnp.zeros((fan_out,), jnp.float32)}


def mlp_init(key: Array, sizes: Sequence[int]) -> Layers:
    """LeCun-uniform layers for the layer widths `sizes` (input first, output last)."""
    keys = jax.random.split(key, len(sizes) - 1)
    return [_layer_init(k, n_in, n_out) for k, n_in, n_out in zip(keys, sizes[:-1], sizes[1:])]


def dense(layer: dict[str, Array], x: Array) -> Array:
    """One affine layer: x @ w + b, full float32 on every backend."""
    return jnp.dot(x, layer["w"], precision=jax.lax.Precision.HIGHEST) + layer["b"]


def mlp_apply(layers: Layers, x: Array, activation: str, activate_final: bool = False) -> Array:
    """Affine layers with the activation between them (and after the last if asked)."""
    act = ACTIVATIONS[activation]
    for i, layer in enumerate(layers):
        x = dense(layer, x)
        if activate_final or i < len(layers) - 1:
            x = act(x)
    return x


def actor_init(key: Array, obs_dim: int, action_dim: int, hidden: Sequence[int]) -> Params:
    """Actor parameters: {"torso": hidden layers, "mean": head, "log_std": head}."""
    k_torso, k_mean, k_std = jax.random.split(key, 3)
    return {
        "torso": mlp_init(k_torso, (obs_dim, *hidden)),
        "mean": _layer_init(k_mean, hidden[-1], action_dim, HEAD_SCALE),
        "log_std": _layer_init(k_std, hidden[-1], action_dim, HEAD_SCALE),
    }


def actor_apply(params: Params, obs: Array, activation: str) -> tuple[Array, Array]:
    """Pre-tanh Gaussian (mean, log_std), log_std squashed into [LOG_STD_MIN, LOG_STD_MAX]."""
    h = mlp_apply(params["torso"], obs, activation, activate_final=True)
    mean = dense(params["mean"], h)
    raw = dense(params["log_std"], h)
    log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (jnp.tanh(raw) + 1.0)
    return mean, log_std


def sample_tanh_gaussian(key: Array, mean: Array, log_std: Array) -> tuple[Array, Array]:
    """Reparameterised a = tanh(mean + std * eps) and its log-density (summed over the last axis).

    log pi(a) = log N(u; mean, std) - sum log(1 - tanh(u)^2), with the stable form
    log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2 u)).
    """
    eps = jax.random.normal(key, mean.shape, mean.dtype)
    u = mean + jnp.exp(log_std) * eps
    gauss = -0.5 * eps**2 - log_std - 0.5 * math.log(2.0 * math.pi)
    squash = 2.0 * (math.log(2.0) - u - jax.nn.softplus(-2.0 * u))
    return jnp.tanh(u), jnp.sum(gauss - squash, axis=-1)


def deterministic_action(params: Params, obs: Array, activation: str) -> Array:
    """The actor's deterministic action tanh(mean), in (-1, 1)."""
    return jnp.tanh(actor_apply(params, obs, activation)[0])


def critic_init(key: Array, obs_dim: int, action_dim: int, hidden: Sequence[int], n: int = 2) -> Layers:
    """n Q networks (obs ++ action -> 1), parameters stacked on a leading axis of size n."""
    return jax.vmap(lambda k: mlp_init(k, (obs_dim + action_dim, *hidden, 1)))(jax.random.split(key, n))


def critic_apply(params: Layers, obs: Array, action: Array, activation: str) -> Array:
    """Q values of every stacked critic: shape (n, *batch)."""
    x = jnp.concatenate([obs, action], axis=-1)
    return jax.vmap(lambda p: mlp_apply(p, x, activation)[..., 0])(params)
