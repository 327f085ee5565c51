"""The data-parallel checks, run in a child process with 4 CPU devices (tests/test_sharding.py sets XLA_FLAGS).

Each check runs the same computation placed over the 4-device mesh (`nest_mjx.sharding.place`) and on one device,
and prints, as one JSON line, the largest difference relative to the largest magnitude, per check:
- one SAC update on one global batch of 64 transitions (split 16 a device): `gradients` (Adam's moments after the
  step, the gradients averaged over the global batch), `losses` (its metrics) and `weights` (the networks after it, against their largest weight);
- `epochs`: two epochs of the SAC loop on the toy point mass (8 envs, the replay's 1024 rows split), from one seed;
- `trials`: `run_trials` of the locked deck on 4 short trials, one a device, against `data_parallel=False`.
It also says how the sharded inputs were laid out (rows per device), so a check cannot pass on a replicated copy.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the toy env of test_sac_train

from agents.sac.replay import Transition  # noqa: E402
from agents.sac.learner import SACConfig, sac_init, sac_update  # noqa: E402
from agents.sac.train import SACTrainConfig, make_train  # noqa: E402
from nest_mjx.evaluation.trials import run_trials  # noqa: E402
from nest_mjx.sharding import data_mesh, place  # noqa: E402
from test_sac_train import PointMass  # noqa: E402


def relative_difference(a, b, per_leaf: bool = True) -> float:
    """The largest of max |a - b| / max |b| over every float leaf (`per_leaf`), or over all of them at once."""
    pairs = [(np.asarray(x, np.float64), np.asarray(y, np.float64)) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b))]
    pairs = [(x.ravel(), y.ravel()) for x, y in pairs if x.dtype.kind == "f" and x.size]
    if not per_leaf:
        pairs = [(np.concatenate([x for x, _ in pairs]), np.concatenate([y for _, y in pairs]))]
    return max(float(np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-30)) for x, y in pairs)


def rows_per_device(x: jax.Array) -> list[int]:
    return [shard.data.shape[0] for shard in x.addressable_shards]


def main() -> None:
    mesh = data_mesh()
    key = jax.random.PRNGKey(0)
    out: dict[str, object] = {"devices": int(mesh.devices.size)}

    config = SACConfig(batch_size=64)
    k_init, k_batch, k_update = jax.random.split(key, 3)
    state = sac_init(k_init, 3, 1, config)
    shapes = Transition(obs=(64, 3), action=(64, 1), reward=(64,), next_obs=(64, 3), terminated=(64,))
    batch = Transition(*(jax.random.normal(jax.random.fold_in(k_batch, i), s) for i, s in enumerate(shapes)))
    batch = batch._replace(terminated=(batch.terminated > 1.0).astype(jnp.float32), action=jnp.tanh(batch.action))
    update = jax.jit(sac_update, static_argnums=3)
    single = update(state, batch, k_update, config)
    split_batch = place(batch, mesh, (64,))
    sharded = update(place(state, mesh, ()), split_batch, k_update, config)
    (new_single, metrics_single), (new_sharded, metrics_sharded) = single, sharded
    moments = lambda ts: (ts.actor_opt.mu, ts.actor_opt.nu, ts.critic_opt.mu, ts.critic_opt.nu)  # noqa: E731
    out["gradients"] = relative_difference(moments(new_sharded), moments(new_single))
    out["losses"] = relative_difference(metrics_sharded, metrics_single)
    networks = lambda ts: (ts.actor, ts.critic)  # noqa: E731
    out["weights"] = relative_difference(networks(new_sharded), networks(new_single), per_leaf=False)
    out["batch_rows_per_device"] = rows_per_device(split_batch.obs)

    loop = SACTrainConfig(num_envs=8, total_env_steps=320, warmup_steps=64, updates_per_step=2, buffer_capacity=1023,
                          steps_per_epoch=20, sac=SACConfig(batch_size=32))
    init_fn, epoch_fn = make_train(PointMass(8), loop)
    runs = []
    for placed in (False, True):
        ls = init_fn(key)
        ls = place(ls, mesh, (8, 1024)) if placed else ls
        if placed:
            out["replay_rows_per_device"] = rows_per_device(ls.buffer.data.obs)
            out["env_rows_per_device"] = rows_per_device(ls.env_state.obs)
        for _ in range(2):
            ls, metrics = epoch_fn(ls)
        runs.append((ls.train_state, int(metrics["updates"])))
    out["epochs"] = relative_difference(runs[1][0], runs[0][0])
    out["updates"] = [runs[0][1], runs[1][1]]

    winds, directions, seeds = np.array([2.0, 4.0, 6.0, 4.0]), np.array([0.0, 45.0, 90.0, 135.0]), np.arange(4)
    tables = [run_trials("locked", winds, directions, seeds, warmup_s=0.2, scored_s=0.4, data_parallel=parallel)
              for parallel in (False, True)]
    out["trials"] = relative_difference({k: v for k, v in tables[1].items() if k != "nonfinite"},
                                        {k: v for k, v in tables[0].items() if k != "nonfinite"})
    out["trials_nest_tilt_deg"] = [float(x) for x in tables[1]["mean_nest_tilt_deg"]]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
