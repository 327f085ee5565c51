"""What the sensors cost each stabiliser: the paper's trials under better sensor models.

    python bench/sensor_floor.py [--controllers pid feedforward sac] [--weights PATH]

Runs `eval.py --trials paper`'s 15 conditions (same seeds, ground-truth metrics) under each
named suite of `nest_mjx.sensors.suite.SENSOR_SUITES` (`eval.py --sensors NAME` runs one):
the sensors as built, the accelerometers' turn-on offset removed (a perfect calibration,
no-offset), and noiseless, bias-free IMUs (ideal). The controllers and the SAC
weights are unchanged (the policy was trained with the sensors as built), so the gaps
bound what better sensing alone would buy. ~1-2 minutes per row on a 2-core CPU.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from eval import policy_stabiliser, simulator  # noqa: E402
from nest_mjx.evaluation import report, trials  # noqa: E402
from nest_mjx.evaluation.paper import SEA_STATES  # noqa: E402
from nest_mjx.sensors.suite import SENSOR_SUITES  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controllers", nargs="+", default=["pid", "feedforward", "sac"], choices=trials.CONTROLLERS)
    parser.add_argument("--weights", default=str(ROOT / "weights" / "stabiliser.npz"))
    args = parser.parse_args()
    from agents.inference import Policy

    plan = report.paper_plan(0)
    learned = {"stabiliser": policy_stabiliser(Policy.load(args.weights))} if "sac" in args.controllers else {}
    header = " / ".join(SEA_STATES)
    print(f"paper trials, seeds 0..14; per sea state: Nest tilt (deg) and efficacy, {header}")
    for suite_name in SENSOR_SUITES:
        sim = simulator(suite_name)
        for controller in args.controllers:
            start = time.perf_counter()
            results = trials.run_trials(controller, plan.wind_speed, plan.wind_direction_deg, plan.seeds, sim=sim,
                                        **(learned if controller == "sac" else {}))
            metrics, nonfinite = report.trial_metrics(results)
            summary = report.sea_state_summary(plan, metrics, nonfinite)["sea_states"]
            nest = " / ".join(f"{summary[s]['mean_nest_tilt_deg']['mean']:.3f}" for s in SEA_STATES)
            eff = " / ".join(f"{summary[s]['efficacy_pct']['mean']:.1f}" for s in SEA_STATES)
            print(f"{suite_name:16s} {controller:12s} Nest {nest} deg  efficacy {eff} %  "
                  f"({int(np.sum(nonfinite))} non-finite, {time.perf_counter() - start:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
