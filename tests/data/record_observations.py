"""Record the real stabiliser observations that tests/test_inference_numpy_only.py feeds both policies.

`python tests/data/record_observations.py` (CPU, about a minute) runs the training env
with the shipped policy (weights/stabiliser.npz) acting, 4 envs in each of the calm,
moderate and rough bands for 3 s, and keeps every 10th control step's observation
(the first, from reset, included): 3 x 4 x 16 = 192 observations of the simulated
sensors as the policy meets them, written to stabiliser_observations.npz beside this
file. The parity test reads the file, so it compiles no simulator; rerun this when the
observation changes meaning.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
STEPS, EVERY, ENVS = 150, 10, 4


def main() -> int:
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    sys.path.insert(0, str(ROOT))
    import jax
    import jax.numpy as jnp
    import numpy as np

    from agents.inference import Policy
    from agents.jax_policy import apply_policy, policy_params
    from nest_mjx.envs.stabiliser import make_training_env

    params, activation = policy_params(Policy.load(str(ROOT / "weights" / "stabiliser.npz")))
    recorded = {}
    for i, sea in enumerate(("calm", "moderate", "rough")):
        env = make_training_env(sea, 500)

        @jax.jit
        def rollout(key):
            state = env.reset(jax.random.split(key, ENVS))

            def body(s, _):
                s = env.step(s, jnp.clip(apply_policy(params, s.obs, activation), -1.0, 1.0))
                return s, s.obs

            _, obs = jax.lax.scan(body, state, None, length=STEPS)
            return jnp.concatenate([state.obs[None], obs])[::EVERY]  # (16, ENVS, 10)

        recorded[sea] = np.asarray(rollout(jax.random.PRNGKey(100 + i)), np.float32).reshape(-1, 10)
    obs = np.concatenate(list(recorded.values()))
    assert np.all(np.isfinite(obs))
    seas = np.repeat(list(recorded), [len(v) for v in recorded.values()])
    np.savez(HERE / "stabiliser_observations.npz", obs=obs, seas=seas)
    print(f"wrote {len(obs)} observations to {HERE / 'stabiliser_observations.npz'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
