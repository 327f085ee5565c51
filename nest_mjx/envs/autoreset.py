"""Batched restarts for every env of this package: onto a fresh sea, and out of step with each other.

Brax's own `AutoResetWrapper` would restore each env's *first* state (the same sea
forever); `FreshSeaAutoReset` resets finished envs with a fresh key instead, keeps the
episode's true last observation in `info["last_obs"]`, and skips the reset computation
entirely on steps where no env finished.

`StaggeredEpisodes` starts each env's episode clock at a random step, so the batch's
time limits, and the sensor power-ons that follow them, fall apart instead of landing on
the same step: measured on the CPU before it existed, a batch restarting in step filled
whole epochs of the replay buffer with cold-start data (BENCHMARKS.md, stabiliser II).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs.base import State, Wrapper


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
            done = state.done.astype(bool)

            def pick(new: jax.Array, old: jax.Array) -> jax.Array:
                return jnp.where(done.reshape(done.shape + (1,) * (old.ndim - 1)), new, old)

            carried = {"last_obs": state.info["last_obs"], "truncation": state.info["truncation"], "nonfinite": state.info["nonfinite"]}
            merged = jax.tree.map(pick, fresh.replace(metrics=state.metrics, reward=state.reward, done=state.done), state)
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


__all__ = ["FreshSeaAutoReset", "StaggeredEpisodes"]
