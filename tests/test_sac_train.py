"""SAC training loop on a toy point-mass env: learning, non-finite filtering, episode ends, exact resume, checkpoints."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.base import Env, State

from agents.sac.learner import SACConfig, TrainState, greedy_action
from agents.core.checkpoint import load_checkpoint, save_checkpoint
from agents.sac.train import LoopState, SACTrainConfig, make_train, train_loop

DT = 0.1
HORIZON = 50


class PointMass(Env):
    """1-D point mass under a force in [-1, 1], natively batched; obs (pos, vel, t / horizon).

    Reward -(pos^2 + 0.1 a^2). Episodes end at the time limit (truncation), optionally
    when |pos| > bound (termination), and in the first `poison_envs` envs at episode
    step `poison_step`, whose position turns NaN (flagged in info["nonfinite"]). With `cold_steps`, a state
    earlier than that episode step carries info["cold_start"] (the trainer must not learn from it).
    Finished envs restart from a fresh key; info["last_obs"] keeps the true final obs.
    """

    def __init__(self, num_envs: int, bound: float = jnp.inf, poison_envs: int = 0, poison_step: int = 7,
                 cold_steps: int = 0):
        self.num_envs, self.bound, self.poison_envs, self.poison_step = num_envs, bound, poison_envs, poison_step
        self.cold_steps = cold_steps

    def _cold(self, info: dict) -> dict:
        return info | ({"cold_start": info["t"] < self.cold_steps} if self.cold_steps else {})

    observation_size = 3
    action_size = 1
    backend = "jax"

    def _first_obs(self, keys: jax.Array) -> jax.Array:
        u = jax.vmap(lambda k: jax.random.uniform(k, (2,), minval=-1.0, maxval=1.0))(keys)
        return jnp.stack([u[:, 0], 0.5 * u[:, 1], jnp.zeros(self.num_envs)], axis=-1)

    def reset(self, rng: jax.Array) -> State:
        rng, keys = _split(rng)
        obs = self._first_obs(keys)
        zeros = jnp.zeros(self.num_envs)
        info = {"rng": rng, "t": jnp.zeros(self.num_envs, jnp.int32), "truncation": zeros, "last_obs": obs,
                "nonfinite": jnp.zeros(self.num_envs, bool)}  # fmt: skip
        return State(pipeline_state=None, obs=obs, reward=zeros, done=zeros, metrics={"cost": zeros}, info=self._cold(info))

    def step(self, state: State, action: jax.Array) -> State:
        a = jnp.clip(action[:, 0], -1.0, 1.0)
        t = state.info["t"] + 1
        pos, vel = dynamics(state.obs[:, 0], state.obs[:, 1], a)
        poisoned = (jnp.arange(self.num_envs) < self.poison_envs) & (t == self.poison_step)
        pos = jnp.where(poisoned, jnp.nan, pos)
        last_obs = jnp.stack([pos, vel, t / HORIZON], axis=-1)
        nonfinite = ~jnp.all(jnp.isfinite(last_obs), axis=-1)
        terminated = jnp.abs(pos) > self.bound
        truncated = (t >= HORIZON) & ~terminated & ~nonfinite
        done = terminated | truncated | nonfinite
        rng, keys = _split(state.info["rng"])
        cost = pos**2 + 0.1 * a**2
        info = {"rng": rng, "t": jnp.where(done, 0, t), "truncation": truncated.astype(jnp.float32),
                "last_obs": last_obs, "nonfinite": nonfinite}  # fmt: skip
        return state.replace(
            obs=jnp.where(done[:, None], self._first_obs(keys), last_obs),
            reward=-cost,
            done=done.astype(jnp.float32),
            metrics={"cost": cost},
            info=self._cold(info),
        )


def _split(keys: jax.Array) -> tuple[jax.Array, jax.Array]:
    pairs = jax.vmap(jax.random.split)(keys)
    return pairs[:, 0], pairs[:, 1]


def dynamics(pos: jax.Array, vel: jax.Array, a: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Semi-implicit Euler: velocity first, then position."""
    vel = vel + DT * a
    return pos + DT * vel, vel


SMALL_SAC = SACConfig(
    actor_hidden=(64, 64), critic_hidden=(64, 64), batch_size=128, actor_lr=1e-3, critic_lr=1e-3, alpha_lr=1e-3
)


@jax.jit
def greedy_cost(train_state: TrainState) -> jax.Array:
    """Mean episode cost of the greedy policy over 64 fixed start states."""
    env = PointMass(64)

    def step(state, _):
        state = env.step(state, greedy_action(train_state, state.obs, SMALL_SAC))
        return state, -state.reward

    start = env.reset(jax.random.split(jax.random.PRNGKey(1234), 64))
    return jnp.mean(jnp.sum(jax.lax.scan(step, start, None, length=HORIZON)[1], axis=0))


def test_smoke_training_improves_the_greedy_policy():
    config = SACTrainConfig(
        num_envs=16, total_env_steps=16 * 50 * 40, warmup_steps=800, buffer_capacity=50_000, steps_per_epoch=50,
        sac=SMALL_SAC,
    )  # fmt: skip
    init_fn, epoch_fn = make_train(PointMass(config.num_envs), config)
    state = init_fn()
    before = float(greedy_cost(state.train_state))
    history = []
    state = train_loop(state, epoch_fn, config.num_epochs, on_epoch=lambda i, s, m: history.append(m))
    after = float(greedy_cost(state.train_state))
    assert after < 0.5 * before, (before, after)
    assert history[-1]["episode_return"] > history[0]["episode_return"]
    assert history[-1]["env_steps"] == config.total_env_steps
    # One update per batched step, from the step that completes the warm-up on.
    steps, warmup_steps = config.total_env_steps // 16, config.warmup_steps // 16
    assert history[-1]["updates"] == steps - warmup_steps + 1


# One configuration shared by the filtering and resume tests: terminations, truncations,
# non-finite steps in 3 of 8 envs, and a fractional update ratio (1 update per 2 steps).
EDGE_CONFIG = SACTrainConfig(
    num_envs=8, total_env_steps=8 * 100 * 2, warmup_steps=8 * 60, updates_per_step=1, steps_per_update=2,
    buffer_capacity=4096, steps_per_epoch=100, sac=dataclasses.replace(SMALL_SAC, batch_size=32),
)  # fmt: skip


@pytest.fixture(scope="module")
def edge_train():
    return make_train(PointMass(EDGE_CONFIG.num_envs, bound=1.5, poison_envs=3), EDGE_CONFIG)


def test_buffer_holds_true_transitions_and_no_nonfinite_ones(edge_train):
    init_fn, epoch_fn = edge_train
    state, first = epoch_fn(init_fn())
    state, second = epoch_fn(state)
    data = jax.device_get(state.buffer.data)
    size = int(state.buffer.size)

    assert int(state.nonfinite_count) > 0
    assert first["nonfinite"] + second["nonfinite"] == state.nonfinite_count
    assert size == int(state.env_steps) - int(state.nonfinite_count)  # the buffer has not wrapped
    assert all(np.all(np.isfinite(x)) for x in jax.tree.leaves(data))  # no NaN anywhere, scratch row included
    assert all(np.all(np.isfinite(x)) for x in jax.tree.leaves(state.train_state))
    # 100 cycles of 2 batched steps; learning starts with the cycle that stores the warm-up's 480th transition: after
    # k batched steps 8 k were taken and 3 floor(k / 7) of them left out (the poisoned envs' step 7 of each episode).
    first = next(c for c in range(1, 101) if 8 * 2 * c - 3 * (2 * c // 7) >= EDGE_CONFIG.warmup_steps)
    assert first == 32 and int(state.updates) == 100 - first + 1

    obs, action, next_obs, terminated = (x[:size] for x in (data.obs, data.action, data.next_obs, data.terminated))
    pos, vel = dynamics(obs[:, 0], obs[:, 1], action[:, 0])
    # Every stored next_obs is the true successor, also at episode ends (never the reset obs) ...
    np.testing.assert_allclose(next_obs[:, 0], pos, atol=1e-6)
    np.testing.assert_allclose(next_obs[:, 1], vel, atol=1e-6)
    np.testing.assert_allclose(next_obs[:, 2], obs[:, 2] + 1.0 / HORIZON, atol=1e-6)
    # ... terminated marks exactly the out-of-bounds ends, and time-limit ends bootstrap.
    out_of_bounds = np.abs(pos) > 1.5
    np.testing.assert_array_equal(terminated, out_of_bounds.astype(np.float32))
    truncated = np.isclose(next_obs[:, 2], 1.0) & ~out_of_bounds
    assert out_of_bounds.any() and truncated.any()
    assert np.all(terminated[truncated] == 0.0)


def test_cold_start_states_are_stepped_but_never_learned_from():
    """A state flagged info["cold_start"] (the stabiliser's aligning sensors) gives no stored transition and no
    normaliser sample; the random warm-up waits for warmup_steps stored transitions, not steps taken."""
    config = dataclasses.replace(EDGE_CONFIG, steps_per_epoch=100, total_env_steps=8 * 100)
    init_fn, epoch_fn = make_train(PointMass(config.num_envs, cold_steps=10), config)
    start = np.asarray(init_fn().env_state.obs)  # epoch_fn donates its input: a second init for the start
    state, metrics = epoch_fn(init_fn())
    size = int(state.buffer.size)
    obs = np.asarray(state.buffer.data.obs)[:size]
    # 100 steps of 50-step episodes: steps 0-9 of each episode are cold, so 80 of every 100 transitions are kept.
    assert int(state.env_steps) == 800 and size == 8 * 80
    assert obs[:, 2].min() >= 10 / HORIZON - 1e-6  # no transition from a cold state
    # During the random warm-up a cold step holds still (zero force): the first stored state is the start coasted.
    np.testing.assert_allclose(obs[:8, 1], start[:, 1], atol=1e-6)
    np.testing.assert_allclose(obs[:8, 0], start[:, 0] + 10 * DT * start[:, 1], atol=1e-5)
    assert float(state.train_state.normalizer.count) == size  # the normaliser saw exactly what the buffer holds
    assert metrics["env_steps"] == 800  # the cold steps still ran and count as steps
    # 8 stored a step except in each episode's first 10: 320 by step 50, the warm-up's 480 at step 80 (cycle 40).
    assert int(state.updates) == 50 - 40 + 1


def test_healthy_envs_run_as_without_the_poisoned_ones_until_the_first_update():
    """Issue 17's physics faults in training: 3 of 8 envs given a NaN state, which they step into and are reset from,
    and the other 5 step for step as in the run without it until learning starts (the warm-up's actions are
    random), nothing non-finite in the buffer; the first 40 of the 60 warm-up steps, in epochs of 20 (one compile)."""
    config = dataclasses.replace(EDGE_CONFIG, steps_per_epoch=20, total_env_steps=8 * 60)
    init_fn, epoch_fn = make_train(PointMass(config.num_envs, bound=1.5), config)
    poisoned = init_fn()  # epoch_fn donates its state: each run starts from its own
    poisoned = poisoned._replace(env_state=poisoned.env_state.replace(obs=poisoned.env_state.obs.at[:3, 0].set(jnp.nan)))
    runs = []
    for state in (poisoned, init_fn()):
        trace = []
        for _ in range(2):
            state, _ = epoch_fn(state)
            trace.append(np.asarray(state.env_state.obs))
        runs.append((state, np.stack(trace)))
    (faulty, faulty_obs), (clean, clean_obs) = runs
    assert int(faulty.updates) == 0 and int(faulty.nonfinite_count) == 3 and int(clean.nonfinite_count) == 0
    np.testing.assert_array_equal(faulty_obs[:, 3:], clean_obs[:, 3:])
    assert np.all(np.isfinite(faulty_obs)) and not np.array_equal(faulty_obs[:, :3], clean_obs[:, :3])  # fresh starts
    assert all(np.all(np.isfinite(x)) for x in jax.tree.leaves(jax.device_get(faulty.buffer.data)))


def _leaves_equal(a: LoopState, b: LoopState) -> None:
    a_flat, b_flat = jax.tree_util.tree_flatten_with_path(a)[0], jax.tree.leaves(b)
    assert len(a_flat) == len(b_flat)
    for (path, x), y in zip(a_flat, b_flat):
        assert x.dtype == y.dtype and x.shape == y.shape, jax.tree_util.keystr(path)
        assert np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True), jax.tree_util.keystr(path)


def test_resume_from_checkpoint_matches_an_uninterrupted_run(edge_train, tmp_path):
    init_fn, epoch_fn = edge_train
    path = str(tmp_path / "ckpt.npz")

    straight, _ = epoch_fn(init_fn())
    straight, straight_metrics = epoch_fn(straight)

    first, _ = epoch_fn(init_fn())
    save_checkpoint(path, first, {"epoch": 1})
    del first
    resumed, extra = load_checkpoint(path, init_fn(jax.random.PRNGKey(99)))
    assert extra == {"epoch": 1}
    resumed, resumed_metrics = epoch_fn(resumed)

    _leaves_equal(straight, resumed)
    _leaves_equal(straight_metrics, resumed_metrics)


def test_mismatched_checkpoint_is_rejected(edge_train, tmp_path):
    init_fn, _ = edge_train
    path = str(tmp_path / "ckpt.npz")
    save_checkpoint(path, init_fn(), {})

    def template(config: SACTrainConfig, env: Env = PointMass(8)) -> LoopState:
        return jax.eval_shape(make_train(env, config)[0])

    with pytest.raises(ValueError, match="shape or dtype mismatch"):  # another buffer capacity
        load_checkpoint(path, template(dataclasses.replace(EDGE_CONFIG, buffer_capacity=2048)))
    with pytest.raises(ValueError, match="missing"):  # another actor architecture
        sac = dataclasses.replace(EDGE_CONFIG.sac, actor_hidden=(64, 64, 64))
        load_checkpoint(path, template(dataclasses.replace(EDGE_CONFIG, sac=sac)))
    wrong_dtype = template(EDGE_CONFIG)._replace(env_steps=jax.ShapeDtypeStruct((), jnp.float32))
    with pytest.raises(ValueError, match="float32"):
        load_checkpoint(path, wrong_dtype)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable checkpoint"):
        load_checkpoint(str(tmp_path / "junk.npz"), template(EDGE_CONFIG))
    assert load_checkpoint(path, template(EDGE_CONFIG))[1] == {}


def test_config_rejects_a_ragged_update_ratio():
    with pytest.raises(ValueError, match="multiple of steps_per_update"):
        SACTrainConfig(steps_per_epoch=10, steps_per_update=3)
