"""agents core: Adam, networks, replay buffer, normaliser, SAC losses and update, export/inference parity."""


import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.core import networks, normalizer
from agents.core.adam import adam_init, adam_update, clip_by_global_norm
from agents.export import actor_policy
from agents.inference import FORMAT_VERSION, Policy
from agents.sac import learner as sac
from agents.sac import replay

# Jitted entry points: eager dispatch compiles every op separately, which is slower on CPU.
sac_init = jax.jit(sac.sac_init, static_argnums=(1, 2))
actor_apply = jax.jit(networks.actor_apply, static_argnums=2)
critic_apply = jax.jit(networks.critic_apply, static_argnums=3)
sample_tanh_gaussian = jax.jit(networks.sample_tanh_gaussian)
critic_target = jax.jit(sac.critic_target)

# ---------------------------------------------------------------- Adam


def test_adam_two_steps_match_hand_computation():
    # f = x^2 + 0.5 |y|^2, so g_x = 2x and g_y = y; lr 0.1, b1 0.9, b2 0.999, eps 1e-8.
    # Step 1 (any g): m = 0.1 g, v = 0.001 g^2, m_hat = g, v_hat = g^2, so p -= 0.1 sign(g)
    #   (less 0.1 eps / |g|): x 1 -> 0.9, y (3, -1) -> (2.9, -0.9).
    # Step 2 for x: g = 1.8, m = 0.9 * 0.2 + 0.1 * 1.8 = 0.36, v = 0.999 * 0.004 + 0.001 * 3.24
    #   = 0.007236; m_hat = 0.36 / 0.19 = 1.894737, v_hat = 0.007236 / 0.001999 = 3.619810,
    #   sqrt = 1.902580; x = 0.9 - 0.1 * 1.894737 / 1.902580 = 0.800412.
    # Step 2 for y = 2.9: m = 0.27 + 0.29 = 0.56, v = 0.008991 + 0.00841 = 0.017401;
    #   m_hat = 2.947368, v_hat = 8.704852, sqrt = 2.950399; y = 2.9 - 0.0998973 = 2.800103.
    #   y = -0.9 mirrors x's path scaled: g = y gives the same normalised step as g = 2x: -0.800412.
    params = {"x": jnp.float32(1.0), "y": jnp.array([3.0, -1.0])}
    grad = jax.grad(lambda p: p["x"] ** 2 + 0.5 * jnp.sum(p["y"] ** 2))
    state = adam_init(params)
    expected = [(0.9, [2.9, -0.9]), (0.800412, [2.800103, -0.800412])]
    for x_exp, y_exp in expected:
        params, state = adam_update(grad(params), state, params, lr=0.1, b1=0.9, b2=0.999, eps=1e-8)
        np.testing.assert_allclose(params["x"], x_exp, atol=2e-6)
        np.testing.assert_allclose(params["y"], y_exp, atol=2e-6)
    assert int(state.count) == 2


def test_clip_by_global_norm():
    grads = {"a": jnp.array([3.0]), "b": jnp.array([[4.0]])}
    clipped = clip_by_global_norm(grads, 1.0)
    np.testing.assert_allclose(clipped["a"], [0.6], rtol=1e-6)
    np.testing.assert_allclose(clipped["b"], [[0.8]], rtol=1e-6)
    untouched = clip_by_global_norm(grads, 10.0)
    np.testing.assert_allclose(untouched["a"], [3.0])


# ---------------------------------------------------------------- networks


def test_actor_is_the_papers_network_and_log_prob_has_tanh_correction():
    actor = sac_init(jax.random.PRNGKey(0), 10, 2, sac.SACConfig()).actor
    sizes = [actor["torso"][0]["w"].shape[0], *(layer["w"].shape[1] for layer in actor["torso"])]
    assert sizes + [actor["mean"]["w"].shape[1]] == [10, 128, 128, 64, 64, 2]
    assert actor["log_std"]["w"].shape == (64, 2)

    obs = jax.random.normal(jax.random.PRNGKey(1), (64, 10))
    mean, log_std = actor_apply(actor, obs, "relu")
    assert mean.shape == log_std.shape == (64, 2)
    big = jax.tree.map(lambda x: 1e3 * x, actor)
    _, log_std_big = actor_apply(big, obs, "relu")
    assert jnp.all(log_std_big >= networks.LOG_STD_MIN) and jnp.all(log_std_big <= networks.LOG_STD_MAX)

    # Change of variables, written independently: log N(u) - sum log(1 - tanh(u)^2).
    key = jax.random.PRNGKey(2)
    a, log_prob = sample_tanh_gaussian(key, mean, log_std)
    u = mean + jnp.exp(log_std) * jax.random.normal(key, mean.shape)
    expected = jnp.sum(jax.scipy.stats.norm.logpdf(u, mean, jnp.exp(log_std)) - jnp.log(1 - jnp.tanh(u) ** 2), -1)
    np.testing.assert_allclose(a, jnp.tanh(u), atol=1e-6)
    np.testing.assert_allclose(log_prob, expected, rtol=1e-4, atol=1e-4)


def test_twin_critics_are_stacked_and_evaluated_together():
    critic = sac_init(jax.random.PRNGKey(0), 10, 2, sac.SACConfig(critic_hidden=(32, 32))).critic
    assert critic[0]["w"].shape == (2, 12, 32) and critic[-1]["w"].shape == (2, 32, 1)
    obs, act = jnp.ones((5, 10)), jnp.zeros((5, 2))
    q = critic_apply(critic, obs, act, "relu")
    assert q.shape == (2, 5)
    for i in range(2):
        one = jax.tree.map(lambda x: x[i], critic)
        np.testing.assert_allclose(q[i], networks.mlp_apply(one, jnp.concatenate([obs, act], -1), "relu")[:, 0])
    assert not np.allclose(q[0], q[1])


# ---------------------------------------------------------------- replay buffer


def _transitions(values, nan_at=()):
    """Transitions whose every field encodes its id (obs = [id, id], reward = id, ...)."""
    v = jnp.asarray(values, jnp.float32)
    v = v.at[jnp.asarray(nan_at, jnp.int32)].set(jnp.nan) if nan_at else v
    return replay.Transition(
        obs=jnp.stack([v, v], -1), action=v[:, None], reward=v, next_obs=jnp.stack([v, v], -1), terminated=v * 0
    )


def _empty_buffer(capacity):
    example = jax.tree.map(lambda x: x[0], _transitions([0.0]))
    return replay.replay_init(example, capacity)


def test_replay_wraps_around_overwriting_the_oldest_in_order():
    insert = jax.jit(replay.insert, donate_argnums=0)
    buf = insert(_empty_buffer(5), _transitions([1, 2, 3]))
    assert (int(buf.pos), int(buf.size)) == (3, 3)
    buf = insert(buf, _transitions([4, 5, 6, 7]))  # crosses the end: 4, 5 at slots 3, 4; 6, 7 at 0, 1
    assert (int(buf.pos), int(buf.size)) == (2, 5)
    np.testing.assert_array_equal(buf.data.reward[:5], [6, 7, 3, 4, 5])
    np.testing.assert_array_equal(buf.data.obs[:5, 1], [6, 7, 3, 4, 5])
    buf = insert(buf, _transitions([8, 9, 10, 11, 12]))  # a full lap
    assert (int(buf.pos), int(buf.size)) == (2, 5)
    np.testing.assert_array_equal(buf.data.reward[:5], [11, 12, 8, 9, 10])
    with pytest.raises(ValueError, match="exceeds the buffer capacity"):
        replay.insert(buf, _transitions(range(6)))


def test_replay_never_writes_invalid_transitions():
    buf = replay.insert(_empty_buffer(5), _transitions([1, 2, 3]))
    batch = _transitions([10, 11, 12, 13, 14], nan_at=[1, 3])
    valid = jnp.array([True, False, True, False, True])
    buf = replay.insert(buf, batch, valid)
    # 10, 12, 14 go, in order, to slots 3, 4, 0 (wrapping); the NaN rows land nowhere.
    assert (int(buf.pos), int(buf.size)) == (1, 5)
    np.testing.assert_array_equal(buf.data.reward[:5], [14, 2, 3, 10, 12])
    assert all(bool(jnp.all(jnp.isfinite(x[:5]))) for x in jax.tree.leaves(buf.data))
    none = replay.insert(buf, batch, jnp.zeros(5, bool))
    assert (int(none.pos), int(none.size)) == (1, 5)
    np.testing.assert_array_equal(none.data.reward[:5], buf.data.reward[:5])


def test_replay_samples_only_filled_slots():
    buf = replay.insert(_empty_buffer(100), _transitions([7, 8, 9]))
    batch = replay.sample(buf, jax.random.PRNGKey(0), 3000)
    assert batch.obs.shape == (3000, 2)
    assert set(np.unique(batch.reward).tolist()) == {7.0, 8.0, 9.0}
    np.testing.assert_array_equal(batch.obs[:, 0], batch.reward)  # rows stay whole


def test_replay_insert_updates_in_place_under_donation():
    example = replay.Transition(jnp.zeros(10), jnp.zeros(2), jnp.zeros(()), jnp.zeros(10), jnp.zeros(()))
    buf = replay.replay_init(example, 50_000)
    batch = jax.tree.map(lambda x: jnp.ones((256, *x.shape)), example)
    compiled = jax.jit(replay.insert, donate_argnums=0).lower(buf, batch, jnp.ones(256, bool)).compile()
    stats = compiled.memory_analysis()
    buffer_bytes = sum(x.nbytes for x in jax.tree.leaves(buf.data))
    assert stats.alias_size_in_bytes >= buffer_bytes  # output aliases the donated buffer
    assert stats.temp_size_in_bytes < buffer_bytes / 100  # and no buffer-sized temporary exists


# ---------------------------------------------------------------- normaliser


def test_normalizer_matches_numpy_over_merged_batches():
    rng = np.random.default_rng(0)
    batches = [rng.normal(3.0, 2.0, (n, 4)).astype(np.float32) for n in (1, 7, 300, 64)]
    masks = [rng.random(len(b)) > 0.3 for b in batches]
    masks[0][:] = True
    batches[2][~masks[2]] = np.nan  # masked-out rows may be non-finite
    state = normalizer.normalizer_init(4)
    update = jax.jit(normalizer.update)
    for b, m in zip(batches, masks):
        state = update(state, jnp.asarray(b), jnp.asarray(m))
    kept = np.concatenate([b[m] for b, m in zip(batches, masks)]).astype(np.float64)
    assert float(state.count) == len(kept)
    np.testing.assert_allclose(state.mean, kept.mean(0), rtol=1e-5)
    np.testing.assert_allclose(normalizer.variance(state), kept.var(0), rtol=1e-4)
    x = jnp.asarray(rng.normal(size=(5, 4)), jnp.float32)
    z = normalizer.normalize(state, x, clip=10.0)
    np.testing.assert_allclose(z, (x - kept.mean(0)) / kept.std(0), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(normalizer.normalize(state, x + 1e6, clip=5.0), 5.0)
    fresh = normalizer.normalizer_init(4)
    np.testing.assert_allclose(normalizer.normalize(fresh, x, clip=10.0), x)  # identity before any data


# ---------------------------------------------------------------- SAC


BANDIT = sac.SACConfig(
    actor_hidden=(32, 32),
    critic_hidden=(32, 32),
    actor_lr=3e-3,
    critic_lr=3e-3,
    alpha_lr=1e-2,
    init_alpha=0.3,
    batch_size=128,
)


def _bandit_batch(key, n):
    """One-step bandit: constant obs, uniform actions, reward -(a - 0.5)^2, always terminal."""
    a = jax.random.uniform(key, (n, 1), minval=-1.0, maxval=1.0)
    obs = jnp.zeros((n, 1))
    return replay.Transition(obs, a, -((a[:, 0] - 0.5) ** 2), obs, jnp.ones(n))


def test_sac_solves_a_one_step_bandit():
    cfg = BANDIT
    k_init, k_data, k_train = jax.random.split(jax.random.PRNGKey(0), 3)
    ts = sac_init(k_init, 1, 1, cfg)
    buf = replay.insert(replay.replay_init(jax.tree.map(lambda x: x[0], _bandit_batch(k_data, 1)), 4096),
                        _bandit_batch(k_data, 4096))

    def step(ts, key):
        k_sample, k_update = jax.random.split(key)
        return sac.sac_update(ts, replay.sample(buf, k_sample, cfg.batch_size), k_update, cfg)

    ts, metrics = jax.jit(lambda ts, k: jax.lax.scan(step, ts, jax.random.split(k, 400)))(ts, k_train)

    grid = jnp.linspace(-0.9, 0.9, 19)[:, None]
    q = critic_apply(ts.critic, jnp.zeros((19, 1)), grid, cfg.activation)
    assert float(jnp.max(jnp.abs(q - (-((grid[:, 0] - 0.5) ** 2))))) < 0.05  # both critics learn Q = r
    assert abs(float(sac.greedy_action(ts, jnp.zeros(1), cfg)[0]) - 0.5) < 0.05
    alpha, entropy = np.asarray(metrics["alpha"]), np.asarray(metrics["entropy"])
    assert alpha[-1] < 0.2 * cfg.init_alpha and np.all(np.diff(alpha[:100]) < 0)
    assert abs(entropy[-50:].mean() - sac.target_entropy(ts, cfg)) < 0.4  # entropy -> -action_dim
    assert int(ts.step) == 400


def test_critic_target_terminated_is_reward_truncated_bootstraps():
    cfg = sac.SACConfig(actor_hidden=(16,), critic_hidden=(16,), gamma=0.9)
    ts = sac_init(jax.random.PRNGKey(0), 3, 2, cfg)
    obs = jax.random.normal(jax.random.PRNGKey(1), (6, 3))
    batch = replay.Transition(obs, jnp.zeros((6, 2)), jnp.arange(6.0), obs[::-1], jnp.zeros(6))
    key, alpha = jax.random.PRNGKey(2), jnp.float32(0.3)

    done = critic_target(ts.actor, ts.target_critic, alpha, batch._replace(terminated=jnp.ones(6)), key, cfg)
    np.testing.assert_array_equal(done, batch.reward)

    truncated = critic_target(ts.actor, ts.target_critic, alpha, batch, key, cfg)  # terminated = 0
    mean, log_std = actor_apply(ts.actor, batch.next_obs, cfg.activation)
    a, log_prob = sample_tanh_gaussian(key, mean, log_std)
    q_next = critic_apply(ts.target_critic, batch.next_obs, a, cfg.activation).min(0)
    np.testing.assert_allclose(truncated, batch.reward + 0.9 * (q_next - 0.3 * log_prob), rtol=1e-5, atol=1e-6)
    assert not np.allclose(truncated, batch.reward)


# ---------------------------------------------------------------- export / inference


@jax.jit
def _random_policy_state(key):
    """A default-sized actor with full-scale random heads and biases, and a fitted normaliser."""
    k_init, k_bias, k_head, k_data = jax.random.split(key, 4)
    ts = sac_init(k_init, 10, 2, sac.SACConfig())
    actor = jax.tree.map(lambda x: x + 0.1 * jax.random.normal(k_bias, x.shape) if x.ndim == 1 else x, ts.actor)
    actor["mean"]["w"] = jax.random.normal(k_head, actor["mean"]["w"].shape) / 8.0
    data = 0.05 * jax.random.normal(k_data, (512, 10)) + jnp.linspace(-1, 1, 10)
    return ts._replace(actor=actor, normalizer=normalizer.update(ts.normalizer, data))


def test_exported_policy_matches_jax(tmp_path):
    ts, cfg = _random_policy_state(jax.random.PRNGKey(3)), sac.SACConfig()
    low, high = jnp.array([-0.5, -2.0]), jnp.array([0.5, 1.0])
    path = tmp_path / "actor.npz"
    actor_policy(ts.actor, ts.normalizer, cfg.activation, cfg.obs_clip, low, high).save(str(path))
    policy = Policy.load(str(path))
    assert (policy.obs_dim, policy.action_dim) == (10, 2)

    obs = 0.1 * jax.random.normal(jax.random.PRNGKey(6), (256, 10)) + jnp.linspace(-1, 1, 10)
    with jax.default_matmul_precision("highest"):
        unit = jax.jit(sac.greedy_action)(ts, obs, cfg)
    expected = np.asarray(low + (unit + 1.0) * 0.5 * (high - low))
    assert np.std(expected, 0).min() > 0.05  # the comparison is not between saturated constants
    np.testing.assert_allclose(policy(np.asarray(obs)), expected, atol=1e-5)
    np.testing.assert_allclose(policy(np.asarray(obs[0])), expected[0], atol=1e-5)
    with pytest.raises(ValueError, match="expected"):
        policy(np.zeros(9))


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"b2": None}, r"missing key\(s\) \['b2'\]"),
        ({"obs_std": None}, "missing key.*obs_std"),
        ({"format_version": np.asarray(FORMAT_VERSION + 1)}, "format_version"),
        ({"w1": np.zeros((128, 65), np.float32)}, "'w1' has shape"),
        ({"obs_mean": np.zeros(9, np.float32)}, "'obs_mean' has shape"),
        ({"layer_sizes": np.asarray([10, 128, 128, 64, 64, 3])}, "'w4' has shape"),
        ({"w9": np.zeros((2, 2), np.float32)}, "unexpected key.*w9"),
        ({"activation": np.asarray("swish9")}, "activation"),
        ({"obs_std": np.zeros(10, np.float32)}, "obs_std' must be > 0"),
    ],
)
def test_malformed_policy_files_are_rejected(tmp_path, changes, message):
    ts, cfg = _random_policy_state(jax.random.PRNGKey(3)), sac.SACConfig()
    good = actor_policy(ts.actor, ts.normalizer, cfg.activation, cfg.obs_clip)
    good.save(str(tmp_path / "good.npz"))
    arrays = dict(good.arrays)
    for key, value in changes.items():
        arrays.pop(key) if value is None else arrays.__setitem__(key, value)
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(ValueError, match=message):
        Policy.load(str(path))


def test_unreadable_or_pickled_policy_files_are_rejected(tmp_path):
    text = tmp_path / "text.npz"
    text.write_text("not a zip")
    with pytest.raises(ValueError, match="not a readable policy"):
        Policy.load(str(text))
    single = tmp_path / "single.npy"
    np.save(single, np.zeros(3))
    with pytest.raises(ValueError, match="single array"):
        Policy.load(str(single))
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, format_version=np.asarray([{"v": 1}], dtype=object))
    with pytest.raises(ValueError, match="not a readable policy"):
        Policy.load(str(pickled))


def test_sac_update_jits_with_config_argument_and_moves_targets_by_tau():
    cfg = sac.SACConfig(actor_hidden=(16,), critic_hidden=(16,), tau=0.25)
    ts = sac_init(jax.random.PRNGKey(0), 3, 2, cfg)
    obs = jax.random.normal(jax.random.PRNGKey(1), (32, 3))
    batch = replay.Transition(obs, jnp.zeros((32, 2)), jnp.ones(32), obs, jnp.zeros(32))
    new, metrics = jax.jit(sac.sac_update)(ts, batch, jax.random.PRNGKey(2), cfg)
    assert all(bool(jnp.isfinite(v)) for v in metrics.values())
    leaves = map(jax.tree.leaves, (new.target_critic, ts.target_critic, new.critic))
    for target, old_target, online in zip(*leaves):
        np.testing.assert_allclose(target, 0.75 * old_target + 0.25 * online, rtol=1e-5, atol=1e-7)
    assert int(new.step) == 1 and int(new.actor_opt.count) == 1
