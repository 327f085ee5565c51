"""The reference landers on `nest_landing`, per sea state and stabiliser: outcomes, centre distance, mission time.

`scripted` (`control.landers.scripted_lander`) flies on the env's ground truth, the upper
reference; `sensor` (`control.landers.sensor_lander`) on the observation alone.

    python bench/landing_reference.py                                   # scripted, calm, pid_ff, 4 envs (CPU-sized)
    python bench/landing_reference.py --landers scripted sensor --seas calm moderate rough \
        --stabilisers locked pid_ff --envs 64 --json out.json

Every env runs until its outcome is decided (at most the task's 90 s time-out plus the
2 s settle check) on task v1 (`LandingTask()`, recorded in the JSON). Each (sea,
stabiliser, lander) cell is its own env and its own compile (about two minutes on a CPU).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from eval import git_commit  # noqa: E402
from nest_mjx.control.landers import scripted_lander, sensor_lander, sensor_lander_init  # noqa: E402
from nest_mjx.envs.landing import NestLandingEnv  # noqa: E402
from nest_mjx.uav.outcome import LandingOutcome  # noqa: E402
from nest_mjx.uav.task import LandingTask  # noqa: E402


def _act(lander: str, env: NestLandingEnv):
    """`(state, memory) -> (actions, memory)` of the named lander, batched."""
    if lander == "scripted":
        return lambda state, memory: (jax.vmap(scripted_lander)(state.info["truth"]), memory)
    dt = 1.0 / env.task.decision_hz
    return lambda state, memory: jax.vmap(lambda obs, m: sensor_lander(obs, m, dt, env.render))(state.obs, memory)


def run(sea: str, stabiliser: str, lander: str, envs: int, seed: int) -> dict:
    """One (sea, stabiliser, lander) cell: every env's outcome, centre distance and mission time, and the speed."""
    env = NestLandingEnv(sea=sea, stabiliser=stabiliser)
    reset = jax.jit(jax.vmap(env.reset))
    act = _act(lander, env)

    @jax.jit
    def step(state, memory):
        action, memory = act(state, memory)
        return jax.vmap(env.step)(state, action), memory

    start = time.perf_counter()
    memory = jax.vmap(lambda _: sensor_lander_init())(jnp.arange(envs))
    state, memory = jax.block_until_ready(step(reset(jax.random.split(jax.random.PRNGKey(seed), envs)), memory))
    compiled = time.perf_counter()
    limit = math.ceil((env.task.timeout_s + env.task.settle_s) * env.task.decision_hz) + 1
    decisions = 1
    while decisions < limit and not bool(np.all(np.asarray(state.done))):
        state, memory = step(state, memory)
        decisions += 1
    wall = time.perf_counter() - compiled
    info = jax.tree.map(np.asarray, state.info)
    return {
        "sea": sea, "stabiliser": stabiliser, "lander": lander, "envs": envs, "seed": seed, "decisions": decisions,
        "compile_and_first_step_s": round(compiled - start, 1), "env_steps_per_s": round(envs * (decisions - 1) / wall, 1),
        "outcomes": [LandingOutcome(int(o)).name.lower() for o in info["outcome"]],
        "nonfinite": int(info["nonfinite"].sum()),
        "center_distance_m": [None if math.isnan(c) else round(float(c), 3) for c in info["center_distance"]],
        "mission_time_s": [None if math.isnan(t) else round(float(t), 2) for t in info["mission_time"]],
    }


def summary_line(cell: dict) -> str:
    """One table row: landed share, the other outcomes, mean centre distance and mission time of the landed."""
    outcomes = cell["outcomes"]
    landed = [i for i, o in enumerate(outcomes) if o == "landed"]
    counts = {o.name.lower(): outcomes.count(o.name.lower()) for o in LandingOutcome if o != LandingOutcome.LANDED}
    others = ", ".join(f"{k} {v}" for k, v in counts.items() if v)
    mean = lambda key: np.mean([cell[key][i] for i in landed]) if landed else float("nan")  # noqa: E731
    return (f"| {cell['lander']} | {cell['sea']} | {cell['stabiliser']} | {len(landed)}/{len(outcomes)} | {others or '-'} | "
            f"{cell['nonfinite']} | {mean('center_distance_m'):.3f} | {mean('mission_time_s'):.1f} | "
            f"{cell['env_steps_per_s']:.0f} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seas", nargs="+", default=["calm"])
    parser.add_argument("--stabilisers", nargs="+", default=["pid_ff"])
    parser.add_argument("--landers", nargs="+", default=["scripted"], choices=["scripted", "sensor"])
    parser.add_argument("--envs", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="write the cells, the task and the commit here")
    args = parser.parse_args(argv)
    commit, dirty = git_commit()
    cells = [run(sea, stab, lander, args.envs, args.seed)
             for lander in args.landers for sea in args.seas for stab in args.stabilisers]
    device = f"{jax.devices()[0].platform} ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)"
    print(f"reference landers (scripted: ground truth; sensor: thermal marker + LiDAR), task v{LandingTask().version}; {device}; "
          f"commit {commit}{' (dirty)' if dirty else ''}\n")
    print("| lander | sea | stabiliser | landed | other outcomes | non-finite | centre distance m (landed, mean) | "
          "mission time s (landed, mean) | env steps/s |\n|" + " --- |" * 9)
    for cell in cells:
        print(summary_line(cell))
    if args.json:
        record = {"command": " ".join(["python", *sys.argv]), "commit": commit, "dirty": dirty, "device": device,
                  "task": LandingTask().record(), "cells": cells}
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(record, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
