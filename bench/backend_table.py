"""The 1000-trial stabiliser table under MJX's two backends, on the same trials: does Warp agree with JAX?

    python bench/backend_table.py [--per-sea 1000] [--controllers pid_ff sac] [--json out.json]

Each controller flies eval.py's `--trials N --mission off` seas (40 s warm-up, 60 s scored) once with
`SimConfig(backend="jax")` and once with `backend="warp"` (NVIDIA GPUs with warp-lang only), and prints per sea state
the mean Nest and deck tilt under each and their relative difference; issue 16's rule: Warp may become the GPU
default only if every sea state's mean Nest and deck tilt agree within 2 %.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402
import numpy as np  # noqa: E402

from eval import CONTROLLERS, git_commit, policy_stabiliser  # noqa: E402
from nest_mjx.evaluation import report, trials  # noqa: E402
from nest_mjx.evaluation.paper import SEA_STATES  # noqa: E402
from nest_mjx.sim.simulator import SimConfig, Simulator  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--per-sea", type=int, default=1000)
    parser.add_argument("--controllers", nargs="+", default=["pid_ff", "sac"], choices=CONTROLLERS)
    parser.add_argument("--weights", default="weights/stabiliser.npz", help="--controllers sac's policy")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="write the per-sea means, the command and the commit here")
    args = parser.parse_args(argv)
    plan = report.random_plan(args.per_sea, args.seed)
    commit, dirty = git_commit()
    record = {"command": " ".join(["python", *sys.argv]), "commit": commit, "dirty": dirty,
              "device": jax.devices()[0].device_kind, "per_sea": args.per_sea, "rows": []}
    sims = {backend: Simulator(SimConfig(backend=backend)) for backend in ("jax", "warp")}
    for controller in args.controllers:
        stabiliser = None
        if controller == "sac":
            from agents.inference import Policy

            stabiliser = policy_stabiliser(Policy.load(args.weights))
        means = {}
        for backend, sim in sims.items():
            start = time.perf_counter()
            out = trials.run_trials(controller, plan.wind_speed, plan.wind_direction_deg, plan.seeds, sim=sim,
                                    stabiliser=stabiliser)
            seconds = time.perf_counter() - start
            means[backend] = {k: np.asarray(out[k], float).reshape(len(SEA_STATES), args.per_sea)
                              for k in ("mean_nest_tilt_deg", "mean_deck_tilt_deg")}
            print(f"{controller} {backend}: {seconds:.1f} s with compile, "
                  f"{int(np.sum(out['nonfinite']))} non-finite", flush=True)
        for k, sea in enumerate(SEA_STATES):
            row = {"controller": controller, "sea": sea}
            for key in ("mean_nest_tilt_deg", "mean_deck_tilt_deg"):
                j, w = (float(np.nanmean(means[b][key][k])) for b in ("jax", "warp"))
                row |= {f"{key}_jax": j, f"{key}_warp": w, f"{key}_rel": (w - j) / j}
            record["rows"].append(row)
            print(f"| {controller} | {sea} | nest {row['mean_nest_tilt_deg_jax']:.4f} / {row['mean_nest_tilt_deg_warp']:.4f} "
                  f"({100 * row['mean_nest_tilt_deg_rel']:+.2f} %) | deck {row['mean_deck_tilt_deg_jax']:.4f} / "
                  f"{row['mean_deck_tilt_deg_warp']:.4f} ({100 * row['mean_deck_tilt_deg_rel']:+.2f} %) |", flush=True)
        if args.json:
            with open(args.json, "w", encoding="utf-8") as f:
                json.dump(record, f, indent=1)
    worst = max(abs(r[f"{k}_rel"]) for r in record["rows"] for k in ("mean_nest_tilt_deg", "mean_deck_tilt_deg"))
    print(f"largest relative difference {100 * worst:.2f} % ({'within' if worst <= 0.02 else 'beyond'} 2 %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
