"""agents/inference.py runs a policy (and a lander) in a Python where importing jax fails, and is the policy eval.py runs
in JAX."""

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

SCRIPT = textwrap.dedent(
    """
    import sys
    sys.modules["jax"] = None  # any `import jax` now raises ImportError
    sys.modules["jaxlib"] = None
    import numpy as np
    from agents.inference import Policy

    rng = np.random.default_rng(0)
    sizes = [10, 128, 128, 64, 64, 2]
    weights = [rng.normal(0, n_in ** -0.5, (n_in, n_out)) for n_in, n_out in zip(sizes[:-1], sizes[1:])]
    biases = [np.zeros(n) for n in sizes[1:]]
    Policy.from_parts(weights, biases, "relu", np.zeros(10), np.ones(10), 5.0, -0.2, 0.2).save(sys.argv[1])

    policy = Policy.load(sys.argv[1])
    obs = rng.normal(size=(32, 10))
    batch = policy(obs)
    assert batch.shape == (32, 2) and batch.dtype == np.float32
    assert np.all(np.abs(batch) <= 0.2)
    np.testing.assert_allclose(policy(obs[3]), batch[3], rtol=1e-6)

    base = (rng.normal(size=(2, 10)), -np.eye(2), np.eye(2, 10, 4) * 0.02)  # a residual on a linear base
    Policy.from_parts(weights, biases, "relu", np.zeros(10), np.ones(10), 5.0, -0.2, 0.2, base).save(sys.argv[1])
    residual = Policy.load(sys.argv[1])
    memory = residual.initial_memory((32,))
    for _ in range(3):
        command, memory = residual.step(obs, memory)
    assert command.shape == memory.shape == (32, 2) and np.all(np.abs(command) <= 1.0) and np.any(memory != 0.0)

    from agents.inference import load_lander
    from agents.lander_inference import LanderPolicy, LanderSpec, weight_shapes

    spec = LanderSpec(memory=1)
    weights = {k: rng.normal(0, 0.2, s) for k, s in weight_shapes(spec, 16, 32, 1, 14).items()}
    LanderPolicy.from_parts(spec, weights | {"nav_mean": np.zeros(13), "nav_std": np.ones(13)}).save(sys.argv[1][:-4] + "-lander.npz")
    lander = load_lander(sys.argv[1][:-4] + "-lander.npz")
    views = {"rgb": spec.rgb_shape, "thermal": spec.thermal_shape, "lidar": spec.lidar_shape}
    seen = {k: rng.random((4, *v)) for k, v in views.items()} | {"mask": np.ones((4, 3)), "nav": rng.normal(size=(4, 13))}
    actions = lander.act(seen)
    assert actions.shape == (4,) and np.all((0 <= actions) & (actions < 14))
    assert lander.act({k: v[1] for k, v in seen.items()}) == actions[1]
    memory = lander.initial_memory((4,))
    for _ in range(3):
        logits, memory = lander.step(seen, memory)
    assert logits.shape == (4, 14) and memory.shape == (4, 16) and np.all(np.isfinite(memory))
    assert not any(m.split(".")[0] in ("jax", "jaxlib") and sys.modules[m] for m in sys.modules)
    print("ok", batch[0])
    """
)


def test_inference_runs_without_jax(tmp_path):
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(tmp_path / "policy.npz")], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("ok")


# ---------------------------------------------------------------- the evaluated policy is the exported one

SHIPPED = ROOT / "weights" / "stabiliser.npz"
RECORDED = ROOT / "tests" / "data" / "stabiliser_observations.npz"  # tests/data/record_observations.py


def _observation_batch(policy) -> np.ndarray:
    """Real observations (recorded from the simulator with this policy acting in calm, moderate and rough seas),
    and draws around the policy's own normaliser at 1, 3 and 30 std (the last past the obs clip)."""
    with np.load(RECORDED) as f:
        recorded = f["obs"]
    assert recorded.shape == (192, 10) and np.all(np.isfinite(recorded))
    rng = np.random.default_rng(0)
    drawn = [policy.obs_mean + scale * policy.obs_std * rng.standard_normal((64, policy.obs_dim))
             for scale in (1.0, 3.0, 30.0)]
    return np.concatenate([recorded, *drawn, np.zeros((1, policy.obs_dim))]).astype(np.float32)


def test_the_jax_policy_eval_runs_matches_the_numpy_policy_on_the_shipped_weights():
    import jax
    import jax.numpy as jnp

    from agents.inference import Policy
    from agents.jax_policy import apply_policy, policy_params

    policy = Policy.load(str(SHIPPED))
    obs = _observation_batch(policy)
    params, activation = policy_params(policy)
    act = jax.jit(lambda p, o: apply_policy(p, o, activation))
    a_jax, a_numpy = np.asarray(act(params, jnp.asarray(obs))), policy(obs)
    assert a_jax.shape == a_numpy.shape == (len(obs), 2)
    assert np.abs(a_numpy).max() > 0.1  # the batch exercises the policy, not only its zero
    assert float(np.abs(a_jax - a_numpy).max()) <= 1e-5

    # Full float32 on every backend, not only on this CPU: each matmul asks for HIGHEST precision
    # (at the default, a GPU rounds matmul inputs to TF32 and the actions drift by ~1e-3).
    jaxpr = jax.make_jaxpr(lambda p, o: apply_policy(p, o, activation))(params, obs)
    dots = [e for e in jaxpr.jaxpr.eqns if e.primitive.name == "dot_general"]
    assert len(dots) == len(policy.weights)
    highest = jax.lax.Precision.HIGHEST
    assert all(e.params["precision"] in ((highest, highest), highest) for e in dots), [e.params for e in dots]


def test_the_shipped_weights_load_through_inference_with_the_papers_architecture():
    from agents.inference import Policy
    from agents.sac.learner import SACConfig

    policy = Policy.load(str(SHIPPED))
    config = SACConfig()
    assert [int(n) for n in policy.arrays["layer_sizes"]] == [10, *config.actor_hidden, 2] == [10, 128, 128, 64, 64, 2]
    assert [w.shape for w in policy.weights] == [(10, 128), (128, 128), (128, 64), (64, 64), (64, 2)]
    assert [b.shape for b in policy.biases] == [(128,), (128,), (64,), (64,), (2,)]
    assert policy.activation == config.activation
    np.testing.assert_array_equal(policy.action_low, [-1.0, -1.0])  # the env's action box: x 0.6 rad/s on the Nest
    np.testing.assert_array_equal(policy.action_high, [1.0, 1.0])
    assert np.all(np.isfinite(policy.obs_mean)) and np.all(policy.obs_std > 0.0)
    assert all(np.all(np.isfinite(w)) for w in policy.weights + policy.biases)

    obs = _observation_batch(policy)
    actions = policy(obs)
    assert actions.shape == (len(obs), 2) and actions.dtype == np.float32
    assert np.all(np.isfinite(actions)) and np.all(np.abs(actions) <= 1.0)
    # A trained stabiliser turns a tilted Nest back: the recorded observations with the Nest's measured roll
    # (observation 5) raised by 3 deg get a roll-rate command lower, by most of the command range, than with it
    # lowered by 3 deg (a constant or input-blind network, or one with the sign wrong, fails).
    up, down = obs[:192].copy(), obs[:192].copy()
    up[:, 4] += np.deg2rad(3.0)
    down[:, 4] -= np.deg2rad(3.0)
    assert float(np.mean(policy(up)[:, 0] - policy(down)[:, 0])) < -0.5


def test_a_residual_policy_steps_alike_in_numpy_and_jax(tmp_path):
    """A residual file (the shipped network on the tuned pid_ff's linear form) gives the same commands and base
    memory in `Policy.step` and `agents.jax_policy.policy_step` over a sequence of real observations; a file with
    part of a base is refused in one line."""
    import jax
    import jax.numpy as jnp
    import pytest

    from agents.inference import Policy
    from agents.jax_policy import policy_params, policy_step
    from nest_mjx.control.stabilisers import linear_form
    from nest_mjx.evaluation.trials import default_simulator

    shipped = Policy.load(str(SHIPPED))
    arrays = shipped.arrays | dict(zip(("base_obs_gain", "base_memory_gain", "base_integrator"),
                                       linear_form("pid_ff", default_simulator())))
    Policy(arrays).save(str(tmp_path / "residual.npz"))
    policy = Policy.load(str(tmp_path / "residual.npz"))
    obs = _observation_batch(policy)[:384].reshape(32, 12, 10)  # 12 steps of a batch of 32
    params, activation = policy_params(policy)
    step = jax.jit(lambda p, o, m: policy_step(p, o, m, activation))
    m_numpy = m_jax = policy.initial_memory((obs.shape[0],))
    for t in range(obs.shape[1]):
        c_numpy, m_numpy = policy.step(obs[:, t], m_numpy)
        c_jax, m_jax = step(params, jnp.asarray(obs[:, t]), jnp.asarray(m_jax))
        assert float(np.abs(np.asarray(c_jax) - c_numpy).max()) <= 1e-5
        np.testing.assert_allclose(np.asarray(m_jax), m_numpy, atol=1e-6)
    assert np.abs(c_numpy - policy(obs[:, -1])).max() > 0.05  # the base adds to the network's action
    broken = {k: v for k, v in arrays.items() if k != "base_integrator"}
    with pytest.raises(ValueError, match="base controller needs all"):
        Policy(broken)


SHIPPED_LANDER = ROOT / "weights" / "lander.npz"


def test_the_shipped_lander_acts_the_same_in_numpy_and_in_jax():
    """weights/lander.npz (the GPU-trained lander eval.py flies by default) loads, and the JAX lander eval.py runs picks
    numpy's action ids on observations of every kind: all modalities, each one dropped, none (navigation alone)."""
    import jax

    from agents.jax_policy import JaxLander
    from agents.lander_inference import LanderPolicy

    lander = LanderPolicy.load(str(SHIPPED_LANDER))
    spec, rng, batch = lander.spec, np.random.default_rng(5), 64
    masks = np.repeat(np.array([[1, 1, 1], [0, 1, 1], [1, 0, 1], [1, 1, 0], [0, 0, 0]], np.float32), 13, axis=0)[:batch]
    obs = {"rgb": rng.random((batch, *spec.rgb_shape), np.float32),
           "thermal": rng.random((batch, *spec.thermal_shape), np.float32),
           "lidar": 30.0 * rng.random((batch, *spec.lidar_shape), np.float32),
           "mask": masks, "nav": rng.normal(size=(batch, spec.nav_dim)).astype(np.float32)}
    logits = lander.logits(obs)
    assert np.all(np.isfinite(logits)) and len(np.unique(lander.act(obs))) > 1  # not one action for every input
    jax_lander = JaxLander(lander)
    ids, _ = jax.jit(jax_lander.act)(obs, jax_lander.init(batch))
    np.testing.assert_array_equal(np.asarray(ids), lander.act(obs))
