"""Benchmark of `nest_landing`: decisions per second against batch size, split into physics, rendering and the rest.

    python bench/landing_bench.py [--batches 1 256 1024 4096 16384] [--decisions 10] [--stabiliser sac]
        [--suite degraded] [--sea rough] [--backends jax warp] [--json FILE]

Issue 13's measure of the coupled env (its target at 4096 envs: 40 000 decisions/s, rendering at most a third of
the step). The env is built as train.py builds the lander's: the shipped SAC stabiliser (weights/stabiliser.npz
through eval.py's `policy_stabiliser`), train.py's render suite, rough seas; `--stabiliser pid_ff|locked|...`
swaps in a baseline. Each batch of `jax.jit(jax.vmap(...))` envs is reset once (its stabiliser warm-up untimed),
then K = `--decisions` decisions run in one `lax.scan` from that start, three ways:

  full       `env.step`: the action's twist, 5 control steps with the stabiliser, one render, info and reward;
  physics    the same decisions' twist and `_control` alone;
  rendering  `_sense` alone, K times on the start's sim state (through `lax.optimization_barrier` each time:
             else XLA hoists the render's pose-only work out of the scan, 4-6 x too fast on the CPU);
  rest       full - physics - rendering (info, reward, the scan; timing noise can make it slightly negative).

Actions: uniform random ids per env and decision (a fixed key), as an untrained lander explores; the lander's
network and `LandingAutoReset`'s restarts are not timed. An episode that ends inside the K decisions is stepped
on (brax steps a done state like any other), at the same cost. Compile time is reported apart; runs are best of 3.
Default batches: 1-16 on a CPU, 1-16384 on an accelerator; a batch that runs out of memory is reported as such.
`--backends` runs the rows under each of MJX's implementations (`SimConfig.backend`, default auto), side by side.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
from timing import timed  # bench/timing.py: the scripts run as python bench/<name>.py

from agents.inference import Policy
from nest_mjx.control.landers import twist_command
from nest_mjx.envs.landing import LandingState, NestLandingEnv
from nest_mjx.rendering import RENDER_SUITES
from nest_mjx.rotations import rpy_from_quat
from nest_mjx.sim.config import BACKEND_CHOICES, SimConfig
from nest_mjx.uav.navigation import nav_estimate
from waves.sea_state import BANDS

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # eval.py and train.py (imported in main) sit at the root

CPU_BATCHES = (1, 4, 16)
ACCELERATOR_BATCHES = (1, 256, 1024, 4096, 16384)
STABILISERS = ("sac", "pid_ff", "pid", "feedforward", "locked")  # sac: the shipped policy; the rest: baselines
RESET_CHUNK = 1024  # envs per reset call: larger batches reuse its compile and its memory (the reset is untimed)
TARGET_BATCH, TARGET_RATE, TARGET_RENDER_SHARE = 4096, 40_000, 1 / 3  # issue 13


def scanned(fn: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
    """jit of K steps of `fn(carry, x)` vmapped over the batch, in one scan over xs of shape (K, batch, ...)."""
    return jax.jit(lambda carry, xs: jax.lax.scan(lambda c, x: (jax.vmap(fn)(c, x), None), carry, xs)[0])


@functools.cache
def batched_reset(env: NestLandingEnv) -> Callable[[jax.Array], Any]:
    """The env's `jax.jit(jax.vmap(reset))`, one per env, so that batches reuse its `RESET_CHUNK` compile."""
    return jax.jit(jax.vmap(env.reset))


def bench(env: NestLandingEnv, batch: int, decisions: int) -> dict:
    """Time K decisions of the full step, of the physics alone and of the rendering alone at one batch size."""
    k_reset, k_action, k_render = jax.random.split(jax.random.PRNGKey(0), 3)
    start = time.perf_counter()
    reset, starts = batched_reset(env), jax.random.split(k_reset, batch)
    chunks = [reset(starts[i : i + RESET_CHUNK]) for i in range(0, batch, RESET_CHUNK)]
    state = jax.block_until_ready(jax.tree.map(lambda *x: jnp.concatenate(x), *chunks))
    reset_s = time.perf_counter() - start
    actions = jax.random.randint(k_action, (decisions, batch), 0, env.action_size)

    def control(landing: LandingState, action: jax.Array) -> LandingState:
        """`env.step`'s physics: the action's twist on the UAV's estimated yaw, then `_control`."""
        payload = landing.sim.payload
        yaw = rpy_from_quat(nav_estimate(payload.uav.nav).quat)[2]
        sim = landing.sim._replace(payload=payload._replace(command=twist_command(action, yaw)))
        sim, memory, _ = env._control(sim, landing.memory, env.control_steps)
        return landing._replace(sim=sim, memory=memory)

    def sense(carry: tuple, key: jax.Array) -> tuple:
        """One `_sense` on the state as it came in, its outputs summed into a checksum (kept live)."""
        landing, total = jax.lax.optimization_barrier(carry)
        obs, pad_rays = env._sense(landing.sim, landing.degradation, key)
        total = total + sum(jnp.sum(x.astype(jnp.float32)) for x in jax.tree.leaves((obs, pad_rays)))
        return landing, total

    keys = jax.random.split(k_render, (decisions, batch))
    compile_s, full_s = timed(scanned(env.step), state, actions)
    physics_compile_s, physics_s = timed(scanned(control), state.pipeline_state, actions)
    render_compile_s, render_s = timed(scanned(sense), (state.pipeline_state, jnp.zeros(batch)), keys)
    rest_s = full_s - physics_s - render_s
    return {
        "batch": batch,
        "compile_s": round(compile_s, 3),
        "full_s": full_s,
        "step_ms": 1e3 * full_s / decisions,
        "decisions_per_s": batch * decisions / full_s,
        "physics_s": physics_s,
        "render_s": render_s,
        "rest_s": rest_s,
        "physics_share": physics_s / full_s,
        "render_share": render_s / full_s,
        "rest_share": rest_s / full_s,
        "physics_compile_s": round(physics_compile_s, 3),
        "render_compile_s": round(render_compile_s, 3),
        "reset_s": round(reset_s, 3),  # its compile and one run, untimed otherwise
    }


def out_of_memory(error: Exception) -> bool:
    """Whether a JAX runtime error is the device running out of memory."""
    text = str(error)
    return "RESOURCE_EXHAUSTED" in text or "out of memory" in text.lower()


def main() -> None:
    from eval import git_commit, policy_stabiliser  # the repo root (sys.path above)
    from train import LANDER_SUITE, SHIPPED_STABILISER

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+")
    parser.add_argument("--decisions", type=int, default=10, help="K decisions per timed run (default 10)")
    parser.add_argument("--stabiliser", default="sac", choices=STABILISERS)
    parser.add_argument("--suite", default=LANDER_SUITE, choices=sorted(RENDER_SUITES))
    parser.add_argument("--sea", default="rough", choices=sorted(BANDS))
    parser.add_argument("--backends", nargs="+", choices=BACKEND_CHOICES, default=["auto"])
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    device = jax.devices()[0]
    batches = args.batches or (CPU_BATCHES if device.platform == "cpu" else ACCELERATOR_BATCHES)
    stabiliser = policy_stabiliser(Policy.load(SHIPPED_STABILISER)) if args.stabiliser == "sac" else args.stabiliser
    envs = [NestLandingEnv(sea=args.sea, stabiliser=stabiliser, suite=args.suite, config=SimConfig(backend=backend))
            for backend in args.backends]
    commit, dirty = git_commit()
    commit_text = f"{(commit or 'unknown')[:7]}{' (dirty)' if dirty else ''}"
    print(
        f"device: {device.device_kind} ({device.platform}), stabiliser {args.stabiliser}, suite {args.suite}, "
        f"sea {args.sea}, {args.decisions} decisions a run, commit {commit_text}"
    )
    print(
        f"{'backend':>7} {'batch':>7} {'compile s':>10} {'step ms':>9} {'decisions/s':>12} {'physics':>8} "
        f"{'rendering':>10} {'rest':>6}"
    )
    record = {
        "device": device.device_kind,
        "platform": device.platform,
        "jax": jax.__version__,
        "commit": commit,
        "dirty": dirty,
        "stabiliser": args.stabiliser,
        "suite": args.suite,
        "sea": args.sea,
        "decisions": args.decisions,
        "actions": "uniform random ids per env and decision",
        "rows": [],
    }
    rows = record["rows"]
    for env in envs:
        backend = env.sim.backend
        for batch in batches:
            try:
                row = {"backend": backend} | bench(env, batch, args.decisions)
            except jax.errors.JaxRuntimeError as error:
                if not out_of_memory(error):
                    raise
                row = {"backend": backend, "batch": batch, "error": "out of memory"}
            rows.append(row)
            if "error" in row:
                print(f"{backend:>7} {batch:>7} out of memory")
            else:
                print(
                    f"{backend:>7} {batch:>7} {row['compile_s']:>10.1f} {row['step_ms']:>9.2f} "
                    f"{row['decisions_per_s']:>12.0f} {100 * row['physics_share']:>7.0f}% "
                    f"{100 * row['render_share']:>9.0f}% {100 * row['rest_share']:>5.0f}%"
                )
            if args.json:  # after every batch: a run cut short keeps the batches it finished
                args.json.parent.mkdir(parents=True, exist_ok=True)
                args.json.write_text(json.dumps(record, indent=2) + "\n")
        target = next((r for r in rows if r["backend"] == backend and r["batch"] == TARGET_BATCH and "error" not in r),
                      None)
        if target:
            met = target["decisions_per_s"] >= TARGET_RATE and target["render_share"] <= TARGET_RENDER_SHARE
            print(
                f"issue 13 target at {TARGET_BATCH} envs ({TARGET_RATE} decisions/s, rendering <= 1/3), {backend}: "
                f"{'met' if met else 'not met'}"
            )
    if args.json:
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
