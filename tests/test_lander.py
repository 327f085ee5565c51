"""The learned lander: masked modalities, numpy/JAX parity of the exported file, GAE, and real learning on the CPU.

The network tests need no env. The learning test trains PPO (with its teacher term held at weight 1, as train.py does
below 256 envs) on `nest_landing` at CPU size and
asks that the greedy policy's distance to the pad after `HORIZON` decisions, from the same fixed starts, falls by at
least 30 % against the untrained policy. CPU-sized, and honest about it: the stabiliser is `locked` (the cheapest to
compile), no warm-up, and the start box is tests/test_landing_env.py's `SHORT` (1-1.5 m out, 4.5-5 m up); every other
number of the task is v1's. It runs bench/lander_teacher.py in a child process.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.core import normalizer
from agents.core.checkpoint import load_checkpoint, save_checkpoint
from agents.export import lander_policy
from agents.jax_policy import JaxLander
from agents.lander_inference import MEMORY_KINDS, MODALITIES, LanderPolicy, LanderSpec, remembered
from agents.ppo.fusion import FusionConfig, fusion_init, heads, latent
from agents.ppo.loss import PPOConfig, gae
from agents.ppo.train import PPOTrainConfig, make_train, next_memory
from nest_mjx.control.landers import ACTIONS
from nest_mjx.envs.autoreset import LandingAutoReset
from nest_mjx.envs.landing import NestLandingEnv
from nest_mjx.uav.task import LandingTask

ROOT = Path(__file__).resolve().parent.parent
SHORT = dataclasses.replace(LandingTask(), start_distance=(1.0, 1.5), start_height=(4.5, 5.0))
EPOCHS = 24  # of 8 envs x 16 decisions (bench/lander_teacher.py); its greedy check flies 4 s
#: the network tests' landers: each memory (train.py --memory latent | frames)
CONFIGS = {kind: FusionConfig(spec=LanderSpec(memory=MEMORY_KINDS.index(kind))) for kind in ("latent", "frames")}


def _observations(rng: np.random.Generator, batch: int) -> dict[str, np.ndarray]:
    spec = LanderSpec()
    return {
        "rgb": rng.random((batch, *spec.rgb_shape), np.float32),
        "thermal": rng.random((batch, *spec.thermal_shape), np.float32),
        "lidar": 30.0 * rng.random((batch, *spec.lidar_shape), np.float32),
        "mask": (rng.random((batch, 3)) > 0.3).astype(np.float32),
        "nav": rng.normal(size=(batch, spec.nav_dim)).astype(np.float32),
    }


@functools.cache
def _export(kind: str) -> tuple[dict, LanderPolicy, normalizer.NormalizerState]:
    """Fresh parameters of the lander with memory `kind`, a non-trivial navigation normaliser, and their export."""
    config = CONFIGS[kind]
    params = fusion_init(jax.random.PRNGKey(3), len(ACTIONS), config)
    encoder = params["encoder"]
    # Untrained heads are scaled down: scale the policy's last layer up so that the logits differ visibly.
    encoder["policy_w2"] = encoder["policy_w2"] * 100.0
    # A fresh lander's memory starts unread (agents.ppo.fusion): give it weights, as if trained.
    read = ["embed_memory_w"] if kind == "latent" else [f"embed_{name}_w" for name in MODALITIES]
    for i, name in enumerate(read):
        rows = encoder[name].shape[0] // (1 if kind == "latent" else 2)
        assert not np.any(encoder[name][-rows:])
        noise = jax.random.normal(jax.random.PRNGKey(5 + i), (rows, 32)) * (3.0 / rows) ** 0.5
        encoder[name] = encoder[name].at[-rows:].set(noise)
    nav = normalizer.update(normalizer.normalizer_init(13), jax.random.normal(jax.random.PRNGKey(4), (64, 13)) * 3 + 1)
    return params, lander_policy(params, nav, config), nav


@pytest.fixture(scope="module", params=list(CONFIGS))
def exported(request) -> tuple[dict, LanderPolicy, normalizer.NormalizerState]:
    """Each memory's lander (`_export`)."""
    return _export(request.param)


def test_a_dropped_modality_changes_nothing_and_a_delivered_one_does(exported) -> None:
    _, policy, _ = exported
    rng = np.random.default_rng(0)
    obs = _observations(rng, 6)
    base = policy.logits(obs)
    for i, name in enumerate(MODALITIES):
        masked = dict(obs, mask=obs["mask"].copy())
        masked["mask"][:, i] = 0.0
        before = policy.logits(masked)
        changed = dict(masked, **{name: rng.random(obs[name].shape, np.float32) * 50.0})
        np.testing.assert_array_equal(policy.logits(changed), before)  # masked out of attention and pooling: exact
        delivered = dict(obs, mask=np.ones_like(obs["mask"]), **{name: changed[name]})
        assert np.abs(policy.logits(delivered) - policy.logits(dict(obs, mask=np.ones_like(obs["mask"])))).max() > 1e-3
    assert np.isfinite(base).all()
    everything_dropped = dict(obs, mask=np.zeros_like(obs["mask"]))
    assert np.isfinite(policy.logits(everything_dropped)).all()  # the navigation token alone


def test_the_numpy_lander_matches_jax_and_survives_its_file(exported, tmp_path) -> None:
    """Three decisions in a row, each one's memory the one the previous decision left: numpy's logits within 1e-4 of
    the trainer's and its actions the mission's JAX lander's."""
    params, policy, nav = exported
    rng = np.random.default_rng(1)
    jax_lander = JaxLander(policy)
    act = jax.jit(jax_lander.act)
    memory, jax_memory = policy.initial_memory((5,)), jax_lander.init(5)
    trained_memory = jnp.zeros((5, policy.memory_size))
    config = FusionConfig(spec=policy.spec)
    for _ in range(3):
        obs = _observations(rng, 5)
        z = latent(params, obs, trained_memory, nav.mean, normalizer.std(nav), config)
        logits, _, _ = heads(params, z, jnp.zeros((5, 11)))
        numpy_logits, memory = policy.step(obs, memory)
        assert np.abs(numpy_logits - np.asarray(logits)).max() < 1e-4
        ids, jax_memory = act(obs, jax_memory)
        assert np.array_equal(np.asarray(ids), np.argmax(numpy_logits, axis=-1))
        np.testing.assert_allclose(np.asarray(jax_memory), memory, atol=1e-5)
        trained_memory = remembered(obs, z, policy.spec, jnp)
    assert np.abs(memory).max() > 0.1  # the latent or the frames, carried
    path = str(tmp_path / "lander.npz")
    policy.save(path)
    np.testing.assert_array_equal(LanderPolicy.load(path).logits(obs, memory), policy.logits(obs, memory))


def test_the_memory_token_is_read_and_a_version_1_file_is_memoryless(tmp_path) -> None:
    """The previous latent changes the decision (it is a token, not ignored); a file of format 1, written before the
    memory, loads as a lander with no memory whose logits are its own forward pass's."""
    _, policy, _ = _export("latent")
    obs = _observations(np.random.default_rng(2), 4)
    _, memory = policy.step(obs, policy.initial_memory((4,)))
    assert np.abs(policy.logits(obs, memory) - policy.logits(obs)).max() > 1e-3
    with pytest.raises(ValueError, match="memory has shape"):
        policy.step(obs, memory[:, :-1])
    old = {k: v for k, v in policy.arrays().items() if k not in ("memory", "embed_memory_w", "embed_memory_b")}
    old |= {"format_version": np.asarray(1), "modality": old["modality"][:-1]}
    np.savez(tmp_path / "v1.npz", **old)
    v1 = LanderPolicy.load(str(tmp_path / "v1.npz"))
    assert v1.spec.memory == 0 and v1.memory_size == 0 and v1.initial_memory((4,)).shape == (4, 0)
    logits, kept = v1.step(obs, v1.initial_memory((4,)))
    assert kept.shape == (4, 0) and np.isfinite(logits).all()
    assert np.abs(logits - policy.logits(obs)).max() > 1e-3  # the memory token's absence changes the forward pass


def test_the_frames_memory_reads_the_change_since_the_previous_frame() -> None:
    """The same frame twice is no change: the second decision is the first's, bit for bit; a frame that differs from
    the remembered one changes the decision; a dropped modality's remembered frame changes nothing."""
    _, policy, _ = _export("frames")
    rng = np.random.default_rng(3)
    first, second = _observations(rng, 4), _observations(rng, 4)
    start = policy.initial_memory((4,))
    logits_first, after_first = policy.step(first, start)
    np.testing.assert_array_equal(policy.step(first, after_first)[0], logits_first)
    assert np.abs(policy.step(second, after_first)[0] - policy.step(second, start)[0]).max() > 1e-3
    dropped = dict(second, mask=np.array([[1.0, 0.0, 1.0]] * 4, np.float32))  # thermal out
    _, after_other = policy.step(dict(first, thermal=rng.random(first["thermal"].shape, np.float32)), start)
    np.testing.assert_array_equal(policy.step(dropped, after_other)[0], policy.step(dropped, after_first)[0])


@pytest.mark.parametrize("damage", ["kind", "missing", "nonfinite", "shape", "truncated"])
def test_a_bad_lander_file_is_refused_in_one_line(exported, tmp_path, damage: str) -> None:
    _, policy, _ = exported
    arrays = policy.arrays()
    if damage == "kind":
        arrays["kind"] = np.asarray("stabiliser")
    elif damage == "missing":
        del arrays["l1_wo"]
    elif damage == "nonfinite":
        arrays["l0_w1"] = arrays["l0_w1"].copy()
        arrays["l0_w1"][0, 0] = np.nan
    elif damage == "shape":
        arrays["pos_rgb"] = arrays["pos_rgb"][:-1]
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(ValueError) as err:
        LanderPolicy.load(str(path))
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_gae_is_the_discounted_sum_of_td_errors_within_episodes() -> None:
    rng = np.random.default_rng(2)
    steps, envs, gamma, lam = 7, 3, 0.9, 0.8
    reward, value = rng.normal(size=(steps, envs)), rng.normal(size=(steps, envs))
    done = (rng.random((steps, envs)) < 0.3).astype(np.float64)
    last = rng.normal(size=envs)
    advantage, target = gae(jnp.asarray(reward), jnp.asarray(value), jnp.asarray(done), jnp.asarray(last), gamma, lam)
    following = np.concatenate([value[1:], last[None]])
    delta = reward + gamma * following * (1 - done) - value
    expected = np.zeros((steps, envs))
    for t in range(steps):
        weight = np.ones(envs)
        for k in range(t, steps):
            expected[t] += weight * delta[k]
            weight = weight * gamma * lam * (1 - done[k])
    np.testing.assert_allclose(np.asarray(advantage), expected, atol=1e-5)
    np.testing.assert_allclose(np.asarray(target), expected + value, atol=1e-5)


@pytest.mark.slow
def test_a_short_cpu_training_brings_the_lander_closer_to_the_pad(tmp_path) -> None:
    """bench/lander_teacher.py at train.py's CPU-sized setting (the teacher's weight held at 1), in a child process.

    Default XLA flags: this training is sensitive to float rounding at its size; measured here, 58 % closer twice
    with them, 26 % (24 epochs) and 15 % (40 epochs) under XLA's cheap-compile flags (BENCHMARKS.md)."""
    out = tmp_path / "teacher.json"
    env = os.environ | {"JAX_PLATFORMS": "cpu"}
    proc = subprocess.run([sys.executable, "bench/lander_teacher.py", "--floors", "1", "--epochs", str(EPOCHS),
                           "--json", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=1200, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (row,) = json.loads(out.read_text())["rows"]
    assert row["teacher_loss"] < 2.2  # from ln 14 = 2.64, uniform over the actions
    assert row["trained_m"] <= 0.7 * row["untrained_m"], row  # measured: 4.99 m -> 3.02 m (from the training's starts)


def test_a_lander_loop_state_round_trips_its_checkpoint_bit_for_bit(tmp_path) -> None:
    """Every leaf of the PPO loop state (the env's batched state among them: a resumed run continues from the very
    episodes it left), from random values of the real shapes; the epoch is a pure function of it."""
    base = NestLandingEnv(sea="calm", stabiliser="locked", task=SHORT, warmup_s=0.0, suite="degraded")
    config = PPOTrainConfig(num_envs=2, rollout_steps=2, total_env_steps=8,
                            ppo=PPOConfig(minibatches=1, fusion=CONFIGS["latent"]))
    init_fn, _ = make_train(LandingAutoReset(base), config)
    template = jax.eval_shape(init_fn, jax.random.PRNGKey(0))
    assert template.memory.shape == (2, 32)  # the lander's memory rides in the checkpoint
    rng = np.random.default_rng(5)
    state = jax.tree.map(lambda s: jnp.asarray((rng.normal(size=s.shape) * 3).astype(s.dtype)), template)
    path = str(tmp_path / "checkpoint.npz")
    save_checkpoint(path, state, {"rows": [1]})
    resumed, extra = load_checkpoint(path, template)
    assert extra == {"rows": [1]} and len(jax.tree.leaves(state)) > 100
    for a, b in zip(jax.tree.leaves(state), jax.tree.leaves(resumed)):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_the_memory_carried_to_the_next_decision_is_the_latent_or_the_frames_forgotten_at_a_restart() -> None:
    z, done = jnp.arange(6.0).reshape(2, 3) + 1.0, jnp.array([0.0, 1.0])
    obs = _observations(np.random.default_rng(4), 2)
    latent_memory = np.asarray(next_memory(obs, z, done, LanderSpec(memory=1)))
    np.testing.assert_array_equal(latent_memory, [[1.0, 2.0, 3.0], [0, 0, 0]])
    assert next_memory(obs, z, done, LanderSpec(memory=0)).shape == (2, 0)  # a memoryless lander carries nothing
    frames = np.asarray(next_memory(obs, z, done, LanderSpec(memory=2)))
    spec = LanderSpec()
    expected = np.concatenate([obs["rgb"][0].ravel(), obs["thermal"][0].ravel(),
                               spec.lidar_scale * obs["lidar"][0].ravel(), [1.0]])
    np.testing.assert_allclose(frames[0], expected, rtol=1e-6)
    assert frames.shape == (2, 64 * 64 * 3 + 32 * 32 + 16 * 64 + 1) and not np.any(frames[1])
