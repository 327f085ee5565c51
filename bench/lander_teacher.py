"""The lander's teacher weight at CPU size: where it ends (its floor) against the greedy lander's distance to the pad.

    python bench/lander_teacher.py                         # floors 0, 0.1, 1; CPU, ~4 min each on 2 cores
    python bench/lander_teacher.py --floors 0 1 --epochs 24 --json out.json
    python bench/lander_teacher.py --floors 1 --memory frames   # the lander with a memory (train.py --memory)

Each floor trains the lander from the same seed on tests/test_lander.py's short task (calm, locked deck, no
warm-up, 1-1.5 m out and 4.5-5 m up; 8 envs x 16 decisions x `--epochs`), the teacher's weight falling linearly
from 1 to the floor over the run, and prints the greedy lander's mean distance to the pad after 4 s from the 8
starts its training began from (the trainer's first resets: no reset of its own to compile), untrained and
trained. train.py holds the weight at 1 below 256 envs (`imitation_floor=1.0`) from this.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402

from agents.lander_inference import MEMORY_KINDS, LanderSpec  # noqa: E402
from agents.ppo.fusion import FusionConfig  # noqa: E402
from agents.ppo.loss import PPOConfig  # noqa: E402
from agents.ppo.train import PPOTrainConfig, lander_weights, make_greedy_flight, make_train, start_states  # noqa: E402
from nest_mjx.envs.autoreset import HoldDecided, LandingAutoReset  # noqa: E402
from nest_mjx.envs.landing import NestLandingEnv  # noqa: E402
from nest_mjx.uav.task import LandingTask  # noqa: E402

SHORT = dataclasses.replace(LandingTask(), start_distance=(1.0, 1.5), start_height=(4.5, 5.0))
ENVS, ROLLOUT, HORIZON = 8, 16, 40


def run(floor: float, epochs: int, memory: str = "none") -> dict:
    """One floor's training (of a lander with `memory`, one of MEMORY_KINDS): the greedy distance before and after,
    the last epoch's teacher loss, the seconds."""
    base = NestLandingEnv(sea="calm", stabiliser="locked", task=SHORT, warmup_s=0.0, suite="degraded")
    steps = ENVS * ROLLOUT * epochs
    config = PPOTrainConfig(num_envs=ENVS, rollout_steps=ROLLOUT, total_env_steps=steps, seed=0,
                            ppo=PPOConfig(minibatches=4, imitation_steps=steps, imitation_floor=floor,
                                          fusion=FusionConfig(spec=LanderSpec(memory=MEMORY_KINDS.index(memory)))))
    init_fn, epoch_fn = make_train(LandingAutoReset(base), config)
    fly = make_greedy_flight(HoldDecided(base), config.ppo.fusion.spec, HORIZON)
    distance = lambda state, start: fly(lander_weights(state), start).metrics["distance"].mean()  # noqa: E731
    start = time.perf_counter()
    state = init_fn()
    starts = start_states(state)
    untrained = float(distance(state, starts))
    for _ in range(epochs):
        state, metrics = epoch_fn(state)
    return {"floor": floor, "untrained_m": untrained, "trained_m": float(distance(state, starts)),
            "teacher_loss": float(metrics["teacher_loss"]), "seconds": time.perf_counter() - start}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--floors", type=float, nargs="+", default=[0.0, 0.1, 1.0])
    parser.add_argument("--epochs", type=int, default=24)
    parser.add_argument("--memory", choices=MEMORY_KINDS, default="none", help="the lander's memory (default none)")
    parser.add_argument("--json")
    args = parser.parse_args()
    rows = []
    for floor in args.floors:
        rows.append(run(floor, args.epochs, args.memory) | {"memory": args.memory})
        r = rows[-1]
        print(f"floor {floor:g}: greedy distance {r['untrained_m']:.2f} m untrained -> {r['trained_m']:.2f} m trained "
              f"({100 * (1 - r['trained_m'] / r['untrained_m']):.0f} % closer), teacher loss {r['teacher_loss']:.2f}, "
              f"{r['seconds']:.0f} s", flush=True)
    best = min(rows, key=lambda r: r["trained_m"])
    print(f"best floor {best['floor']:g} (train.py uses 1 below 256 envs)")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"device": jax.devices()[0].device_kind, "epochs": args.epochs, "rows": rows}, f, indent=2)


if __name__ == "__main__":
    main()
