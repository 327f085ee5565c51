"""PPO for the lander: its config, generalised advantage estimation and the loss of one minibatch.

Why PPO: the actions are discrete (14 twists), the observation is three images, so a
replay buffer of it would be gigabytes, and thousands of parallel envs give the
on-policy data PPO wants each update for free (Schulman et al. 2017; GAE, 2016).

The loss (to minimise), over the valid rows of a minibatch (a non-finite physics step is
never learnt from):

    - E[min(r A, clip(r, 1 - eps, 1 + eps) A)]       r = pi(a|o) / pi_old(a|o), A normalised
    + value_coef   E[(V - R)^2] / 2                   R: GAE return
    - entropy_coef E[H(pi(.|o))]
    + aux_coef     (BCE(seen logits, seen) + E|offset - pad offset / scale|^2
                    + E|velocity - relative velocity / scale|^2, with memory)
    + imitation    E[-log pi(a_teacher|o)]            a_teacher: the scripted lander on the truth

The lander's memory (the previous decision's latent or frames, `agents.lander_inference`)
is kept with each row as the acting policy computed it and read as an input: no
backpropagation through time. What makes the latent worth remembering is the auxiliary
head, which must tell the velocity relative to the pad, a thing one frame cannot show;
the frames need no such help (their change is an input of the patch embeddings).

The last two are training aids that never reach the deployed lander: the auxiliary
detector (`agents.ppo.fusion`) and a DAgger-style teacher term (Ross et al. 2011): the
scripted ground-truth lander labels the states the student itself visits, and its
weight falls linearly over `imitation_steps` transitions to `imitation_floor` of itself.
The floor is there because, measured on the CPU (16 envs, calm, 60 epochs of 256
decisions), the teacher agreement rose to 73 % while the weight fell, then collapsed to
0 % once it reached zero: so few envs' returns are too noisy a gradient to hold a policy
(train.py holds the weight at 1 below 256 envs).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from agents.ppo.fusion import AUX_OFFSET_SCALE, AUX_VELOCITY_SCALE, FusionConfig, heads, latent

Array = jax.Array


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """PPO's hyperparameters (hashable, static under jit)."""

    learning_rate: float = 3e-4
    gamma: float = 0.99  # decisions at 10 Hz: a 10 s horizon, about one approach
    gae_lambda: float = 0.95
    clip: float = 0.2
    value_coef: float = 0.5
    entropy_coef: float = 0.01
    aux_coef: float = 0.5
    imitation_coef: float = 1.0
    imitation_steps: int = 200_000  # transitions over which the teacher's weight falls to its floor
    imitation_floor: float = 0.1  # share of imitation_coef kept after that
    update_epochs: int = 4
    minibatches: int = 4
    max_grad_norm: float = 0.5
    fusion: FusionConfig = FusionConfig()


class Batch(NamedTuple):
    """What one loss evaluation reads, per row (leading axes: rows)."""

    obs: dict[str, Array]
    memory: Array  # (memory size,) the lander's memory when it acted (the previous latent or frames, held fixed)
    privileged: Array  # normalised
    action: Array  # int
    log_prob: Array  # under the policy that acted
    advantage: Array
    target: Array  # GAE return
    teacher: Array  # int, the scripted lander's action on the truth
    seen: Array  # (3,) the pad in each modality's rays
    pad_offset: Array  # (3,) heading frame, m
    rel_vel: Array  # (3,) the UAV's velocity relative to the pad, heading frame, m/s
    valid: Array  # bool


def gae(reward: Array, value: Array, done: Array, last_value: Array, gamma: float, lam: float) -> tuple[Array, Array]:
    """(advantages, returns) over a (T, B) rollout; `done[t]` ends the episode after step t (no bootstrap)."""

    def back(carry: tuple[Array, Array], step: tuple[Array, Array, Array]) -> tuple[tuple[Array, Array], Array]:
        next_advantage, next_value = carry
        r, v, d = step
        delta = r + gamma * next_value * (1.0 - d) - v
        advantage = delta + gamma * lam * (1.0 - d) * next_advantage
        return (advantage, v), advantage

    _, advantage = jax.lax.scan(back, (jnp.zeros_like(last_value), last_value), (reward, value, done), reverse=True)
    return advantage, advantage + value


def _mean(x: Array, weight: Array) -> Array:
    return jnp.sum(x * weight) / jnp.maximum(jnp.sum(weight), 1.0)


def ppo_loss(
    params: dict, batch: Batch, nav_mean: Array, nav_std: Array, imitation: Array, config: PPOConfig
) -> tuple[Array, dict[str, Array]]:
    """(loss, diagnostics) of one minibatch (module docstring); `imitation` is the teacher term's weight now."""
    w = batch.valid.astype(jnp.float32)
    z = latent(params, batch.obs, batch.memory, nav_mean, nav_std, config.fusion)
    logits, value, aux = heads(params, z, batch.privileged)
    log_pi = jax.nn.log_softmax(logits)
    log_prob = jnp.take_along_axis(log_pi, batch.action[..., None], axis=-1)[..., 0]
    ratio = jnp.exp(log_prob - batch.log_prob)
    adv_mean = _mean(batch.advantage, w)
    adv = (batch.advantage - adv_mean) / (jnp.sqrt(_mean(jnp.square(batch.advantage - adv_mean), w)) + 1e-8)
    surrogate = jnp.minimum(ratio * adv, jnp.clip(ratio, 1.0 - config.clip, 1.0 + config.clip) * adv)
    policy_loss = -_mean(surrogate, w)
    value_loss = 0.5 * _mean(jnp.square(value - batch.target), w)
    entropy = _mean(-jnp.sum(jnp.exp(log_pi) * log_pi, axis=-1), w)
    seen_loss = _mean(jnp.mean(binary_cross_entropy(aux[..., :3], batch.seen), axis=-1), w)
    offset_loss = _mean(jnp.mean(jnp.square(aux[..., 3:6] - batch.pad_offset / AUX_OFFSET_SCALE), axis=-1), w)
    velocity_loss = (_mean(jnp.mean(jnp.square(aux[..., 6:9] - batch.rel_vel / AUX_VELOCITY_SCALE), axis=-1), w)
                     if config.fusion.spec.memory_kind != "none" else jnp.zeros(()))
    teacher_loss = _mean(-jnp.take_along_axis(log_pi, batch.teacher[..., None], axis=-1)[..., 0], w)
    loss = (policy_loss + config.value_coef * value_loss - config.entropy_coef * entropy
            + config.aux_coef * (seen_loss + offset_loss + velocity_loss) + imitation * teacher_loss)
    agrees = _mean((jnp.argmax(logits, axis=-1) == batch.teacher).astype(jnp.float32), w)
    approx_kl = _mean((ratio - 1.0) - (log_prob - batch.log_prob), w)
    return loss, {"policy_loss": policy_loss, "value_loss": value_loss, "entropy": entropy, "aux_seen_loss": seen_loss,
                  "aux_offset_loss": offset_loss, "aux_velocity_loss": velocity_loss, "teacher_loss": teacher_loss,
                  "teacher_agreement": agrees, "approx_kl": approx_kl}


def binary_cross_entropy(logits: Array, target: Array) -> Array:
    """Binary cross-entropy of logits against 0/1 targets, elementwise, in the stable form."""
    return jnp.maximum(logits, 0.0) - logits * target + jnp.log1p(jnp.exp(-jnp.abs(logits)))


__all__ = ["Batch", "PPOConfig", "gae", "ppo_loss"]
