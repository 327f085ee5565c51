"""The Nest's legs at their stroke ends: each controller's stop hits per minute and mean Nest tilt per sea state.

    python bench/stop_hits.py [--trials paper|N] [--controllers pid_ff sac] [--json out.json]

`run_trials` on eval.py's `--mission off` trials (`--trials paper`: the paper's 15, else N per sea state; 40 s from
sensor power-on, 60 s scored) counts a leg arriving within 1 mm of an end of its stroke (`trials.STOP_MARGIN_M`).
Per trial the JSON keeps the stop hits per minute, the mean Nest and deck tilt and the vessel IMU's vertical
accelerometer offset (m/s^2, drawn at power-on from the trial's sensor key), so that two runs of this script on two
versions of the code compare trial by trial: the heave layer once held the Nest about 2.4 s^2 x that offset away
from mid-stroke (`tests/test_heave_layer.py`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402
import numpy as np  # noqa: E402

from eval import CONTROLLERS, git_commit, policy_stabiliser  # noqa: E402
from nest_mjx.evaluation import report, trials  # noqa: E402
from nest_mjx.evaluation.paper import SEA_STATES  # noqa: E402


def accel_offsets(seeds: np.ndarray, wind_speed: np.ndarray, wind_direction_deg: np.ndarray) -> np.ndarray:
    """Each trial's vessel-IMU vertical accelerometer offset (m/s^2), as its trials draw it at power-on."""
    sea = trials.sea_states(wind_speed, wind_direction_deg, seeds)
    state = jax.jit(trials.trial_start, static_argnums=0)(trials.default_simulator(), sea)
    return np.asarray(state.sensors.vessel_imu.accel_bias)[:, 2]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", default="paper", help="'paper' or N per sea state")
    parser.add_argument("--controllers", nargs="+", default=["pid_ff", "sac"], choices=CONTROLLERS)
    parser.add_argument("--weights", default="weights/stabiliser.npz", help="--controllers sac's policy")
    parser.add_argument("--json", help="write the per-trial figures, the command and the commit here")
    args = parser.parse_args(argv)
    plan = report.paper_plan(0) if args.trials == "paper" else report.random_plan(int(args.trials), 0)
    commit, dirty = git_commit()
    record = {"command": " ".join(["python", *sys.argv]), "commit": commit, "dirty": dirty,
              "device": jax.devices()[0].device_kind, "trials": args.trials,
              "wind_speed": plan.wind_speed.tolist(), "seeds": plan.seeds.tolist(),
              "accel_offset_z": accel_offsets(plan.seeds, plan.wind_speed, plan.wind_direction_deg).tolist(),
              "controllers": {}}
    for controller in args.controllers:
        stabiliser = None
        if controller == "sac":
            from agents.inference import Policy

            stabiliser = policy_stabiliser(Policy.load(args.weights))
        out = trials.run_trials(controller, plan.wind_speed, plan.wind_direction_deg, plan.seeds, stabiliser=stabiliser)
        record["controllers"][controller] = {k: np.asarray(out[k], float).tolist() for k in
                                            ("stop_hits_per_min", "mean_nest_tilt_deg", "mean_deck_tilt_deg")}
        for sea, wind in SEA_STATES.items():
            pick = plan.wind_speed == wind
            print(f"{controller:8s} {sea:8s} stop hits {np.mean(out['stop_hits_per_min'][pick]):6.1f} /min  "
                  f"Nest tilt {np.mean(out['mean_nest_tilt_deg'][pick]):.4f} deg", flush=True)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(record, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
