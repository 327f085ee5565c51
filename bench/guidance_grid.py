"""A reference lander's switch to coarse moves (`control.landers.FAST_BEYOND`) over a grid, on the same trials.

    python bench/guidance_grid.py                       # CPU size: the first 32 rough trials, pid_ff deck (~4 min a value)
    python bench/guidance_grid.py --per-sea 1000 --first 1000 --seas moderate rough --controller sac \
        --values 0.05 0.15 0.25 0.35 0.5 --json out.json     # GPU size: bench/results/h100-guidance-grid's grid
    python bench/guidance_grid.py --lander classical ...   # the sensor-based lander, which shares the guidance

Each value flies the same trials (eval.py's `--trials N` seas for N = `--per-sea`, the first `--first` of each sea
state in `--seas`) with the scripted lander on ground truth (or `--lander classical` on its sensors), and prints per
sea state: landed, the other outcomes, the landed trials' mean centre distance and mission time, and the paired count
against the shipped value (trials only this value lands : trials only the shipped value lands). The best value
lands the most trials over every sea state asked (ties: the shorter mean mission time, then the shipped value: every
switch up to the alignment cone's 0.15 m flies alike); the script says whether the grid brackets it.
Why this constant: on rough seas the pad sways at 0.3-0.5 m/s, faster than the fine moves (0.3 m/s), and with the
switch at its first value, 0.5 m of predicted offset, coarse moves came only when the UAV was at the pad's rim
(`bench/landing_failure.py --trial 2018`); the GPU grid above chose 0.1.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402
import numpy as np  # noqa: E402

from eval import CONTROLLERS, REFERENCE_LANDERS, git_commit, policy_stabiliser  # noqa: E402
from nest_mjx.control.landers import FAST_BEYOND  # noqa: E402
from nest_mjx.evaluation import mission, report  # noqa: E402
from nest_mjx.envs.landing import NestLandingEnv  # noqa: E402
from nest_mjx.evaluation.paper import SEA_STATES  # noqa: E402


def fly(env, lander_name: str, value: float, plan: report.TrialPlan, pick: np.ndarray) -> dict[str, list]:
    """Every picked trial's outcome name, centre distance and mission time under `fast_beyond = value`."""
    lander = dataclasses.replace(mission.reference_lander(lander_name, env), fast_beyond=value)
    result = mission.run_missions(env, lander, plan.wind_speed[pick], plan.wind_direction_deg[pick], plan.seeds[pick])
    return {"outcome": mission.outcome_names(result["outcome"], result["nonfinite"]),
            "center_distance_m": result["center_distance_m"].tolist(), "time_s": result["time_s"].tolist()}


def summary(cells: dict[float, dict[str, list]], seas: list[str], first: int, shipped: float) -> tuple[list[str], float]:
    """The table's rows (one per value and sea state) and the best value."""
    rows, score = [], {}
    base = np.array(cells[shipped]["outcome"], dtype=object) == "landed"
    for value, cell in cells.items():
        outcomes = np.array(cell["outcome"], dtype=object)
        landed = outcomes == "landed"
        time = np.asarray(cell["time_s"], float)
        for k, sea in enumerate(seas):
            block = slice(k * first, (k + 1) * first)
            here = outcomes[block]
            others = ", ".join(f"{o} {int(np.sum(here == o))}" for o in sorted(set(here) - {"landed"}, key=str))
            mean = lambda x: float(np.mean(np.asarray(x, float)[block][landed[block]])) if landed[block].any() else float("nan")  # noqa: E731
            rows.append(f"| {value:g} | {sea} | {int(landed[block].sum())}/{first} | {others or '-'} | "
                        f"{mean(cell['center_distance_m']):.3f} | {mean(cell['time_s']):.1f} | "
                        f"{int(np.sum(landed[block] & ~base[block]))}:{int(np.sum(base[block] & ~landed[block]))} |")
        score[value] = (int(landed.sum()), -float(np.mean(time[landed])) if landed.any() else -np.inf, value == shipped)
    return rows, max(score, key=score.get)


def add_trial_arguments(parser: argparse.ArgumentParser) -> None:
    """The options that pick the trials and the deck (shared with bench/pad_motion_blind.py)."""
    parser.add_argument("--per-sea", type=int, default=1000, help="N of eval.py --trials N, whose seas are flown")
    parser.add_argument("--first", type=int, default=32, help="trials flown of each sea state (the first of its block)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--controller", default="pid_ff", choices=CONTROLLERS)
    parser.add_argument("--weights", default="weights/stabiliser.npz", help="--controller sac's policy")
    parser.add_argument("--json", help="write the trials, the command and the commit here")


def deck_env(parser: argparse.ArgumentParser, args: argparse.Namespace) -> NestLandingEnv:
    """The mission env on the asked deck, once `--first` is checked against `--per-sea`."""
    if not 1 <= args.first <= args.per_sea:
        parser.error(f"--first must be in 1..{args.per_sea}")
    stabiliser = args.controller
    if stabiliser == "sac":
        from agents.inference import Policy

        stabiliser = policy_stabiliser(Policy.load(args.weights))
    return mission.mission_env(stabiliser)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--values", type=float, nargs="+", default=[0.05, 0.25, 0.5, FAST_BEYOND])
    parser.add_argument("--seas", nargs="+", default=["rough"], choices=list(SEA_STATES))
    parser.add_argument("--lander", default="scripted", choices=REFERENCE_LANDERS)
    add_trial_arguments(parser)
    args = parser.parse_args(argv)
    env = deck_env(parser, args)
    values = sorted(set(args.values) | {FAST_BEYOND})
    commit, dirty = git_commit()
    plan = report.random_plan(args.per_sea, args.seed)
    names = list(SEA_STATES)
    pick = np.concatenate([names.index(s) * args.per_sea + np.arange(args.first) for s in args.seas])
    device = f"{jax.devices()[0].device_kind} ({jax.devices()[0].platform}, {platform.machine()}, {os.cpu_count()} cores)"
    record = {"command": " ".join(["python", *sys.argv]), "commit": commit, "dirty": dirty, "device": device,
              "controller": args.controller, "lander": args.lander, "per_sea": args.per_sea, "first": args.first,
              "seas": args.seas, "seed": args.seed, "task": env.task.record(), "shipped": FAST_BEYOND, "cells": {}}
    cells = {}
    for value in [FAST_BEYOND] + [v for v in values if v != FAST_BEYOND]:  # the shipped value first: the pairing's base
        cells[value] = fly(env, args.lander, value, plan, pick)
        print(f"fast_beyond {value:g}: {cells[value]['outcome'].count('landed')}/{len(pick)} landed", flush=True)
        record["cells"][f"{value:g}"] = cells[value]
        if args.json:  # after every value: a run cut short keeps what finished
            with open(args.json, "w", encoding="utf-8") as f:
                json.dump(record, f, indent=1)
    cells = dict(sorted(cells.items()))
    rows, best = summary(cells, args.seas, args.first, FAST_BEYOND)
    print(f"\n{args.lander} lander, {args.controller} deck, task v{env.task.version}, trials of eval.py --trials {args.per_sea} "
          f"--seed {args.seed} (the first {args.first} of each sea state); {device}; "
          f"commit {commit}{' (dirty)' if dirty else ''}\n")
    print("| fast_beyond (m) | sea | landed | other outcomes | centre distance m (landed, mean) | mission time s "
          f"(landed, mean) | only this : only {FAST_BEYOND:g} |\n|" + " --- |" * 7)
    print("\n".join(rows))
    edge = best in (values[0], values[-1])
    print(f"\nbest: fast_beyond = {best:g} ({'on an edge of the grid: widen it' if edge else 'inside the grid'}); "
          f"shipped {FAST_BEYOND:g}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(record | {"best": best}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
