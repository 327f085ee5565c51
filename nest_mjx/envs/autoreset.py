"""Batched restarts for every env of this package: onto a fresh sea, and out of step with each other.

Brax's own `AutoResetWrapper` would restore each env's *first* state (the same sea
forever); `FreshSeaAutoReset` resets finished envs with a fresh key instead, keeps the
episode's true last observation in `info["last_obs"]`, and skips the reset computation
entirely on steps where no env finished.

`LandingAutoReset` restarts `nest_landing` for training: a finished landing relaunches
on the sea that is running (no warm-up to pay again); a non-finite one waits, blanked and
done, for `reset_broken`, which resets it onto a fresh sea between the trainer's epochs. So
the step's program holds no reset (a fresh sea, the hull settled, the warm-up: a second copy
of the simulator), which had made the lander's epoch nearly twice the program to compile
(`bench/lander_compile.py`; BENCHMARKS.md, "The lander's compile").

`HoldDecided` flies `nest_landing` to a fixed horizon, each env held as it ended (a lander's greedy flights).

`StaggeredEpisodes` starts each env's episode clock at a random step, so the batch's
time limits, and the sensor power-ons that follow them, fall apart instead of landing on
the same step: measured on the CPU before it existed, a batch restarting in step filled
whole epochs of the replay buffer with cold-start data (BENCHMARKS.md, stabiliser II).
Since the trainer stores nothing from the cold start (`nest_stabiliser`'s
`info["cold_start"]`), in-step restarts would instead leave whole epochs with nothing to store.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from brax.envs.base import State, Wrapper

from nest_mjx.uav.outcome import LandingOutcome


def where_envs(where: jax.Array, new: Any, old: Any) -> Any:
    """Per env (the leading axis of `where`, (B,)): `new` where `where`, else `old`, leaf by leaf. A leaf without that
    axis is shared by the whole batch and kept from `old`: MuJoCo Warp's contact buffer, which every env of a
    batched step fills together (and the next step refills)."""
    n = where.shape[0]

    def pick(a: jax.Array, b: jax.Array) -> jax.Array:
        if b.ndim == 0 or b.shape[0] != n:
            return b
        return jnp.where(where.reshape(where.shape + (1,) * (b.ndim - 1)), a, b)

    return jax.tree.map(pick, new, old)


class FreshSeaAutoReset(Wrapper):
    """Batched auto-reset that restarts finished envs on a fresh sea (new key each time)."""

    def reset(self, rng: jax.Array) -> State:
        state = self.env.reset(rng)
        state.info["last_obs"] = state.obs
        return state

    def step(self, state: State, action: jax.Array) -> State:
        state = self.env.step(state, action)
        state.info["last_obs"] = state.obs

        def restart(state: State) -> State:
            keys = jax.vmap(lambda k: jax.random.split(k)[0])(state.info["rng"])
            fresh = self.env.reset(keys)
            fresh.info["last_obs"] = state.info["last_obs"]
            carried = {"last_obs": state.info["last_obs"], "truncation": state.info["truncation"], "nonfinite": state.info["nonfinite"]}
            merged = where_envs(state.done > 0, fresh.replace(metrics=state.metrics, reward=state.reward, done=state.done), state)
            merged.info.update(carried)
            return merged

        return jax.lax.cond(jnp.any(state.done > 0), restart, lambda s: s, state)


class StaggeredEpisodes(Wrapper):
    """Batched: the first episode of each env starts at a random step in [0, episode_steps) of its time limit."""

    def __init__(self, env: Wrapper, episode_steps: int) -> None:
        super().__init__(env)
        self.episode_steps = episode_steps

    def reset(self, rng: jax.Array) -> State:
        state = self.env.reset(rng)
        offset = jax.vmap(lambda k: jax.random.randint(jax.random.fold_in(k, 0x57A6), (), 0, self.episode_steps))(rng)
        state.info["steps"] = offset.astype(state.info["steps"].dtype)
        return state


ENDED_KEYS = ("nonfinite", "outcome", "center_distance", "mission_time")  # the finished step's, kept in info["ended"]


def _ended(state: State) -> dict[str, jax.Array]:
    """The step's `ENDED_KEYS` and whether it landed, before any restart."""
    return {k: state.info[k] for k in ENDED_KEYS} | {"landed": state.info["outcome"] == LandingOutcome.LANDED}


class LandingAutoReset(Wrapper):
    """Batched `nest_landing` (wraps the single-env `NestLandingEnv`) with restarts for training.

    After every batched step, `info["ended"]` holds that step's `ENDED_KEYS` (and `landed`) before any
    restart (the episode statistics and the trainer's validity read them), then every
    finished env relaunches with a fresh key on its running sea; one whose physics went
    non-finite stays blanked and done (`NestLandingEnv.relaunch`) until `reset_broken`. The
    step's reward and done are kept.
    """

    def reset(self, rng: jax.Array) -> State:
        state = jax.vmap(self.env.reset)(rng)
        return state.replace(info=state.info | {"ended": _ended(state)})

    def step(self, state: State, action: jax.Array) -> State:
        state = jax.vmap(self.env.step)(state.replace(info={k: v for k, v in state.info.items() if k != "ended"}), action)
        ended = _ended(state)

        def restart(state: State) -> State:
            new = jax.vmap(self.env.relaunch)(state, _next_keys(state))
            return where_envs(state.done > 0, new.replace(metrics=state.metrics, reward=state.reward, done=state.done), state)

        state = jax.lax.cond(jnp.any(state.done > 0), restart, lambda s: s, state)
        return state.replace(info=state.info | {"ended": ended})

    def reset_broken(self, state: State) -> State:
        """Every env whose physics went non-finite reset onto a fresh sea (a fresh key), the others as they are."""
        fresh = jax.vmap(self.env.reset)(_next_keys(state))
        fresh = fresh.replace(info=fresh.info | {"ended": state.info["ended"]})
        return where_envs(state.info["nonfinite"], fresh, state)


def _next_keys(state: State) -> jax.Array:
    """(B,) keys for the batch's restarts, from each env's own."""
    return jax.vmap(lambda k: jax.random.split(k)[0])(state.info["rng"])


class HoldDecided(Wrapper):
    """Batched `nest_landing` (wraps the single-env `NestLandingEnv`) flown to a fixed horizon: an env that has ended
    stays as it ended (no restart), so a batch of flights is scored at one decision count."""

    def reset(self, rng: jax.Array) -> State:
        return jax.vmap(self.env.reset)(rng)

    def step(self, state: State, action: jax.Array) -> State:
        return where_envs(state.done > 0, state, jax.vmap(self.env.step)(state, action))


__all__ = ["ENDED_KEYS", "FreshSeaAutoReset", "HoldDecided", "LandingAutoReset", "StaggeredEpisodes", "where_envs"]
