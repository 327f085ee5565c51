"""agents/inference.py runs a policy in a Python where importing jax fails."""

import subprocess
import sys
import textwrap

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
