"""Evaluate the whole mission (Nest stabiliser, UAV landing) or the stabiliser alone: the paper's 15 trials or N per sea state.

    python eval.py --controller locked|pid|feedforward|pid_ff|sac --trials paper|N [--json FILE] [--weights PATH]
                   [--lander scripted|classical|PATH] [--degrade none|visual|thermal|lidar] [--mission on|off]
                   [--seed S] [--warmup S] [--duration S] [--directions LO HI] [--sensors as-built|no-offset|ideal]
                   [--fault none|imu-frozen|imu-delayed|imu-biased|gps-dropout]
                   [--rerun FILE.rrd] [--rerun-spawn] [--trial K] [--quiet]

The mission (`--mission on`, the default; `nest_mjx.evaluation.mission`): every trial's sea
and stabiliser warm up (`--warmup` s from sensor power-on, unscored), then the UAV launches
near the pad and lands on landing task v1 (`nest_mjx.uav.task.LandingTask`, the env
`nest_landing`) with `--lander`: `scripted` (the reference on ground truth, which no
deployed lander has; the tables say so), `classical` (the sensor-based one: the thermal
marker and the LiDAR), or PATH, a learned lander's .npz (`agents.inference.load_lander`);
the default is weights/lander.npz where it exists, else classical. The tilt columns then
cover the mission (launch to 2 s after touchdown), and the table fills the center
distance and time columns, the share landed with its 95 % Wilson interval and each
outcome's count (`nest_mjx.uav.outcome.LandingOutcome`). `--degrade` forces one modality
out of every trial (visual = the RGB camera). `--mission off` scores the stabiliser alone
over `--duration` s (default 60) after the warm-up, with the UAV columns `—`.

`--trials paper` runs the paper's conditions (trial i gets seed S + i, the same for every
controller and lander) and prints its Table 1 with the paper's values beside ours, then
per-sea-state means. `--trials N` runs N trials per sea state (directions uniform over the
full circle, or in `--directions LO HI` deg) in one parallel call and prints per-sea-state
means with 95 % confidence intervals, then the same per sea state and quadrant (direction =
where the waves travel, counter-clockwise from the bow; `nest_mjx.evaluation.report.QUADRANTS`).
`--sensors` picks the simulator's sensor suite (`nest_mjx.sensors.suite.SENSOR_SUITES`,
default as-built); `--fault` breaks it from the end of the warm-up on (`nest_mjx.sensors.faults`: both IMUs
frozen, delayed 5 control steps or biased beyond their spec, or no GPS fix), inside the sensor models, so the
controllers see only worse readings (default none). `--json FILE` writes every trial, the summary and what
produced them: the controller, the weights' path and SHA-256 (sac), sensor suite, fault, trials, directions, seed,
warm-up, duration, and the git commit (null outside a git work tree) and whether tracked files differed
from it; a mission adds per trial its outcome, task version, lander and degradation, and
per run the lander, its weights and SHA-256, the degradation and every number of the task.
`--rerun FILE.rrd` records trial K (`--trial K`, default the first of the set; the numbers
the tables print) for rerun, from the same run that scored it (with `--mission off` the
stabiliser window at the control rate; else the mission's flight at the decision rate, the UAV
and the images its lander saw included), and `--rerun-spawn` opens a rerun viewer on it
(`nest_mjx.visualisation.recording`; rerun is imported only then). A tqdm bar on stderr
counts the finished trials with an ETA where stderr is a terminal (`--quiet`: never); stdout
carries the tables only. Bad input exits
with status 2 and one `eval.py: ...` line on stderr, before anything slow is imported.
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
from nest_mjx.cli import (BACKEND_HELP, BACKEND_NAMES, FAULT_NAMES, MAX_SEED, SENSOR_SUITE_NAMES, OneLineParser,
                          finite_float, import_mjx_quietly, positive_int, seed, use_compilation_cache)
from nest_mjx.evaluation.paper import SEA_STATES, paper_trials
from nest_mjx.sensors.settling import WARMUP_S

CONTROLLERS = ("locked", "pid", "feedforward", "pid_ff", "sac")  # checked again against nest_mjx.evaluation.trials.CONTROLLERS once loaded
REFERENCE_LANDERS = ("scripted", "classical")  # `nest_mjx.evaluation.mission.reference_lander`
DEGRADES = ("none", "visual", "thermal", "lidar")  # checked again against nest_mjx.evaluation.mission.DEGRADE_MODALITY
#: How the header names each lander (the scripted one is a reference: no deployed lander has the truth it flies on).
LANDER_NOTES = {
    "scripted": "REFERENCE: flies on the simulator's ground truth, which no deployed lander has",
    "classical": "sensor-based reference: thermal marker + LiDAR",
}
ROOT = os.path.dirname(os.path.abspath(__file__))
DEFAULT_WEIGHTS = os.path.join(ROOT, "weights", "stabiliser.npz")
DEFAULT_LANDER = os.path.join(ROOT, "weights", "lander.npz")  # the default lander where it exists, else classical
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
    parser.add_argument("--weights", metavar="PATH",
                        help="exported SAC policy for --controller sac (default: the shipped weights/stabiliser.npz)")
    parser.add_argument("--trials", type=_trials_spec, default="paper", help="'paper' (15 trials) or N per sea state")
    parser.add_argument("--json", type=_writable_path, metavar="FILE",
                        help="also write per-trial results and the summary")
    parser.add_argument("--seed", type=seed, default=0, help="base seed (default 0)")
    parser.add_argument("--warmup", type=lambda s: _seconds(s, allow_zero=True), default=WARMUP_S, metavar="S",
                        help=f"unscored time from sensor power-on per trial, s (default {WARMUP_S:g})")
    parser.add_argument("--duration", type=lambda s: _seconds(s, allow_zero=False), metavar="S",
                        help="--mission off: scored time per trial, s (default 60)")
    parser.add_argument("--mission", choices=("on", "off"), default="on",
                        help="on (default): the stabiliser and the UAV's landing; off: the stabiliser alone")
    parser.add_argument("--lander", metavar="scripted|classical|PATH",
                        help="the mission's lander: a reference or a learned lander's .npz "
                             "(default: weights/lander.npz where it exists, else classical)")
    parser.add_argument("--degrade", choices=DEGRADES,
                        help="the mission: force one modality out of every trial (default none; visual = RGB)")
    parser.add_argument("--directions", type=finite_float, nargs=2, metavar=("LO", "HI"),
                        help="--trials N: draw wave directions uniformly in [LO, HI) deg, HI - LO <= 360 "
                             "(default 0 360: the full circle)")
    parser.add_argument("--sensors", choices=SENSOR_SUITE_NAMES, default="as-built",
                        help="the simulator's sensor suite (default as-built)")
    parser.add_argument("--backend", choices=BACKEND_NAMES, default="auto", help=BACKEND_HELP)
    parser.add_argument("--fault", choices=FAULT_NAMES, default="none",
                        help="a sensor fault from the end of the warm-up on (default none)")
    parser.add_argument("--rerun", type=_rrd_path, metavar="FILE.rrd", help="record one trial (--trial) for rerun")
    parser.add_argument("--rerun-spawn", action="store_true", help="open a rerun viewer on the recorded trial")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--trial", type=positive_int, metavar="K",
                        help="the trial to record, as the tables number them (default: the first)")
    return parser


def simulator(sensors: str, fault: str = "none", onset_s: float = 0.0, backend: str = "auto"):
    """The simulator with the named sensor suite, fault from `onset_s` and MJX backend (imports jax and MuJoCo): the
    process's shared default one where those are the defaults, so that its trials reuse compilations already made."""
    from nest_mjx.evaluation.trials import default_simulator
    from nest_mjx.sensors.suite import with_fault
    from nest_mjx.sim.simulator import SimConfig, Simulator

    config = SimConfig(sensors=with_fault(sensors, fault, onset_s), backend=backend)
    return default_simulator() if config == default_simulator().config else Simulator(config)


def _load_policy(parser: OneLineParser, path: str, flag: str = "--weights"):
    """The exported stabiliser policy at path (numpy only, fast), or a one-line error naming `flag`."""
    from agents.inference import Policy

    try:
        policy = Policy.load(path)
    except (OSError, ValueError) as err:
        parser.error(f"cannot use {flag} {path!r}: {err}")
    if (policy.obs_dim, policy.action_dim) != (10, 2):
        parser.error(f"{flag} {path!r} maps {policy.obs_dim} -> {policy.action_dim}, the stabiliser needs 10 -> 2")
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
    import jax.numpy as jnp

    from agents.jax_policy import policy_params, policy_step
    from nest_mjx.control.stabilisers import make_policy_stabiliser

    params, activation = policy_params(policy)
    act = make_policy_stabiliser(lambda p, obs, memory: policy_step(p, obs, memory, activation))
    return act, params, (() if policy.base is None else jnp.asarray(policy.initial_memory()))


def main(argv: list[str] | None = None) -> int:
    """Parse, validate, run every trial in one `run_missions` (or `run_trials`) call, print the report; exit status."""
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
    mission = args.mission == "on"
    _check_mode(parser, args, mission)
    duration = None if mission else (60.0 if args.duration is None else args.duration)
    degrade = args.degrade or "none"
    plan = (report.paper_plan(args.seed) if args.trials == "paper"
            else report.random_plan(args.trials, args.seed, directions))
    recorded = _recorded_trial(parser, args, plan.trial)
    if args.weights is not None and args.controller != "sac":
        parser.error(f"--weights is the SAC policy's file: --controller {args.controller} takes none")
    weights = args.weights or DEFAULT_WEIGHTS
    policy = _load_policy(parser, weights) if args.controller == "sac" else None
    weights_sha256 = sha256_of(weights) if policy is not None else None
    lander_name, lander_path, loaded_lander = _lander(parser, args.lander) if mission else (None, None, None)
    lander_sha256 = sha256_of(lander_path) if lander_path is not None else None
    commit, dirty = git_commit() if args.json else (None, None)  # the code as it is when the run starts

    start = time.perf_counter()
    use_compilation_cache()
    import_mjx_quietly()
    from nest_mjx.evaluation import trials  # slow (jax, MuJoCo): only after the input is known to be good

    if args.controller not in trials.CONTROLLERS:
        parser.error(f"controller {args.controller!r} is not in nest_mjx.evaluation.trials.CONTROLLERS {trials.CONTROLLERS}")
    from nest_mjx.sensors.suite import SENSOR_SUITES

    if args.sensors not in SENSOR_SUITES:
        parser.error(f"--sensors {args.sensors!r} is not in nest_mjx.sensors.suite.SENSOR_SUITES {tuple(SENSOR_SUITES)}")
    from nest_mjx.sensors.faults import FAULTS

    if args.fault not in FAULTS:
        parser.error(f"--fault {args.fault!r} is not in nest_mjx.sensors.faults.FAULTS {tuple(FAULTS)}")
    from nest_mjx.sim.config import resolve_backend

    try:
        backend = resolve_backend(args.backend)  # recorded: the implementation that runs ("auto" resolved)
    except ValueError as err:
        parser.error(f"--backend {args.backend}: {err}")
    learned = {} if policy is None else {"stabiliser": policy_stabiliser(policy)}
    # Finished trials with an ETA on stderr (off with --quiet or where stderr is no terminal).
    with tqdm(total=len(plan), unit="trial", desc=args.controller if lander_name is None else f"{args.controller}, {lander_name}",
              file=sys.stderr, disable=True if args.quiet else None, dynamic_ncols=True) as bar:
        shown = {} if bar.disable else {"progress": bar.update}
        record = {} if recorded is None else {"trajectory_of": recorded}
        if mission:
            results, landing, env = _fly(parser, args, plan, learned.get("stabiliser", args.controller), degrade,
                                         lander_name, loaded_lander, shown | record)
            task, sim = env.task, env.sim
        else:
            sim = simulator(args.sensors, args.fault, args.warmup, args.backend)
            results, landing = trials.run_trials(args.controller, plan.wind_speed, plan.wind_direction_deg, plan.seeds,
                                                 warmup_s=args.warmup, scored_s=duration, sim=sim, **learned, **record,
                                                 **shown), None
    wall_s = time.perf_counter() - start

    metrics, nonfinite = report.trial_metrics(results)
    records = report.trial_records(plan, metrics, args.controller, duration, args.sensors, landing)
    sensors = args.sensors if args.fault == "none" else f"{args.sensors}, fault {args.fault}"
    summary = report.sea_state_summary(plan, metrics, nonfinite, landing)
    spec = ("the paper's 15 conditions" if args.trials == "paper"
            else f"{args.trials} random per sea state, directions {directions[0]:g}..{directions[1]:g} deg")
    if mission:
        note = LANDER_NOTES.get(lander_name, lander_path)
        default = "; the default: weights/lander.npz is absent" if args.lander is None and lander_path is None else ""
        print(f"controller {args.controller}, lander {lander_name} ({note}{default}), degrade {degrade}, "
              f"sensors {sensors}: {len(plan)} trials ({spec}), seeds {plan.seeds[0]}..{plan.seeds[-1]}, "
              f"warmup {args.warmup:g} s, then the mission on landing task v{task.version}; cells are ours (paper)\n")
    else:
        print(f"controller {args.controller}, sensors {sensors}: {len(plan)} trials ({spec}), "
              f"seeds {plan.seeds[0]}..{plan.seeds[-1]}, warmup {args.warmup:g} s, scored {duration:g} s; "
              "cells are ours (paper)\n")
    if args.trials == "paper":
        print(report.format_trial_table(records, paper_trials()) + "\n")
    print(report.format_summary_table(summary, report.paper_sea_state_means()))
    if mission:
        print("\noutcomes of the finite trials per sea state:\n\n" + report.format_outcome_table(summary))
    if args.trials != "paper":
        print("\nby quadrant (direction the waves travel toward, counter-clockwise from the bow; beam stbd = "
              "waves from starboard), mean ± 95 % CI:\n\n" + report.format_quadrant_table(summary))
    if summary["nonfinite_trials"]:
        print(f"\nn/f: the physics went non-finite in {summary['nonfinite_trials']} trial(s); left out of the means")
    print(f"\nwall time: {wall_s:.1f} s for {len(plan)} trials in one parallel run (import and compilation included), "
          f"MJX backend {backend}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            run = {"controller": args.controller, "weights": weights if policy is not None else None,
                   "weights_sha256": weights_sha256,
                   "sensors": args.sensors, "fault": args.fault,
                   "trials": args.trials, "directions_deg": None if args.trials == "paper" else list(directions),
                   "seed": args.seed, "warmup_s": args.warmup, "duration_s": duration, "backend": backend,
                   "commit": commit, "commit_dirty": dirty}
            if mission:
                run |= {"mission": "on", "lander": lander_name, "lander_weights": lander_path,
                        "lander_weights_sha256": lander_sha256,
                        "degrade": degrade, "task": task.record()}
            f.write(report.to_json(records, summary, run) + "\n")
        print(f"wrote {args.json}")
    if recorded is not None:
        return _record(args, sim, results["trajectory"], records[recorded] | {"seed": int(plan.seeds[recorded])})
    return 0


def _check_mode(parser: OneLineParser, args: argparse.Namespace, mission: bool) -> None:
    """One-line errors for flags of the other mode (the mission's lander and degradation; the stabiliser-only
    window's duration and recording)."""
    if not mission and (args.lander is not None or args.degrade is not None):
        parser.error("--lander and --degrade fly the mission: drop --mission off")
    if mission and args.duration is not None:
        parser.error("--duration is the stabiliser-only window (add --mission off); the mission is scored from the "
                     "UAV's launch to its outcome")


def _lander(parser: OneLineParser, spec: str | None):
    """(name, weights path or None, learned lander or None) of `--lander` (None: weights/lander.npz where it
    exists, else classical), or a one-line error; a learned lander is loaded here, before jax is imported."""
    if spec is None:
        spec = DEFAULT_LANDER if os.path.isfile(DEFAULT_LANDER) else "classical"
    if spec in REFERENCE_LANDERS:
        return spec, None, None
    if not os.path.isfile(spec):
        parser.error(f"--lander {spec!r}: expected {' or '.join(REFERENCE_LANDERS)} or a learned lander's .npz file")
    import agents.inference as inference

    load = getattr(inference, "load_lander", None)
    if load is None:
        parser.error(f"--lander {spec!r}: learned lander not available yet (agents.inference has no load_lander)")
    try:
        lander = load(spec)
    except ImportError as err:
        parser.error(f"--lander {spec!r}: learned lander not available yet ({_first_line(err)})")
    except (OSError, ValueError) as err:
        parser.error(f"cannot use --lander {spec!r}: {_first_line(err)}")
    return "learned", spec, lander


def _first_line(err: BaseException) -> str:
    return (str(err).splitlines() or [type(err).__name__])[0]


def learned_lander(lander):
    """A loaded learned lander as the mission's lander (`nest_mjx.evaluation.mission.Lander`): the object itself where
    it has `init(n)` and `act(obs, memory)`, else its greedy JAX lander (`agents.jax_policy.JaxLander`, its memory
    carried). The only place the lander's agents code meets nest_mjx; AttributeError or ImportError where it is neither."""
    if all(callable(getattr(lander, name, None)) for name in ("init", "act")):
        return lander
    from agents.jax_policy import JaxLander

    return JaxLander(lander)


def _fly(parser: OneLineParser, args: argparse.Namespace, plan: report.TrialPlan, stabiliser, degrade: str,
         lander_name: str, learned, extra: dict):
    """Every trial's mission in one `run_missions` call (`extra`: its progress and recording arguments): (its results,
    the `report.Landing`, the env that flew it)."""
    from nest_mjx.evaluation import mission

    if degrade not in mission.DEGRADE_MODALITY:
        parser.error(f"--degrade {degrade!r} is not in nest_mjx.evaluation.mission.DEGRADE_MODALITY "
                     f"{tuple(mission.DEGRADE_MODALITY)}")
    from nest_mjx.sensors.suite import with_fault

    env = mission.mission_env(stabiliser, with_fault(args.sensors, args.fault, args.warmup), degrade, args.warmup,
                              backend=args.backend)
    if learned is None:
        lander = mission.reference_lander(lander_name, env)
    else:
        try:
            lander = learned_lander(learned)
        except (AttributeError, ImportError, KeyError, TypeError) as err:
            parser.error("--lander: the learned lander is no lander (init(n), act(obs, memory)) nor one "
                         f"agents.jax_policy.JaxLander runs: {_first_line(err)}")
    results = mission.run_missions(env, lander, plan.wind_speed, plan.wind_direction_deg, plan.seeds, **extra)
    landing = report.Landing(
        outcome=mission.outcome_names(results["outcome"], results["nonfinite"]),
        center_distance_m=results["center_distance_m"], time_s=results["time_s"], window_s=results["window_s"],
        touchdown_mps=results["touchdown_mps"], settle=results["settle"],
        lander=lander_name, degrade=degrade, task_version=env.task.version,
    )
    return results, landing, env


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
