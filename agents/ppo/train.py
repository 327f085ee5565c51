"""PPO training loop for the lander over batched `nest_landing`: config, loop state, one jitted epoch.

PureJaxRL style, as `agents.sac.train`: `make_train(env, config)` returns `init_fn` and
`epoch_fn`; one `epoch_fn` call is one jitted program: a scan of `rollout_steps` batched
decisions, GAE over them, then `update_epochs` passes of `minibatches` Adam steps on the
PPO loss (`agents.ppo.loss`). Checkpoints are `agents.core.checkpoint`'s, exact to the bit.

Env contract (`nest_mjx.envs.autoreset.LandingAutoReset` around a `NestLandingEnv`
keeps it): batched over B = num_envs, discrete actions (B,) int, episodes that end by
themselves (done: terminal, no time-limit truncation), finished envs restarted, and one whose
physics went non-finite held blanked and done until `reset_broken(state)` (before the next epoch); per env,
`info["truth"]` (`pad_offset`, `rel_vel`, `pad_vel`, `distance`), `info["time"]`,
`info["pad_rays"]` (3,) and `info["teacher"]` (an action id of a privileged teacher) of
the observed state, which feed the critic, the teacher term and the auxiliary targets
only (`rel_vel` the velocity one); `info["ended"]` (`nonfinite`, `landed`,
`center_distance`, `mission_time`) of the step before any restart; `metrics["distance"]` at the step's end. A step
whose physics went non-finite (`info["ended"]["nonfinite"]`) or holds a non-finite
number is left out of the loss, the normalisers and the statistics, and counted.

Episode statistics (per epoch, over the episodes that ended in it): landed share,
centre distance of the landed, mission time of the landed, the final distance to the
standing point over the pad (the truth; every ending counts), and the return.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from brax.envs.base import Env, State

from agents.core import normalizer
from agents.core.loop import masked_sum, ratio, seeded_init
from agents.core.adam import AdamState, adam_init, adam_update
from agents.ppo.fusion import encoder_weights, fusion_init, heads, latent, privileged_features
from agents.jax_policy import lander_action
from agents.lander_inference import LanderSpec, memory_size, remembered
from agents.ppo.loss import Batch, PPOConfig, gae, ppo_loss

Array = jax.Array
Metrics = dict[str, Array]
Frozen = tuple[Array, Array, normalizer.NormalizerState]  # the acting policy's normalisers: nav mean, nav std, critic's

PRIVILEGED_CLIP = 10.0


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class PPOTrainConfig:
    """Training-loop sizes (hashable, static under jit); step counts are transitions (decisions)."""

    num_envs: int = 1024
    rollout_steps: int = 32
    total_env_steps: int = 10_000_000
    seed: int = 0
    ppo: PPOConfig = PPOConfig()

    def __post_init__(self) -> None:
        for name in ("num_envs", "rollout_steps", "total_env_steps"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if (self.num_envs * self.rollout_steps) % self.ppo.minibatches:
            raise ValueError(f"{self.num_envs} x {self.rollout_steps} rows do not split into {self.ppo.minibatches} "
                             "minibatches")

    @property
    def env_steps_per_epoch(self) -> int:
        return self.num_envs * self.rollout_steps

    @property
    def num_epochs(self) -> int:
        return math.ceil(self.total_env_steps / self.env_steps_per_epoch)


class LoopState(NamedTuple):
    """Everything the loop carries from one epoch to the next (the checkpoint)."""

    params: dict
    adam: AdamState
    nav_norm: normalizer.NormalizerState
    privileged_norm: normalizer.NormalizerState
    env_state: State
    memory: Array  # (B, memory size) the lander's memory for the env's next decision (zeros at an episode's start)
    key: Array
    env_steps: Array
    updates: Array
    nonfinite_count: Array
    episode_return: Array


class Step(NamedTuple):
    """One batched decision as the rollout keeps it."""

    batch: Batch  # advantage and target still zero
    value: Array
    reward: Array
    done: Array


def _finite_rows(tree: Any) -> Array:
    """(B,) whether every number of every leaf's row is finite."""
    return jnp.all(jnp.stack([jnp.isfinite(x.reshape(x.shape[0], -1)).all(axis=1) for x in jax.tree.leaves(tree)
                              if jnp.issubdtype(x.dtype, jnp.floating)]), axis=0)


def next_memory(obs: dict, z: Array, done: Array, spec: LanderSpec) -> Array:
    """(B, memory size) what each env's next decision recalls (`agents.lander_inference.remembered`: nothing, this
    decision's latent z (B, width) or its frames), zeros where the decision ended the episode (the next observation
    is a restart's)."""
    return jnp.where(done[:, None] > 0, 0.0, remembered(obs, z, spec, jnp))


InitFn = Callable[..., LoopState]
EpochFn = Callable[[LoopState], tuple[LoopState, Metrics]]


def make_train(env: Env, config: PPOTrainConfig) -> tuple[InitFn, EpochFn]:
    """(init_fn, epoch_fn): init_fn(key) -> LoopState; epoch_fn(state) -> (state, metrics), one jitted epoch (donates
    its argument)."""
    cfg = config.ppo
    n = config.num_envs

    def init(key: Array) -> LoopState:
        k_params, k_env, k_loop = jax.random.split(key, 3)
        params = fusion_init(k_params, env.action_size, cfg.fusion)
        zero = jnp.zeros((), jnp.int32)
        return LoopState(
            params=params, adam=adam_init(params), nav_norm=normalizer.normalizer_init(cfg.fusion.spec.nav_dim),
            privileged_norm=normalizer.normalizer_init(cfg.fusion.privileged_dim),
            env_state=env.reset(jax.random.split(k_env, n)), memory=jnp.zeros((n, cfg.fusion.memory_size), jnp.float32),
            key=k_loop, env_steps=zero, updates=zero,
            nonfinite_count=zero, episode_return=jnp.zeros((n,), jnp.float32),
        )

    def evaluate(params: dict, state: State, memory: Array, frozen: Frozen) -> tuple[Array, Array, Array, Array, Array]:
        """(logits, value, latent, normalised privileged input, raw privileged input) of the batch's observed states."""
        nav_mean, nav_std, privileged_norm = frozen
        privileged_raw = privileged_features(state.info["truth"], state.info["time"])
        privileged = normalizer.normalize(privileged_norm, privileged_raw, PRIVILEGED_CLIP)
        z = latent(params, state.obs, memory, nav_mean, nav_std, cfg.fusion)
        logits, value, _ = heads(params, z, privileged)
        return logits, value, z, privileged, privileged_raw

    def act(ls: LoopState, key: Array, frozen: Frozen) -> tuple[LoopState, Step, Metrics]:
        state = ls.env_state
        logits, value, z, privileged, privileged_raw = evaluate(ls.params, state, ls.memory, frozen)
        action = jax.random.categorical(key, logits).astype(jnp.int32)
        log_prob = jnp.take_along_axis(jax.nn.log_softmax(logits), action[:, None], axis=-1)[:, 0]
        next_state = env.step(state, action)
        ended = next_state.info["ended"]
        valid = ~ended["nonfinite"] & _finite_rows((state.obs, privileged_raw)) & jnp.isfinite(next_state.reward)
        reward = jnp.where(valid, next_state.reward, 0.0)
        done = jnp.where(valid, next_state.done, 1.0)
        batch = Batch(
            obs=state.obs, memory=ls.memory, privileged=privileged, action=action, log_prob=log_prob, advantage=jnp.zeros(n),
            target=jnp.zeros(n), teacher=state.info["teacher"],
            seen=(state.info["pad_rays"] > 0).astype(jnp.float32), pad_offset=state.info["truth"]["pad_offset"],
            rel_vel=state.info["truth"]["rel_vel"], valid=valid,
        )
        episode_return = ls.episode_return + reward
        finished = valid & (done > 0)
        landed = finished & ended["landed"]
        stats = {
            "valid": jnp.sum(valid, dtype=jnp.float32), "reward": masked_sum(reward, valid),
            "episodes": jnp.sum(finished, dtype=jnp.float32), "landed": jnp.sum(landed, dtype=jnp.float32),
            "episode_return": masked_sum(episode_return, finished),
            "final_distance": masked_sum(next_state.metrics["distance"], finished),
            "center_distance": masked_sum(ended["center_distance"], landed),
            "mission_time": masked_sum(ended["mission_time"], landed),
            "nonfinite": jnp.sum(~valid, dtype=jnp.float32),
        }
        ls = ls._replace(
            env_state=next_state, memory=next_memory(state.obs, z, done, cfg.fusion.spec), env_steps=ls.env_steps + n,
            nonfinite_count=ls.nonfinite_count + jnp.sum(~valid),
            episode_return=jnp.where(done > 0, 0.0, episode_return),
            nav_norm=normalizer.update(ls.nav_norm, state.obs["nav"], valid),
            privileged_norm=normalizer.update(ls.privileged_norm, privileged_raw, valid),
        )
        return ls, Step(batch, value, reward, done), stats

    def rollout_step(ls: LoopState, frozen: Frozen) -> tuple[LoopState, tuple[Step, Metrics]]:
        key, k_act = jax.random.split(ls.key)
        ls, step, stats = act(ls._replace(key=key), k_act, frozen)
        return ls, (step, stats)

    def minibatch_update(carry: tuple[dict, AdamState, Array], batch: Batch, nav_mean: Array, nav_std: Array,
                         imitation: Array) -> tuple[tuple[dict, AdamState, Array], Metrics]:
        params, adam, updates = carry
        (_, diagnostics), grads = jax.value_and_grad(ppo_loss, has_aux=True)(
            params, batch, nav_mean, nav_std, imitation, cfg)
        params, adam = adam_update(grads, adam, params, cfg.learning_rate, max_grad_norm=cfg.max_grad_norm)
        return (params, adam, updates + 1), diagnostics

    def epoch(ls: LoopState) -> tuple[LoopState, Metrics]:
        # The policy that acts is the one the epoch starts with: its normalisers too, frozen through the rollout.
        frozen = (ls.nav_norm.mean, normalizer.std(ls.nav_norm), ls.privileged_norm)
        nav_mean, nav_std, _ = frozen
        ls, (steps, stats) = jax.lax.scan(lambda c, _: rollout_step(c, frozen), ls, None, length=config.rollout_steps)
        _, last_value, _, _, _ = evaluate(ls.params, ls.env_state, ls.memory, frozen)
        advantage, target = gae(steps.reward, steps.value, steps.done, last_value, cfg.gamma, cfg.gae_lambda)
        rows = steps.batch._replace(advantage=advantage, target=target)
        # sizes, not -1: a memoryless lander's memory is empty
        rows = jax.tree.map(lambda x: x.reshape(x.shape[0] * x.shape[1], *x.shape[2:]), rows)
        imitation = cfg.imitation_coef * jnp.clip(1.0 - ls.env_steps / cfg.imitation_steps, cfg.imitation_floor, 1.0)

        def pass_over(carry: tuple, key: Array) -> tuple[tuple, Metrics]:
            order = jax.random.permutation(key, config.env_steps_per_epoch)
            size = config.env_steps_per_epoch // cfg.minibatches
            shuffled = jax.tree.map(lambda x: x[order].reshape(cfg.minibatches, size, *x.shape[1:]), rows)
            return jax.lax.scan(lambda c, b: minibatch_update(c, b, nav_mean, nav_std, imitation), carry, shuffled)

        key, k_passes = jax.random.split(ls.key)
        (params, adam, updates), diagnostics = jax.lax.scan(
            pass_over, (ls.params, ls.adam, ls.updates), jax.random.split(k_passes, cfg.update_epochs))
        ls = ls._replace(params=params, adam=adam, updates=updates, key=key)
        totals = jax.tree.map(jnp.sum, stats)
        metrics = {
            "reward": ratio(totals["reward"], totals["valid"]), "episodes": totals["episodes"],
            "landed_pct": 100.0 * ratio(totals["landed"], totals["episodes"]),
            "episode_return": ratio(totals["episode_return"], totals["episodes"]),
            "final_distance_m": ratio(totals["final_distance"], totals["episodes"]),
            "center_distance_m": ratio(totals["center_distance"], totals["landed"]),
            "mission_time_s": ratio(totals["mission_time"], totals["landed"]),
            "nonfinite": totals["nonfinite"], "imitation_weight": imitation,
        } | jax.tree.map(jnp.mean, diagnostics) | {
            "env_steps": ls.env_steps, "updates": ls.updates, "nonfinite_total": ls.nonfinite_count,
        }
        return ls, metrics

    epoch_jit = jax.jit(epoch, donate_argnums=0)
    # compiled on first need only: a non-finite physics state is rare, and a reset is a second simulator in a program
    reset_broken = jax.jit(lambda ls: ls._replace(env_state=env.reset_broken(ls.env_state)), donate_argnums=0)

    def epoch_fn(ls: LoopState) -> tuple[LoopState, Metrics]:
        """One epoch (one jitted program), after a fresh sea for every env whose physics went non-finite in the last
        one (it waited, blanked, its steps left out and counted); donates its argument."""
        if bool(jnp.any(ls.env_state.info["nonfinite"])):  # waits for the last epoch (train.py has read its metrics)
            ls = reset_broken(ls)
        return epoch_jit(ls)

    return seeded_init(init, config.seed), epoch_fn


def lander_weights(ls: LoopState) -> dict[str, Array]:
    """The weights the lander's file would hold after this loop state (encoder, policy head, nav normaliser)."""
    return encoder_weights(ls.params, ls.nav_norm.mean, normalizer.std(ls.nav_norm))


def make_greedy_flight(env: Env, spec: LanderSpec, horizon: int) -> Callable[[dict, State], State]:
    """A jitted flight of a lander's weights, greedy, for `horizon` decisions of the batched `env` from its batched
    `start` states (`env.reset(keys)`, or a trainer's `start_states`), its memory carried from zeros: the final
    batched state. Wrapped in `nest_mjx.envs.autoreset.HoldDecided`, a decided env is kept as it ended."""

    @jax.jit
    def fly(weights: dict, start: State) -> State:
        def one(carry: tuple[State, Array], _: None) -> tuple[tuple[State, Array], None]:
            state, memory = carry
            action, memory = lander_action(weights, state.obs, memory, spec)
            return (env.step(state, action), memory), None

        memory = jnp.zeros((*start.done.shape, memory_size(spec, weights["final_ln_g"].shape[-1])), jnp.float32)
        return jax.lax.scan(one, (start, memory), None, length=horizon)[0][0]

    return fly


def start_states(ls: LoopState) -> State:
    """A copy of the loop's batched env states as the single env's (`LandingAutoReset`'s `ended` dropped): at init,
    the starts its training began from, for `make_greedy_flight` (copied: `epoch_fn` donates the loop state)."""
    state = ls.env_state
    return jax.tree.map(jnp.copy, state.replace(info={k: v for k, v in state.info.items() if k != "ended"}))


__all__ = ["LoopState", "PPOTrainConfig", "lander_weights", "make_greedy_flight", "make_train", "next_memory",
           "start_states"]
