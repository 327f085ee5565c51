"""Evaluate a Nest stabiliser on the paper's 15 trials or on N random trials per sea state.

    python eval.py --controller locked|pid|feedforward|pid_ff|sac --trials paper|N [--json FILE] [--weights PATH]
                   [--seed S] [--warmup S] [--duration S] [--directions LO HI] [--sensors as-built|no-offset|ideal]
                   [--rerun FILE.rrd] [--rerun-spawn] [--trial K] [--quiet]

`--trials paper` runs the paper's conditions (trial i gets seed S + i, the same for every
controller) and prints its Table 1 with the paper's values beside ours, then per-sea-state
means. `--trials N` runs N trials per sea state (directions uniform over the full circle,
or in `--directions LO HI` deg) in one parallel call and prints per-sea-state means with
95 % confidence intervals, then the same per sea state and quadrant (direction = where the
waves travel, counter-clockwise from the bow; `nest_mjx.evaluation.report.QUADRANTS`).
`--sensors` picks the simulator's sensor suite (`nest_mjx.sensors.suite.SENSOR_SUITES`,
default as-built). `--json FILE` writes every trial, the summary and what produced them: the
controller, the weights' path and SHA-256 (sac), sensor suite, trials, directions, seed, warm-up,
duration, and the git commit (null outside a git work tree) and whether tracked files differed
from it. `--rerun FILE.rrd` records trial K (`--trial K`, default the first of the set; the
numbers the tables print) for rerun, from the same run that scored it, and `--rerun-spawn`
opens a rerun viewer on it (`nest_mjx.visualisation.recording`; rerun is imported only then).
A tqdm bar on stderr counts the finished trials with an ETA where stderr is a terminal
(`--quiet`: never); stdout carries the tables only. Bad input exits with status 2 and one `eval.py: ...` line on stderr,
before anything slow is imported.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import subprocess
import sys
import time
from collections.abc import Sequence

from tqdm import tqdm

from nest_mjx.evaluation import report
from nest_mjx.cli import MAX_SEED, SENSOR_SUITE_NAMES, OneLineParser, finite_float, positive_int, seed
from nest_mjx.evaluation.paper import SEA_STATES, paper_trials

CONTROLLERS = ("locked", "pid", "feedforward", "pid_ff", "sac")  # checked again against nest_mjx.evaluation.trials.CONTROLLERS once loaded
ROOT = os.path.dirname(os.path.abspath(__file__))
DEFAULT_WEIGHTS = os.path.join(ROOT, "weights", "stabiliser.npz")
MAX_PER_SEA_STATE = 1_000_000  # a typo'd N should fail here, not exhaust memory building the plan


def _trials_spec(text: str) -> str | int:
    if text == "paper":
        return text
    try:
        count = int(text)
    except ValueError:
        count = 0
    if not 0 < count <= MAX_PER_SEA_STATE:
        raise argparse.ArgumentTypeError(
            f"expected 'paper' or a number of trials per sea state in [1, {MAX_PER_SEA_STATE}], got {text!r}")
    return count


def _seconds(text: str, *, allow_zero: bool) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        bound = "a non-negative" if allow_zero else "a positive"
        raise argparse.ArgumentTypeError(f"expected {bound} number of seconds, got {text!r}")
    return value


def _writable_path(text: str) -> str:
    folder = os.path.dirname(os.path.abspath(text))
    if not os.path.isdir(folder):
        raise argparse.ArgumentTypeError(f"directory {folder!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise argparse.ArgumentTypeError(f"directory {folder!r} is not writable")
    if os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r} is a directory")
    return text


def _rrd_path(text: str) -> str:
    if not text.endswith(".rrd"):
        raise argparse.ArgumentTypeError(f"expected a FILE.rrd, got {text!r}")
    return _writable_path(text)


def _parser() -> OneLineParser:
    parser = OneLineParser(prog="eval.py", description=__doc__.splitlines()[0])
    parser.add_argument("--controller", required=True, choices=CONTROLLERS, help="stabiliser to evaluate")
    parser.add_argument("--weights", default=DEFAULT_WEIGHTS, metavar="PATH",
                        help="exported SAC policy for --controller sac (default: the shipped weights/stabiliser.npz)")
    parser.add_argument("--trials", type=_trials_spec, default="paper", help="'paper' (15 trials) or N per sea state")
    parser.add_argument("--json", type=_writable_path, metavar="FILE",
                        help="also write per-trial results and the summary")
    parser.add_argument("--seed", type=seed, default=0, help="base seed (default 0)")
    parser.add_argument("--warmup", type=lambda s: _seconds(s, allow_zero=True), default=report.WARMUP_S, metavar="S",
                        help=f"unscored time from sensor power-on per trial, s (default {report.WARMUP_S:g})")
    parser.add_argument("--duration", type=lambda s: _seconds(s, allow_zero=False), default=60.0, metavar="S",
                        help="scored time per trial, s (default 60)")
    parser.add_argument("--directions", type=finite_float, nargs=2, metavar=("LO", "HI"),
                        help="--trials N: draw wave directions uniformly in [LO, HI) deg, HI - LO <= 360 "
                             "(default 0 360: the full circle)")
    parser.add_argument("--sensors", choices=SENSOR_SUITE_NAMES, default="as-built",
                        help="the simulator's sensor suite (default as-built)")
    parser.add_argument("--rerun", type=_rrd_path, metavar="FILE.rrd", help="record one trial (--trial) for rerun")
    parser.add_argument("--rerun-spawn", action="store_true", help="open a rerun viewer on the recorded trial")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--trial", type=positive_int, metavar="K",
                        help="the trial to record, as the tables number them (default: the first)")
    return parser


def simulator(sensors: str):
    """The simulator with the named sensor suite (imports jax and MuJoCo): the process's shared default one
    where that is the default suite, so that its trials reuse compilations already made in the process."""
    from nest_mjx.evaluation.trials import default_simulator
    from nest_mjx.sensors.suite import SENSOR_SUITES
    from nest_mjx.sim.simulator import SimConfig, Simulator

    config = SimConfig(sensors=SENSOR_SUITES[sensors])
    return default_simulator() if config == default_simulator().config else Simulator(config)


def _load_policy(parser: OneLineParser, path: str):
    """The exported policy at path (numpy only, fast), or a one-line error."""
    from agents.inference import Policy

    try:
        policy = Policy.load(path)
    except (OSError, ValueError) as err:
        parser.error(f"cannot use --weights {path!r}: {err}")
    if (policy.obs_dim, policy.action_dim) != (10, 2):
        parser.error(f"--weights {path!r} maps {policy.obs_dim} -> {policy.action_dim}, the stabiliser needs 10 -> 2")
    return policy


def sha256_of(path: str) -> str:
    """The file's SHA-256, hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def git_commit(folder: str = ROOT) -> tuple[str | None, bool | None]:
    """(the commit checked out in folder's git work tree, whether tracked files differ from it), or (None, None)
    where there is no git or no repository."""

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", folder, *args], capture_output=True, text=True, timeout=20,
                              check=True).stdout.strip()

    try:
        return git("rev-parse", "--verify", "HEAD"), bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return None, None


def policy_stabiliser(policy):
    """The policy as a stabiliser of the simulator: the only place agents meets nest_mjx here."""
    from agents.jax_policy import apply_policy, policy_params
    from nest_mjx.control.stabilisers import make_policy_stabiliser

    params, activation = policy_params(policy)
    act = make_policy_stabiliser(lambda p, obs: apply_policy(p, obs, activation))
    return act, params, ()


def main(argv: list[str] | None = None) -> int:
    """Parse, validate, run every trial in one `run_trials` call, print the report; exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    count = len(paper_trials()) if args.trials == "paper" else args.trials * len(SEA_STATES)
    if args.seed + count - 1 > MAX_SEED:
        parser.error(f"--seed {args.seed} + {count} trials exceeds the largest seed {MAX_SEED}")
    directions = tuple(args.directions) if args.directions else report.DIRECTION_RANGE_DEG
    if args.directions and args.trials == "paper":
        parser.error("--directions applies to --trials N; the paper's 15 trials keep their own directions")
    if not directions[0] < directions[1] <= directions[0] + 360.0:
        parser.error(f"--directions {directions[0]:g} {directions[1]:g}: expected LO < HI <= LO + 360")
    plan = (report.paper_plan(args.seed) if args.trials == "paper"
            else report.random_plan(args.trials, args.seed, directions))
    recorded = _recorded_trial(parser, args, plan.trial)
    policy = _load_policy(parser, args.weights) if args.controller == "sac" else None
    weights_sha256 = sha256_of(args.weights) if policy is not None else None
    commit, dirty = git_commit() if args.json else (None, None)  # the code as it is when the run starts

    start = time.perf_counter()
    from nest_mjx.evaluation import trials  # slow (jax, MuJoCo): only after the input is known to be good

    if args.controller not in trials.CONTROLLERS:
        parser.error(f"controller {args.controller!r} is not in nest_mjx.evaluation.trials.CONTROLLERS {trials.CONTROLLERS}")
    from nest_mjx.sensors.suite import SENSOR_SUITES

    if args.sensors not in SENSOR_SUITES:
        parser.error(f"--sensors {args.sensors!r} is not in nest_mjx.sensors.suite.SENSOR_SUITES {tuple(SENSOR_SUITES)}")
    learned = {} if policy is None else {"stabiliser": policy_stabiliser(policy)}
    record = {} if recorded is None else {"trajectory_of": recorded}
    sim = simulator(args.sensors)
    # Finished trials with an ETA on stderr (off with --quiet or where stderr is no terminal).
    with tqdm(total=len(plan), unit="trial", desc=args.controller, file=sys.stderr,
              disable=True if args.quiet else None, dynamic_ncols=True) as bar:
        shown = {} if bar.disable else {"progress": bar.update}
        results = trials.run_trials(args.controller, plan.wind_speed, plan.wind_direction_deg, plan.seeds,
                                    warmup_s=args.warmup, scored_s=args.duration, sim=sim, **learned, **record, **shown)
    wall_s = time.perf_counter() - start

    metrics, nonfinite = report.trial_metrics(results)
    records = report.trial_records(plan, metrics, args.controller, args.duration, args.sensors)
    summary = report.sea_state_summary(plan, metrics, nonfinite)
    spec = ("the paper's 15 conditions" if args.trials == "paper"
            else f"{args.trials} random per sea state, directions {directions[0]:g}..{directions[1]:g} deg")
    print(f"controller {args.controller}, sensors {args.sensors}: {len(plan)} trials ({spec}), "
          f"seeds {plan.seeds[0]}..{plan.seeds[-1]}, warmup {args.warmup:g} s, scored {args.duration:g} s; "
          "cells are ours (paper)\n")
    if args.trials == "paper":
        print(report.format_trial_table(records, paper_trials()) + "\n")
    print(report.format_summary_table(summary, report.paper_sea_state_means()))
    if args.trials != "paper":
        print("\nby quadrant (direction the waves travel toward, counter-clockwise from the bow; beam stbd = "
              "waves from starboard), mean ± 95 % CI:\n\n" + report.format_quadrant_table(summary))
    if summary["nonfinite_trials"]:
        print(f"\nn/f: the physics went non-finite in {summary['nonfinite_trials']} trial(s); left out of the means")
    print(f"\nwall time: {wall_s:.1f} s for {len(plan)} trials in one parallel run (import and compilation included)")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            run = {"controller": args.controller, "weights": args.weights if policy is not None else None,
                   "weights_sha256": weights_sha256,
                   "sensors": args.sensors,
                   "trials": args.trials, "directions_deg": None if args.trials == "paper" else list(directions),
                   "seed": args.seed, "warmup_s": args.warmup, "duration_s": args.duration,
                   "commit": commit, "commit_dirty": dirty}
            f.write(report.to_json(records, summary, run) + "\n")
        print(f"wrote {args.json}")
    if recorded is not None:
        return _record(args, sim, results["trajectory"], records[recorded] | {"seed": int(plan.seeds[recorded])})
    return 0


def _recorded_trial(parser: OneLineParser, args: argparse.Namespace, numbers: Sequence[int]) -> int | None:
    """The 0-based index of the trial to record (None: no recording), or a one-line error."""
    if not (args.rerun or args.rerun_spawn):
        if args.trial is not None:
            parser.error("--trial picks the trial to record: add --rerun FILE.rrd or --rerun-spawn")
        return None
    number = int(numbers[0]) if args.trial is None else args.trial
    if number not in numbers:
        parser.error(f"--trial {number}: the chosen trials are numbered {numbers[0]}..{numbers[-1]}")
    return int(list(numbers).index(number))


def _record(args: argparse.Namespace, sim, trajectory, record: dict) -> int:
    """Record the trial for rerun (the only place rerun is imported), to --rerun and/or a spawned viewer; exit status
    (1, with one line on stderr, where the spawned viewer never answered: no display, say; a --rerun file is whole)."""
    from nest_mjx.visualisation.recording import record_trial

    properties = {k: v for k, v in record.items() if v is not None} | {"warmup_s": args.warmup}
    try:
        record_trial(sim, trajectory, path=args.rerun, spawn=args.rerun_spawn, properties=properties)
    except RuntimeError as err:
        print(f"eval.py: --rerun-spawn: {str(err).splitlines()[0]}", file=sys.stderr)
        return 1
    finally:
        if args.rerun:
            print(f"wrote {args.rerun} (trial {record['trial']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
