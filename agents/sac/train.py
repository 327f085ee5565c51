"""SAC training loop over a batched Brax env: config, loop state, one jitted epoch (checkpoints: `agents.core.checkpoint`).

PureJaxRL style: `make_train(env, config)` returns `init_fn` and `epoch_fn`; one
`epoch_fn` call is a single jitted program that scans `steps_per_epoch` batched
env steps with buffer inserts and gradient updates inside, so the host only runs
between epochs (logging, checkpoints).

Env contract (any `brax.envs.base.Env`, already batched over B = num_envs:
`reset(keys (B, 2))`, `step(state, actions (B, A))`, actions in [-1, 1]):
  - finished envs auto-reset with a fresh key, so after a done step `state.obs` is
    the new episode's first observation and `info["last_obs"]` (B, obs_dim) is the
    old episode's true final one;
  - `done` (B,) is 1 when the episode ended, `info["truncation"]` (B,) 1 when that
    end was the time limit (terminated = done (1 - truncation), so a truncation
    bootstraps; see `replay`);
  - optional `info["nonfinite"]` (B,) bool: the physics went non-finite (the env
    resets it). Such a transition, and any transition holding a NaN/inf, is left
    out of the buffer, the normaliser, the episode statistics, and counted;
  - `metrics` is a dict of (B,) per-env values, averaged over valid transitions;
  - optional `info["cold_start"]` (B,) bool: the state's observation is not one to learn
    from (the stabiliser's sensors still aligning after power-on). A transition from such
    a state is stepped and logged but left out of the buffer and the normaliser, so the
    agent learns from the regime it is scored on; during the random warm-up such a step
    takes the zero action, and after it the policy's own, as in the evaluation.

The update-to-data ratio is updates_per_step / steps_per_update: each "cycle" is
steps_per_update batched env steps followed by updates_per_step SAC updates (both
integers, so 1/4 or 2/1 are exact). Learning starts once warmup_steps transitions
(random uniform actions until then) are stored and the buffer holds a batch.
Counters are int32 (env_steps counts transitions: num_envs per batched step),
good to 2^31 transitions.
"""

import dataclasses
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from brax.envs.base import Env, State

from agents.core import normalizer
from agents.core.loop import masked_sum, ratio, seeded_init
from agents.sac.learner import SACConfig, TrainState, explore_action, sac_init, sac_update
from agents.sac.replay import ReplayBuffer, Transition, insert, replay_init, sample

Array = jax.Array
PyTree = Any
Metrics = dict[str, Array]


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class SACTrainConfig:
    """Training-loop sizes (hashable, static under jit). Step counts are transitions unless named per batched step."""

    num_envs: int = 256
    total_env_steps: int = 1_000_000
    warmup_steps: int = 10_000
    updates_per_step: int = 1
    steps_per_update: int = 1
    buffer_capacity: int = 1_000_000
    steps_per_epoch: int = 100
    seed: int = 0
    sac: SACConfig = SACConfig()

    def __post_init__(self) -> None:
        for name in ("num_envs", "total_env_steps", "updates_per_step", "steps_per_update", "steps_per_epoch"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.warmup_steps < 0:
            raise ValueError(f"warmup_steps must be >= 0, got {self.warmup_steps}")
        if self.steps_per_epoch % self.steps_per_update:
            raise ValueError(
                f"steps_per_epoch ({self.steps_per_epoch}) must be a multiple of "
                f"steps_per_update ({self.steps_per_update})"
            )
        if self.buffer_capacity < max(self.num_envs, self.sac.batch_size):
            raise ValueError(
                f"buffer_capacity ({self.buffer_capacity}) must hold one batched step ({self.num_envs}) "
                f"and one SAC batch ({self.sac.batch_size})"
            )

    @property
    def env_steps_per_epoch(self) -> int:
        """Transitions one epoch collects."""
        return self.num_envs * self.steps_per_epoch

    @property
    def num_epochs(self) -> int:
        """Epochs needed to reach total_env_steps."""
        return math.ceil(self.total_env_steps / self.env_steps_per_epoch)


class LoopState(NamedTuple):
    """Everything the training loop carries from one epoch to the next (the checkpoint)."""

    train_state: TrainState
    buffer: ReplayBuffer
    env_state: State
    key: Array
    env_steps: Array
    updates: Array
    nonfinite_count: Array
    episode_return: Array
    episode_length: Array


def step_transitions(obs: Array, action: Array, next_state: State) -> tuple[Transition, Array]:
    """The batch's transitions from obs under action to next_state, and which are valid (invalid rows zeroed)."""
    done = next_state.done.astype(jnp.float32)
    truncation = next_state.info["truncation"].astype(jnp.float32)
    next_obs = jnp.where(done[:, None] > 0.0, next_state.info["last_obs"], next_state.obs)
    transition = Transition(
        obs=obs,
        action=action,
        reward=next_state.reward.astype(jnp.float32),
        next_obs=next_obs,
        terminated=done * (1.0 - truncation),
    )
    finite = [jnp.isfinite(x).reshape(x.shape[0], -1).all(axis=1) for x in transition]
    nonfinite = jnp.asarray(next_state.info.get("nonfinite", jnp.zeros(done.shape, bool)), bool)
    valid = ~nonfinite & jnp.all(jnp.stack(finite), axis=0)
    zeroed = jax.tree.map(lambda x: jnp.where(valid.reshape(-1, *(1,) * (x.ndim - 1)), x, 0.0), transition)
    return zeroed, valid


def _check_env_state(state: State, num_envs: int) -> None:
    """Trace-time check that the env follows the contract in this module's docstring."""
    for key in ("truncation", "last_obs"):
        if key not in state.info:
            raise ValueError(f"env state.info lacks '{key}': see agents.sac.train's env contract")
    if state.obs.ndim != 2 or state.obs.shape[0] != num_envs:
        raise ValueError(f"env obs has shape {state.obs.shape}; expected (num_envs={num_envs}, obs_dim)")


InitFn = Callable[..., LoopState]
EpochFn = Callable[[LoopState], tuple[LoopState, Metrics]]


def make_train(env: Env, config: SACTrainConfig) -> tuple[InitFn, EpochFn]:
    """(init_fn, epoch_fn): init_fn(key=PRNGKey(seed)) -> LoopState; jitted epoch_fn(state) -> (state, metrics).

    epoch_fn donates its argument: do not reuse a LoopState after passing it in.
    """
    cfg = config.sac
    num_envs, action_dim = config.num_envs, env.action_size

    def init(key: Array) -> LoopState:
        k_sac, k_env, k_loop = jax.random.split(key, 3)
        env_state = env.reset(jax.random.split(k_env, num_envs))
        _check_env_state(env_state, num_envs)
        obs_dim = env_state.obs.shape[-1]
        example = Transition(
            obs=jnp.zeros((obs_dim,)),
            action=jnp.zeros((action_dim,)),
            reward=jnp.zeros(()),
            next_obs=jnp.zeros((obs_dim,)),
            terminated=jnp.zeros(()),
        )
        zero = jnp.zeros((), jnp.int32)
        return LoopState(
            train_state=sac_init(k_sac, obs_dim, action_dim, cfg),
            buffer=replay_init(example, config.buffer_capacity),
            env_state=env_state,
            key=k_loop,
            env_steps=zero,
            updates=zero,
            nonfinite_count=zero,
            episode_return=jnp.zeros((num_envs,), jnp.float32),
            episode_length=jnp.zeros((num_envs,), jnp.int32),
        )

    def env_step(ls: LoopState, _: None) -> tuple[LoopState, Metrics]:
        key, k_explore, k_random = jax.random.split(ls.key, 3)
        obs = ls.env_state.obs
        cold = ls.env_state.info.get("cold_start", jnp.zeros((num_envs,), bool))  # of the state obs came from
        warming_up = ls.buffer.size < config.warmup_steps  # until warmup_steps transitions are stored
        action = jnp.where(
            warming_up,
            # Random exploration on the steps that are stored; a cold-start step holds still (zero rates) instead,
            # so the Nest meets the first stored step near level rather than where 40 s of random rates drove it.
            jnp.where(cold[:, None], 0.0, jax.random.uniform(k_random, (num_envs, action_dim), jnp.float32, -1.0, 1.0)),
            explore_action(ls.train_state, obs, k_explore, cfg),
        )
        next_state = env.step(ls.env_state, action)
        transition, valid = step_transitions(obs, action, next_state)
        stored = valid & ~cold
        train_state = ls.train_state._replace(normalizer=normalizer.update(ls.train_state.normalizer, obs, stored))

        episode_return = ls.episode_return + jnp.where(valid, transition.reward, 0.0)
        episode_length = ls.episode_length + 1
        finished = valid & (next_state.done > 0)
        ended = finished | ~valid
        n_invalid = jnp.sum(~valid, dtype=jnp.int32)
        stats = {
            "valid": jnp.sum(valid, dtype=jnp.float32),
            "reward": masked_sum(transition.reward, valid),
            "episodes": jnp.sum(finished, dtype=jnp.float32),
            "episode_return": masked_sum(episode_return, finished),
            "episode_length": masked_sum(episode_length, finished),
            "nonfinite": n_invalid.astype(jnp.float32),
        } | {f"env/{k}": masked_sum(v, valid) for k, v in next_state.metrics.items()}
        ls = ls._replace(
            train_state=train_state,
            buffer=insert(ls.buffer, transition, stored),
            env_state=next_state,
            key=key,
            env_steps=ls.env_steps + num_envs,
            nonfinite_count=ls.nonfinite_count + n_invalid,
            episode_return=jnp.where(ended, 0.0, episode_return),
            episode_length=jnp.where(ended, 0, episode_length),
        )
        return ls, stats

    def one_update(train_state: TrainState, key: Array, buffer: ReplayBuffer) -> tuple[TrainState, Metrics]:
        k_sample, k_update = jax.random.split(key)
        return sac_update(train_state, sample(buffer, k_sample, cfg.batch_size), k_update, cfg)

    def learn(train_state: TrainState, buffer: ReplayBuffer, key: Array) -> tuple[TrainState, Metrics]:
        keys = jax.random.split(key, config.updates_per_step)
        train_state, metrics = jax.lax.scan(lambda ts, k: one_update(ts, k, buffer), train_state, keys)
        return train_state, jax.tree.map(jnp.mean, metrics)

    def skip(train_state: TrainState, buffer: ReplayBuffer, key: Array) -> tuple[TrainState, Metrics]:
        shapes = jax.eval_shape(learn, train_state, buffer, key)[1]
        return train_state, jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)

    def cycle(ls: LoopState, _: None) -> tuple[LoopState, tuple[Metrics, Metrics, Array]]:
        ls, step_stats = jax.lax.scan(env_step, ls, None, length=config.steps_per_update)
        key, k_learn = jax.random.split(ls.key)
        ready = ls.buffer.size >= max(config.warmup_steps, cfg.batch_size)
        train_state, update_stats = jax.lax.cond(ready, learn, skip, ls.train_state, ls.buffer, k_learn)
        ls = ls._replace(train_state=train_state, key=key, updates=ls.updates + ready * config.updates_per_step)
        return ls, (jax.tree.map(jnp.sum, step_stats), update_stats, ready)

    def epoch(ls: LoopState) -> tuple[LoopState, Metrics]:
        cycles = config.steps_per_epoch // config.steps_per_update
        ls, (steps, updates, ready) = jax.lax.scan(cycle, ls, None, length=cycles)
        steps = jax.tree.map(jnp.sum, steps)
        n_ready = jnp.sum(ready)
        metrics = {
            "reward": ratio(steps["reward"], steps["valid"]),
            "episodes": steps["episodes"],
            "episode_return": ratio(steps["episode_return"], steps["episodes"]),
            "episode_length": ratio(steps["episode_length"], steps["episodes"]),
            "nonfinite": steps["nonfinite"],
        }
        metrics |= {k: ratio(v, steps["valid"]) for k, v in steps.items() if k.startswith("env/")}
        metrics |= {k: ratio(masked_sum(v, ready), n_ready) for k, v in updates.items()}
        metrics |= {
            "env_steps": ls.env_steps,
            "updates": ls.updates,
            "nonfinite_total": ls.nonfinite_count,
            "buffer_size": ls.buffer.size,
        }
        return ls, metrics

    return seeded_init(init, config.seed), jax.jit(epoch, donate_argnums=0)


def train_loop(
    loop_state: LoopState,
    epoch_fn: EpochFn,
    epochs: int,
    on_epoch: Callable[[int, LoopState, dict[str, float]], bool | None] | None = None,
) -> LoopState:
    """Run up to `epochs` epochs; after each, on_epoch(i, state, host metrics) may return True to stop early."""
    for i in range(epochs):
        loop_state, metrics = epoch_fn(loop_state)
        if on_epoch is not None and on_epoch(i, loop_state, {k: v.item() for k, v in jax.device_get(metrics).items()}):
            break
    return loop_state
