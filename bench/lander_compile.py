"""What the lander's training pays before its first decision: train.py's lander recipe, its first epochs timed.

    python bench/lander_compile.py                       # train.py's CPU default: rough seas, 16 envs
    python bench/lander_compile.py --envs 2048 --sea mixed --json out.json   # the shipped lander's run, on a GPU

Builds the lander exactly as `python train.py --agent lander` does (`train.lander_recipe`, the shipped
stabiliser's deck), without the persistent compilation cache, then times the initial state (its compile and run)
and the first three epochs. The first epoch is the epoch program's trace, compile and one run; the others are runs,
so the first less the median of the others is the compile.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402

from train import MEMORY_FLAGS, SHIPPED_STABILISER, lander_recipe  # noqa: E402


def measure(envs: int, sea: str, memory: str) -> dict:
    """Seconds for the initial state and each of the first three epochs, and the epoch's compile (first - median)."""
    settings = {"sea": sea, "envs": envs, "steps": 3 * envs * 16,  # three epochs of the recipe's 16-decision rollouts
                "seed": 0, "stabiliser": SHIPPED_STABILISER, "suite": "degraded", "memory": memory}
    recipe = lander_recipe(settings)
    tick = time.perf_counter()
    state = jax.block_until_ready(recipe.init_fn())
    seconds = {"init_s": time.perf_counter() - tick}
    epochs = []
    for _ in range(3):
        tick = time.perf_counter()
        state, metrics = recipe.epoch_fn(state)
        jax.block_until_ready(metrics)
        epochs.append(time.perf_counter() - tick)
    return seconds | {"epoch_s": epochs, "epoch_compile_s": epochs[0] - statistics.median(epochs[1:])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--sea", default="rough")
    parser.add_argument("--memory", choices=MEMORY_FLAGS, default="off")
    parser.add_argument("--json")
    args = parser.parse_args()
    jax.config.update("jax_enable_compilation_cache", False)
    row = measure(args.envs, args.sea, args.memory)
    print(f"{jax.devices()[0].device_kind}, {args.envs} envs, {args.sea} seas, memory {args.memory}: initial state "
          f"{row['init_s']:.1f} s; epochs {', '.join(f'{s:.1f}' for s in row['epoch_s'])} s; the epoch's compile "
          f"{row['epoch_compile_s']:.1f} s", flush=True)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"device": jax.devices()[0].device_kind, "envs": args.envs, "sea": args.sea,
                       "memory": args.memory} | row, f, indent=2)


if __name__ == "__main__":
    main()
