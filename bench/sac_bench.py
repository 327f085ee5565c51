"""Where SAC training time goes: one batched env step vs one SAC update, on whatever device JAX sees.

    python bench/sac_bench.py [--envs 256 1024 2048 4096] [--batches 256 512 1024 2048] [--json FILE]

Times a `lax.scan` of `--steps` batched steps of the training env (`make_training_env`,
rough band, fresh-sea auto-reset included) at each env count, and a scan of `--steps`
SAC updates (sample from a filled replay buffer + twin-critic/actor/alpha step) at each
SAC batch size; best of three, compile excluded. train.py sizes its update-to-data
ratio from these figures.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp

from agents.sac.replay import Transition, insert, replay_init, sample
from agents.sac.learner import SACConfig, sac_init, sac_update
from nest_mjx.envs.stabiliser import make_training_env
from timing import timed  # bench/timing.py: the scripts run as python bench/<name>.py


def env_step_seconds(num_envs: int, steps: int) -> dict:
    """Seconds per batched env step of `num_envs` training envs."""
    env = make_training_env("rough", 500)
    state = jax.jit(env.reset)(jax.random.split(jax.random.PRNGKey(0), num_envs))
    action = jnp.zeros((num_envs, env.action_size))
    rollout = jax.jit(lambda s: jax.lax.scan(lambda s, _: (env.step(s, action), None), s, None, length=steps)[0].obs)
    compile_s, run_s = timed(rollout, state)
    return {"envs": num_envs, "ms_per_step": 1e3 * run_s / steps, "transitions_per_s": num_envs * steps / run_s,
            "compile_s": compile_s}


def update_seconds(batch_size: int, steps: int, obs_dim: int = 10, action_dim: int = 2) -> dict:
    """Seconds per SAC update at one batch size, sampling from a filled buffer."""
    config = SACConfig(batch_size=batch_size)
    example = Transition(obs=jnp.zeros(obs_dim), action=jnp.zeros(action_dim), reward=jnp.zeros(()),
                         next_obs=jnp.zeros(obs_dim), terminated=jnp.zeros(()))
    rows = 100_000
    key = jax.random.PRNGKey(0)
    fill = jax.tree.map(lambda x: jax.random.normal(key, (rows,) + x.shape), example)
    buffer = insert(replay_init(example, rows), fill)
    train_state = sac_init(key, obs_dim, action_dim, config)

    @jax.jit
    def updates(train_state):
        def body(ts, k):
            k_sample, k_update = jax.random.split(k)
            return sac_update(ts, sample(buffer, k_sample, batch_size), k_update, config)[0], None

        final = jax.lax.scan(body, train_state, jax.random.split(key, steps))[0]
        return final.actor, final.critic  # the learned weights, so no update is dead code

    compile_s, run_s = timed(updates, train_state)
    return {"batch": batch_size, "ms_per_update": 1e3 * run_s / steps, "compile_s": compile_s}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, nargs="+", default=[256, 1024, 2048, 4096])
    parser.add_argument("--batches", type=int, nargs="+", default=[256, 512, 1024, 2048])
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    print(f"device: {jax.devices()[0].device_kind}")
    results = {"device": jax.devices()[0].device_kind, "env": [], "update": []}
    for n in args.envs:
        row = env_step_seconds(n, args.steps)
        results["env"].append(row)
        print(f"env  {n:6d} envs  {row['ms_per_step']:8.3f} ms/step  {row['transitions_per_s']:12.0f} transitions/s  "
              f"compile {row['compile_s']:.1f} s")
    for b in args.batches:
        row = update_seconds(b, args.steps)
        results["update"].append(row)
        print(f"sac  batch {b:5d}  {row['ms_per_update']:8.3f} ms/update  compile {row['compile_s']:.1f} s")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
