"""How much closer to the pad lander files fly than an untrained lander, on `nest_landing` from fixed starts.

    python bench/lander_progress.py runs/rough-<time>/lander/policy.npz --sea rough --stabiliser pid_ff

Every lander (the files given, and `untrained`: the trainer's initial network, seed 0) flies greedily from the
same `--envs` starts (`NestLandingEnv.reset` from fixed keys) for `--seconds`; printed per lander: the mean distance
to the standing point over the pad at the end and the outcomes so far. A decided env stays as it ended.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections import Counter

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from agents.core.normalizer import normalizer_init  # noqa: E402
from agents.export import lander_policy  # noqa: E402
from agents.inference import load_lander  # noqa: E402
from agents.ppo.fusion import FusionConfig, fusion_init  # noqa: E402
from agents.ppo.train import make_greedy_flight  # noqa: E402
from nest_mjx.control.landers import ACTIONS  # noqa: E402
from nest_mjx.envs.autoreset import HoldDecided  # noqa: E402
from nest_mjx.envs.landing import NestLandingEnv  # noqa: E402
from nest_mjx.uav.outcome import LandingOutcome  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("landers", nargs="*", help="lander .npz files")
    parser.add_argument("--sea", default="rough")
    parser.add_argument("--stabiliser", default="pid_ff")
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args()
    env = NestLandingEnv(sea=args.sea, stabiliser=args.stabiliser)
    decisions = round(args.seconds * env.task.decision_hz)
    untrained = lander_policy(fusion_init(jax.random.PRNGKey(0), len(ACTIONS)), normalizer_init(13), FusionConfig())
    landers = {"untrained": untrained} | {path: load_lander(path) for path in args.landers}

    flights = HoldDecided(env)
    start = jax.jit(flights.reset)(jax.random.split(jax.random.PRNGKey(7), args.envs))
    print(f"{args.envs} starts on {args.sea} seas, {args.stabiliser} deck, {args.seconds:g} s greedy, "
          f"{jax.devices()[0].device_kind}")
    for name, lander in landers.items():
        fly = make_greedy_flight(flights, lander.spec, decisions)  # per lander: a file's spec may differ (its memory)
        state = fly({k: jnp.asarray(v) for k, v in lander.params.items()}, start)
        distance, outcome = jax.device_get((state.metrics["distance"], state.info["outcome"]))
        counts = Counter(LandingOutcome(int(o)).name.lower() for o in np.asarray(outcome))
        print(f"  {name}: mean distance {float(np.mean(distance)):.2f} m; " + ", ".join(
            f"{k} {v}" for k, v in sorted(counts.items())))


if __name__ == "__main__":
    main()
