"""Soft Actor-Critic (Haarnoja et al. 2018, v2): train state, losses as pure functions, one jitted-able update.

Twin critics with Polyak-averaged targets; the actor is a tanh-squashed Gaussian
(`networks`); the temperature alpha = exp(log_alpha) is learned towards a target
entropy (-action_dim by default). Observations are stored raw in the replay buffer
and normalised here with the train state's running normaliser (which the training
loop updates from collected observations; `sac_update` only reads it).

One `sac_update` does, in order:
  1. critic: y = r + gamma (1 - terminated) (min_i Q_targ_i(s', a') - alpha log pi(a'|s')),
     a' ~ pi(.|s'); loss 0.5 mean_i,batch (Q_i(s, a) - y)^2. A time-limit
     truncation has terminated = 0, so it bootstraps (see `replay`);
  2. actor, against the just-updated critics: mean(alpha log pi(a|s) - min_i Q_i(s, a)),
     a ~ pi(.|s) reparameterised;
  3. temperature: mean(-log_alpha (log pi(a|s) + target_entropy)) with the actor
     step's log-probs (alpha falls while the policy's entropy is above the target);
  4. targets: theta_targ <- (1 - tau) theta_targ + tau theta.
alpha enters the critic and actor losses as a constant (the value before step 3).
"""

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from agents.core import networks
from agents.core.adam import AdamState, adam_init, adam_update, global_norm
from agents.core.normalizer import NormalizerState, normalize, normalizer_init
from agents.sac.replay import Transition

Array = jax.Array


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class SACConfig:
    """SAC hyperparameters (hashable: pass it to jit as a plain argument).

    actor_hidden gives the paper's 10 -> 128 -> 128 -> 64 -> 64 -> 2 actor; the
    paper does not size the critics, so they are the usual SAC 256 x 256.
    target_entropy None means -action_dim. max_grad_norm None means no clipping.
    obs_clip bounds the normalised observation.
    """

    actor_hidden: tuple[int, ...] = (128, 128, 64, 64)
    critic_hidden: tuple[int, ...] = (256, 256)
    activation: str = "relu"
    actor_lr: float = 3e-4
    critic_lr: float = 3e-4
    alpha_lr: float = 3e-4
    gamma: float = 0.99
    tau: float = 0.005
    batch_size: int = 256
    init_alpha: float = 1.0
    target_entropy: float | None = None
    max_grad_norm: float | None = None
    obs_clip: float = 10.0


class TrainState(NamedTuple):
    """Everything SAC learns or tracks, as one pytree."""

    actor: networks.Params
    critic: networks.Layers
    target_critic: networks.Layers
    actor_opt: AdamState
    critic_opt: AdamState
    log_alpha: Array
    alpha_opt: AdamState
    normalizer: NormalizerState
    step: Array


def sac_init(key: Array, obs_dim: int, action_dim: int, config: SACConfig) -> TrainState:
    """Fresh networks (targets = critics), zeroed optimisers, alpha = init_alpha, empty normaliser."""
    k_actor, k_critic = jax.random.split(key)
    actor = networks.actor_init(k_actor, obs_dim, action_dim, config.actor_hidden)
    critic = networks.critic_init(k_critic, obs_dim, action_dim, config.critic_hidden)
    log_alpha = jnp.log(jnp.asarray(config.init_alpha, jnp.float32))
    return TrainState(
        actor=actor,
        critic=critic,
        target_critic=critic,
        actor_opt=adam_init(actor),
        critic_opt=adam_init(critic),
        log_alpha=log_alpha,
        alpha_opt=adam_init(log_alpha),
        normalizer=normalizer_init(obs_dim),
        step=jnp.zeros((), jnp.int32),
    )


def target_entropy(train_state: TrainState, config: SACConfig) -> float:
    """The configured target entropy, or -action_dim."""
    if config.target_entropy is not None:
        return config.target_entropy
    return -float(train_state.actor["mean"]["b"].shape[-1])


def _policy_sample(actor: networks.Params, obs: Array, key: Array, config: SACConfig) -> tuple[Array, Array]:
    mean, log_std = networks.actor_apply(actor, obs, config.activation)
    return networks.sample_tanh_gaussian(key, mean, log_std)


def critic_target(
    actor: networks.Params,
    target_critic: networks.Layers,
    alpha: Array,
    batch: Transition,
    key: Array,
    config: SACConfig,
) -> Array:
    """Soft Bellman target y (batch,) from normalised next_obs; terminated = 1 leaves y = r."""
    next_action, next_log_prob = _policy_sample(actor, batch.next_obs, key, config)
    next_q = jnp.min(networks.critic_apply(target_critic, batch.next_obs, next_action, config.activation), axis=0)
    bootstrap = next_q - alpha * next_log_prob
    return batch.reward + config.gamma * (1.0 - batch.terminated) * bootstrap


def critic_loss(critic: networks.Layers, target: Array, batch: Transition, config: SACConfig) -> tuple[Array, Array]:
    """0.5 mean squared error of every critic against the (constant) target; aux: Q values (n, batch)."""
    q = networks.critic_apply(critic, batch.obs, batch.action, config.activation)
    return 0.5 * jnp.mean(jnp.square(q - jax.lax.stop_gradient(target))), q


def actor_loss(
    actor: networks.Params, critic: networks.Layers, alpha: Array, obs: Array, key: Array, config: SACConfig
) -> tuple[Array, Array]:
    """mean(alpha log pi(a|s) - min_i Q_i(s, a)) for reparameterised a; aux: log pi (batch,)."""
    action, log_prob = _policy_sample(actor, obs, key, config)
    q = jnp.min(networks.critic_apply(critic, obs, action, config.activation), axis=0)
    return jnp.mean(alpha * log_prob - q), log_prob


def alpha_loss(log_alpha: Array, log_prob: Array, entropy_target: float) -> Array:
    """mean(-log_alpha (log pi + target)): its gradient lowers alpha while entropy exceeds the target."""
    return -jnp.mean(log_alpha * jax.lax.stop_gradient(log_prob + entropy_target))


def normalize_batch(train_state: TrainState, batch: Transition, config: SACConfig) -> Transition:
    """The batch with obs and next_obs passed through the train state's normaliser."""
    norm = functools.partial(normalize, train_state.normalizer, clip=config.obs_clip)
    return batch._replace(obs=norm(batch.obs), next_obs=norm(batch.next_obs))


def _polyak(target: networks.Layers, online: networks.Layers, tau: float) -> networks.Layers:
    return jax.tree.map(lambda t, o: (1.0 - tau) * t + tau * o, target, online)


def sac_update(
    train_state: TrainState, batch: Transition, key: Array, config: SACConfig
) -> tuple[TrainState, dict[str, Array]]:
    """One critic, actor, temperature and target step on a raw-observation batch: (new state, metrics)."""
    ts = train_state
    batch = normalize_batch(ts, batch, config)
    k_target, k_actor = jax.random.split(key)
    alpha = jnp.exp(ts.log_alpha)
    adam = functools.partial(adam_update, max_grad_norm=config.max_grad_norm)

    y = critic_target(ts.actor, ts.target_critic, alpha, batch, k_target, config)
    (c_loss, q), c_grads = jax.value_and_grad(critic_loss, has_aux=True)(ts.critic, y, batch, config)
    critic, critic_opt = adam(c_grads, ts.critic_opt, ts.critic, config.critic_lr)

    (a_loss, log_prob), a_grads = jax.value_and_grad(actor_loss, has_aux=True)(
        ts.actor, critic, alpha, batch.obs, k_actor, config
    )
    actor, actor_opt = adam(a_grads, ts.actor_opt, ts.actor, config.actor_lr)

    entropy_target = target_entropy(ts, config)
    t_loss, t_grad = jax.value_and_grad(alpha_loss)(ts.log_alpha, log_prob, entropy_target)
    log_alpha, alpha_opt = adam(t_grad, ts.alpha_opt, ts.log_alpha, config.alpha_lr)

    new_state = TrainState(
        actor=actor,
        critic=critic,
        target_critic=_polyak(ts.target_critic, critic, config.tau),
        actor_opt=actor_opt,
        critic_opt=critic_opt,
        log_alpha=log_alpha,
        alpha_opt=alpha_opt,
        normalizer=ts.normalizer,
        step=ts.step + 1,
    )
    metrics = {
        "critic_loss": c_loss,
        "actor_loss": a_loss,
        "alpha_loss": t_loss,
        "alpha": jnp.exp(log_alpha),
        "entropy": -jnp.mean(log_prob),
        "q_mean": jnp.mean(q),
        "target_mean": jnp.mean(y),
        "critic_grad_norm": global_norm(c_grads),
        "actor_grad_norm": global_norm(a_grads),
    }
    return new_state, metrics


def explore_action(train_state: TrainState, obs: Array, key: Array, config: SACConfig) -> Array:
    """Stochastic action in (-1, 1) for raw observations (data collection)."""
    obs = normalize(train_state.normalizer, obs, config.obs_clip)
    return _policy_sample(train_state.actor, obs, key, config)[0]


def greedy_action(train_state: TrainState, obs: Array, config: SACConfig) -> Array:
    """Deterministic action tanh(mean) in (-1, 1) for raw observations (evaluation, export reference)."""
    obs = normalize(train_state.normalizer, obs, config.obs_clip)
    return networks.deterministic_action(train_state.actor, obs, config.activation)
