"""The Brax stabiliser environment: API, registration, time limit, fresh-sea auto-reset, non-finite handling."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import CHEAP_COMPILE
from brax import envs
from brax.envs.base import State, Wrapper

from nest_mjx.envs.autoreset import StaggeredEpisodes
from nest_mjx.envs.stabiliser import NestStabiliserEnv, make_training_env
from nest_mjx.sensors.settling import WARMUP_S

EPISODE = 6
BATCH = 3


@pytest.fixture(scope="module")
def env_reset():
    """The batched training env and its compiled reset and step (BATCH envs)."""
    env = make_training_env("rough", EPISODE, stagger=False)  # in step, so the time limit lands on a known step
    return env, jax.jit(env.reset, compiler_options=CHEAP_COMPILE), jax.jit(env.step, compiler_options=CHEAP_COMPILE)


@pytest.fixture(scope="module")
def rollout(env_reset):
    """Two episodes and a bit of three envs, with a non-finite state injected into env 1."""
    _, reset, step = env_reset
    state = reset(jax.random.split(jax.random.PRNGKey(0), BATCH))
    trace = [state]
    for i in range(2 * EPISODE + 1):
        if i == 2:
            data = state.pipeline_state.data
            state = state.replace(pipeline_state=state.pipeline_state._replace(data=data.replace(qvel=data.qvel.at[1, 0].set(jnp.nan))))
        state = step(state, jnp.zeros((BATCH, 2)))
        trace.append(state)
    return trace


def test_registered_and_sized() -> None:
    env = envs.get_environment("nest_stabiliser", sea="calm")
    assert isinstance(env, NestStabiliserEnv)
    assert env.observation_size == 10 and env.action_size == 2
    with pytest.raises(ValueError, match="stormy"):
        NestStabiliserEnv("stormy")


def test_time_limit_truncates_and_restarts_on_a_fresh_sea(rollout) -> None:
    end = rollout[EPISODE]  # the step that hit the time limit
    assert np.asarray(end.done)[[0, 2]].tolist() == [1.0, 1.0]
    assert np.asarray(end.info["truncation"])[[0, 2]].tolist() == [1.0, 1.0]
    before = np.asarray(rollout[EPISODE - 1].pipeline_state.sea.wind_speed)
    after = np.asarray(end.pipeline_state.sea.wind_speed)
    assert np.all(before[[0, 2]] != after[[0, 2]])  # a new sea state, not the first one again
    assert np.all((5.5 <= after) & (after <= 6.5))  # drawn from the rough band
    assert not np.allclose(end.info["last_obs"][0], end.obs[0])  # true final obs kept apart
    assert float(rollout[EPISODE + 1].done[0]) == 0.0  # the new episode runs on


def test_resets_draw_seas_from_every_direction(env_reset) -> None:
    _, reset, _ = env_reset  # compiled already for the rollout: eight more resets cost no compile
    keys = jax.random.split(jax.random.PRNGKey(1), 8 * BATCH).reshape(8, BATCH, -1)
    deg = np.degrees(np.concatenate([np.asarray(reset(k).pipeline_state.sea.wind_direction) for k in keys]))
    assert np.all((0.0 <= deg) & (deg < 360.0))
    assert all(np.any((lo <= deg) & (deg < lo + 90.0)) for lo in (0.0, 90.0, 180.0, 270.0))  # not just 0..90


def test_nonfinite_state_ends_that_env_only(rollout) -> None:
    hit = rollout[3]
    assert np.asarray(hit.info["nonfinite"]).tolist() == [False, True, False]
    assert np.asarray(hit.done).tolist() == [0.0, 1.0, 0.0]
    assert float(hit.info["truncation"][1]) == 0.0
    assert np.all(np.isfinite(np.asarray(hit.obs)))  # restarted on a fresh, finite state
    assert np.all(np.isfinite(np.asarray(rollout[-1].pipeline_state.data.qpos)))


def test_metrics_score_after_the_warmup_and_the_reward_tracks_the_tilt(env_reset, rollout) -> None:
    """The logged tilts count from WARMUP_S after power-on, as the trials score; the reward pays for every step."""
    _, _, step = env_reset
    state = rollout[1]  # clean in every env
    power_on = np.array([WARMUP_S - 0.03, WARMUP_S - 0.01, WARMUP_S + 5.0], np.float32)  # the step adds 0.02 s
    state = step(state.replace(info={**state.info, "power_on_s": jnp.asarray(power_on)}), jnp.zeros((BATCH, 2)))
    np.testing.assert_allclose(np.asarray(state.info["power_on_s"]), power_on + 0.02, atol=1e-5)
    scored = np.asarray(state.metrics["scored"])
    assert scored.tolist() == [0.0, 1.0, 1.0]
    assert np.asarray(state.info["cold_start"]).tolist() == [True, False, False]  # the trainer learns where it is scored
    tilt, reward = np.asarray(state.metrics["nest_tilt_deg"]), np.asarray(state.reward)
    assert tilt[0] == 0.0 and reward[0] < 0.0  # unscored, still rewarded
    assert np.all(tilt[1:] > 0.0)
    np.testing.assert_allclose(reward[1:], -tilt[1:] - 0.5 * (tilt[1:] > 1.0), atol=1e-4)  # zero action: no smoothness
    assert np.all(np.asarray(state.metrics["deck_tilt_deg"])[1:] > 0.0)


class _CompiledReset(Wrapper):
    """`env` with its reset replaced by an already compiled one."""

    def __init__(self, env, reset) -> None:
        super().__init__(env)
        self.compiled_reset = reset

    def reset(self, rng: jax.Array) -> State:
        return self.compiled_reset(rng)


def test_staggered_first_episodes_end_apart(env_reset) -> None:
    """The training env spreads the batch's episode clocks, so the time limits (and power-ons) do not coincide.
    The stagger wraps the module's env as `make_training_env` does and calls its compiled reset (no second compile)."""
    episode = 40
    default = make_training_env("rough", episode)
    assert isinstance(default, StaggeredEpisodes) and default.episode_steps == episode  # staggered unless asked not to be
    env, reset, _ = env_reset
    staggered = StaggeredEpisodes(_CompiledReset(env, reset), episode)
    keys = jax.random.split(jax.random.PRNGKey(1), 6 * BATCH).reshape(6, BATCH, -1)
    steps = np.concatenate([np.asarray(staggered.reset(k).info["steps"]) for k in keys])
    assert np.all((0 <= steps) & (steps < episode)) and len(np.unique(steps)) >= len(steps) // 2


def test_a_residual_env_and_its_exported_file_send_the_same_commands() -> None:
    """On `base="pid_ff"` the action is a correction to pid_ff: the env stepped with a constant action and the
    exported file form of the same policy (a network whose output is that action, the base in linear form), run by
    eval.py's `policy_stabiliser` in the simulator, move the Nest alike; and the correction does move it. At a reach
    other than the default `RESIDUAL_SCALE` (train.py --residual-scale), as train.py exports it."""
    from agents.inference import Policy
    from eval import policy_stabiliser
    from nest_mjx.control.stabilisers import closed_loop, linear_form
    scale = 0.4  # not RESIDUAL_SCALE (0.25)
    env = NestStabiliserEnv("rough", base="pid_ff", residual_scale=scale)
    steps, unit = 30, np.array([0.6, -0.4], np.float32)
    start = env.reset(jax.random.PRNGKey(4))

    def run_env(action):
        def body(state, _):
            state = env.step(state, action)
            return state, (state.pipeline_state.setpoint.roll, state.pipeline_state.setpoint.pitch)
        return jax.lax.scan(body, start, None, length=steps)[1]

    run = jax.jit(run_env, compiler_options=CHEAP_COMPILE)
    residual, plain = np.asarray(run(jnp.asarray(unit))), np.asarray(run(jnp.zeros(2)))
    zeros = [np.zeros((10, 2), np.float32)]
    file = Policy.from_parts(zeros, [np.arctanh(unit)], "relu", np.zeros(10), np.ones(10), 5.0,
                             -env.residual_scale, env.residual_scale, linear_form("pid_ff", env.sim))
    np.testing.assert_allclose(file(np.zeros(10)), scale * unit, atol=1e-6)
    batched = jax.tree.map(lambda x: x[None], start.pipeline_state)
    record = lambda s: (s.setpoint.roll[0], s.setpoint.pitch[0])  # noqa: E731
    loop = jax.jit(lambda: closed_loop(env.sim, policy_stabiliser(file), batched, steps, record),
                   compiler_options=CHEAP_COMPILE)
    np.testing.assert_allclose(np.asarray(loop()), residual, atol=1e-5)
    assert np.abs(residual - plain).max() > 0.1 * scale * env.sim.config.low_level.max_rate * env.sim.config.control_dt
    with pytest.raises(ValueError, match="base"):
        NestStabiliserEnv("rough", base="feedforward")
    with pytest.raises(ValueError, match="residual_scale"):
        NestStabiliserEnv("rough", base="pid_ff", residual_scale=0.0)
