"""Reproducible tuning of the baselines (pid, feedforward, pid_ff) on seas the evaluation never sees.

    python bench/tune_baselines.py --grid full --write   # the tuning (GPU, ~3 min on one H100): writes the defaults
    python bench/tune_baselines.py --grid cpu            # the check (CPU, ~6 min): do the shipped defaults still win?

Tuning seas: U10 = 2, 4, 6 m/s, each toward eight directions over the full circle
(15 + 45 k deg), one seed per sea from 10**6 on (the evaluation uses seeds 0..14 for the
paper's trials and base + 0..3N-1, base 0, for `--trials N`). Each trial runs unscored for
WARMUP_S, the evaluation's own warm-up from sensor power-on, and is scored over SCORED_S
(ground-truth tilts, `rollout_metrics`). The score of a gain set is the mean over the three
sea states of (mean Nest tilt / mean deck tilt) over that sea state's seas, so calm counts
as much as rough; lower is better. A set scores inf if its physics went non-finite on any
sea, or if its commands chatter there: an rms step-to-step change of the [-1, 1] rate
command above CHATTER_MAX (0.3; the shipped SAC policy's worst tuning sea is 0.25, the old
PID's 0.21, a derivative gain past the rate loop's stability limit 0.9-1.3).

`--grid full` runs every point of FULL_GRIDS on all 24 seas, gains riding along as
per-env params (one vmapped rollout per controller, grid points x seas envs: 18,000 envs of
80 s in all); it writes every point's score to bench/results/tune-baselines/full.{md,json}
(`--out` elsewhere) and, with `--write`, the winners to `nest_mjx/control/tuned_gains.json`
("provisional": false), where the baselines' defaults come from. The grid must bracket the
optimum: a winner on the first or last value of an axis is flagged, except at a stated
physical bound (PHYSICAL_BOUNDS: a zero gain), and then nothing is written (widen the grid
and rerun, exit status 3). A winner whose grid neighbour is disqualified is noted: there the
chatter limit, not the grid, bounds it.

`--grid cpu` runs the shipped defaults and their immediate neighbours in the full grid
along each gain axis (a star: at most 1 + 2 x gains points per controller) on CPU_SEAS,
six of the 24 tuning seas (two opposite directions per sea state), with the same horizon
and score. It exits 1 unless the defaults win every controller's reduced grid, where a
neighbour ahead by less than twice the paired standard error over those six seas counts as
a tie (`--strict`: any loss fails); and when full.json is there, it prints how far its
per-sea Nest tilts are from the full run's for the same points, and a point the full run
disqualified (chatter or non-finite on any of the 24 seas) stays disqualified.
"""

from __future__ import annotations

import argparse
import datetime
import itertools
import json
import math
import os
import pathlib
import re
import subprocess
import sys
import time
from typing import Any

import numpy as np

from nest_mjx.sensors.settling import WARMUP_S  # numpy only: scored from where the evaluation scores

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "tune-baselines"
TUNED_JSON = ROOT / "nest_mjx" / "control" / "tuned_gains.json"
FULL_COMMAND = "python bench/tune_baselines.py --grid full --write"

WINDS = (2.0, 4.0, 6.0)
DIRECTIONS = tuple(15.0 + 45.0 * k for k in range(8))
TUNING_SEED = 10**6  # sea j of SEAS gets seed TUNING_SEED + j
#: (wind, direction, seed) of every tuning sea, wind-major.
SEAS: tuple[tuple[float, float, int], ...] = tuple(
    (w, d, TUNING_SEED + j) for j, (w, d) in enumerate(itertools.product(WINDS, DIRECTIONS))
)
#: The CPU check's seas: at each sea state two opposite directions, a different pair each.
CPU_SEAS: tuple[int, ...] = tuple(i * len(DIRECTIONS) + k for i in range(len(WINDS)) for k in (i, i + len(DIRECTIONS) // 2))
SCORED_S = 40.0

#: The full grids, axis by axis, geometric in the loop gains (x sqrt 2 in pid's kp, x 2 elsewhere).
#: Chosen from CPU sweeps on the CPU seas: pid's kp stops helping at 90-128 and is unstable or
#: chatters from 180 (256 without damping); kd keeps helping until it chatters (12.8); feedforward's
#: feedback peaks near 16 and its track near 0.2; pid_ff's ff and both ki are flat (within
#: 0.7-1.3 and 0-4), so those axes reach well past the flat part. The first full run (H200,
#: session 7) put pid's ki and feedforward's feedback on their top values (16, 64): those axes
#: now go one step further (64, 128).
FULL_GRIDS: dict[str, dict[str, list[float]]] = {
    "pid": {
        "kp": [16.0, 22.0, 32.0, 45.0, 64.0, 90.0, 128.0, 180.0],
        "ki": [0.0, 1.0, 4.0, 16.0, 64.0],
        "kd": [0.0, 0.4, 0.8, 1.6, 3.2, 6.4, 12.8],
    },
    "feedforward": {
        "lead": [0.0, 0.03, 0.065, 0.1, 0.14],
        "track": [0.0, 0.1, 0.2, 0.4, 0.8],
        "feedback": [4.0, 8.0, 16.0, 32.0, 64.0, 128.0],
    },
    "pid_ff": {
        "kp": [16.0, 32.0, 64.0, 128.0],
        "ki": [0.0, 1.0, 4.0, 16.0],
        "kd": [0.0, 1.6, 3.2, 6.4, 12.8],
        "ff": [0.4, 0.7, 1.0, 1.3],
    },
}
#: Grid edges that are physical bounds, where a winner is allowed: a zero gain switches its term
#: off (a negative integral or derivative gain, lead or tracking would act against the loop).
PHYSICAL_BOUNDS: dict[str, dict[str, float]] = {
    "pid": {"ki": 0.0, "kd": 0.0},
    "feedforward": {"lead": 0.0, "track": 0.0},
    "pid_ff": {"ki": 0.0, "kd": 0.0},
}
CONTROLLERS = tuple(FULL_GRIDS)
#: Largest rms step-to-step change of the [-1, 1] rate command on any tuning sea for a gain set to
#: count: above it the loop chatters (a derivative gain past the rate loop's stability limit
#: bangs the command between its bounds at the control rate, which scores well in simulation
#: and would wear out real leg drivers).
CHATTER_MAX = 0.3


def full_points(controller: str) -> list[tuple[float, ...]]:
    """Every point of a controller's full grid, in `itertools.product` order of its axes."""
    return list(itertools.product(*FULL_GRIDS[controller].values()))


def reduced_points(grid: dict[str, list[float]], defaults: dict[str, float]) -> list[tuple[float, ...]]:
    """The defaults, then each axis's grid neighbours of the default (the grid point below and above it), others fixed.

    A default off the grid (a provisional value) gets the nearest grid values on each side.
    """
    centre = tuple(float(defaults[k]) for k in grid)
    points = [centre]
    for axis, (name, values) in enumerate(grid.items()):
        value = centre[axis]
        below = [v for v in values if v < value]
        above = [v for v in values if v > value]
        for v in ([below[-1]] if below else []) + ([above[0]] if above else []):
            point = centre[:axis] + (float(v),) + centre[axis + 1 :]
            if point not in points:
                points.append(point)
    return points


def edge_report(
    grid: dict[str, list[float]], winner: dict[str, float], bounds: dict[str, float]
) -> tuple[list[str], list[str]]:
    """(flags, notes): axes where the winner sits on the grid's first or last value; notes where that is a physical bound."""
    flags, notes = [], []
    for name, values in grid.items():
        value = winner[name]
        if value not in (min(values), max(values)):
            continue
        side = "lowest" if value == min(values) else "highest"
        if name in bounds and value == bounds[name]:
            notes.append(f"{name} = {value:g} is the grid's {side} value, at the physical bound {name} = {bounds[name]:g}")
        else:
            flags.append(f"{name} = {value:g} is the grid's {side} value: the grid does not bracket the optimum")
    return flags, notes


def constraint_notes(
    grid: dict[str, list[float]], points: list[tuple[float, ...]], score: np.ndarray, best: int
) -> list[str]:
    """Axes along which the winner's grid neighbour is disqualified (inf: chatter or non-finite): a bounding constraint."""
    index = {p: i for i, p in enumerate(points)}
    notes = []
    for axis, (name, values) in enumerate(grid.items()):
        k = values.index(points[best][axis])
        for j in (k - 1, k + 1):
            if 0 <= j < len(values):
                neighbour = points[best][:axis] + (values[j],) + points[best][axis + 1 :]
                if neighbour in index and not np.isfinite(score[index[neighbour]]):
                    notes.append(f"{name} = {values[k]:g}: its neighbour {name} = {values[j]:g} is disqualified "
                                 f"(chatter above CHATTER_MAX = {CHATTER_MAX:g} or non-finite)")
    return notes


def scores(
    nest: np.ndarray, deck: np.ndarray, nonfinite: np.ndarray, sea_winds: np.ndarray, command_change: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """Per point: the score, and per sea state the mean Nest and deck tilts (nan where no sea has that wind).

    `nest`, `deck` (deg), `nonfinite` and `command_change` (rms step change of the rate command)
    are (points, seas); `sea_winds` (seas,) the U10 of each sea. A point that went non-finite on
    any sea, or whose commands chatter (`command_change` above CHATTER_MAX on any sea), scores inf.
    """
    present = [w for w in WINDS if np.any(sea_winds == w)]
    per_wind = lambda x: np.stack([x[:, sea_winds == w].mean(1) if w in present else np.full(len(x), np.nan)  # noqa: E731
                                   for w in WINDS], 1)
    nest_w, deck_w = per_wind(nest), per_wind(deck)
    cols = [WINDS.index(w) for w in present]
    chatter = np.zeros(len(nest)) if command_change is None else command_change.max(1)
    bad = nonfinite.any(1) | (chatter > CHATTER_MAX)
    score = np.where(bad, np.inf, (nest_w[:, cols] / deck_w[:, cols]).mean(1))
    return {"score": score, "nest": nest_w, "deck": deck_w, "nonfinite": nonfinite.sum(1), "chatter": chatter}


def evaluate(
    controller: str, points: list[tuple[float, ...]], seas: list[int], chunk: int,
    warmup_s: float | None = None, scored_s: float | None = None,
) -> dict[str, np.ndarray]:
    """Every point on every sea (one vmapped rollout per chunk of points x seas envs): scores and per-sea-state tilts.

    `seas` index SEAS; the horizon is WARMUP_S + SCORED_S unless given.
    """
    import jax
    import jax.numpy as jnp

    from nest_mjx.control.stabilisers import GAINS_TYPES, baseline
    from nest_mjx.evaluation.trials import default_simulator, rollout_metrics_jit, sea_states

    warmup_s = WARMUP_S if warmup_s is None else warmup_s
    scored_s = SCORED_S if scored_s is None else scored_s
    sim = default_simulator()
    stabiliser, _, memory = baseline(controller, sim)
    dt = sim.config.control_dt
    table = np.array(points, np.float32)  # (P, gains)
    sea_rows = np.array([SEAS[j] for j in seas], np.float64)  # (S, 3)
    n = len(points) * len(seas)
    env_point, env_sea = np.repeat(np.arange(len(points)), len(seas)), np.tile(np.arange(len(seas)), len(points))
    chunk = min(chunk, n)
    padded = np.arange(-(-n // chunk) * chunk) % n  # whole chunks: one compiled shape
    outs = []
    for start in range(0, padded.size, chunk):
        idx = padded[start : start + chunk]
        params = GAINS_TYPES[controller](*(jnp.asarray(table[env_point[idx], i]) for i in range(table.shape[1])))
        rows = sea_rows[env_sea[idx]]
        sea = sea_states(rows[:, 0], rows[:, 1], rows[:, 2].astype(np.int64))
        out = rollout_metrics_jit(sim, stabiliser, params, memory, sea, round(warmup_s / dt), round(scored_s / dt),
                                  per_env_params=True)
        outs.append(jax.device_get(out))
    out = {k: np.concatenate([o[k] for o in outs])[:n].reshape(len(points), len(seas)) for k in outs[0]}
    result = scores(np.degrees(out["mean_nest_tilt"]), np.degrees(out["mean_deck_tilt"]), out["nonfinite"], sea_rows[:, 0],
                    out["command_change_rms"])
    result["nest_per_sea"] = np.degrees(out["mean_nest_tilt"])
    result["deck_per_sea"] = np.degrees(out["mean_deck_tilt"])
    return result


def _commit() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True,
                               text=True, check=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return os.environ.get("NEST_MJX_COMMIT", "unknown (no git)")
    return head + (" (working tree modified)" if dirty else "")


def _device() -> str:
    import jax

    d = jax.devices()[0]
    return f"{d.platform}: {getattr(d, 'device_kind', d)} (jax {jax.__version__}, {jax.device_count()} device(s))"


def best_point(grid: dict[str, list[float]], points: list[tuple[float, ...]], score: np.ndarray) -> tuple[int, dict[str, float]]:
    """The lowest score's index and gains by name (a tie goes to the first point in grid order)."""
    best = int(np.argmin(score))
    return best, dict(zip(grid, (float(v) for v in points[best])))


def _winner(controller: str, points: list[tuple[float, ...]], result: dict[str, np.ndarray]) -> dict[str, Any]:
    best, gains = best_point(FULL_GRIDS[controller], points, result["score"])
    return {"index": best, "gains": gains, "score": float(result["score"][best]),
            "nest_tilt_deg": dict(zip(("calm", "moderate", "rough"), map(float, result["nest"][best])))}


def _table(controller: str, points: list[tuple[float, ...]], result: dict[str, np.ndarray], mark: int | None) -> str:
    names = list(FULL_GRIDS[controller])
    head = ("| rank | " + " | ".join(names) + " | score | Nest calm / mod / rough (deg) | deck calm / mod / rough (deg)"
            " | command change rms (worst sea) | n/f seas |")
    lines = [head, "|" + "---:|" * (len(names) + 6)]
    for rank, i in enumerate(np.argsort(result["score"], kind="stable"), 1):
        gains = " | ".join(f"{v:g}" for v in points[i])
        nest = " / ".join(f"{v:.3f}" for v in result["nest"][i])
        deck = " / ".join(f"{v:.3f}" for v in result["deck"][i])
        star = " (winner)" if i == mark else ""
        lines.append(f"| {rank}{star} | {gains} | {result['score'][i]:.4f} | {nest} | {deck} | {result['chatter'][i]:.3f} "
                     f"| {result['nonfinite'][i]} |")
    return "\n".join(lines)


def run_full(controllers: list[str], chunk: int, write: bool, command: str, out: pathlib.Path = RESULTS) -> int:
    """The full grid of each controller; table under RESULTS; with `write`, the winners into TUNED_JSON."""
    record: dict[str, Any] = {
        "command": command, "commit": _commit(), "device": _device(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "seas": {"winds_mps": list(WINDS), "directions_deg": list(DIRECTIONS), "first_seed": TUNING_SEED,
                 "count": len(SEAS)},
        "warmup_s": WARMUP_S, "scored_s": SCORED_S, "controllers": {},
    }
    md = [f"# Baseline tuning, full grid\n\ncommand `{command}`; commit {record['commit']}; {record['device']}; "
          f"{record['date']}\n\nseas: U10 {', '.join(f'{w:g}' for w in WINDS)} m/s x directions "
          f"{', '.join(f'{d:g}' for d in DIRECTIONS)} deg, seeds {min(x[2] for x in SEAS)}..{max(x[2] for x in SEAS)}; "
          f"{WARMUP_S:g} s warm-up, {SCORED_S:g} s scored; score = mean over sea states of mean Nest / mean deck tilt\n"]
    flagged = False
    for controller in controllers:
        points = full_points(controller)
        start = time.perf_counter()
        result = evaluate(controller, points, list(range(len(SEAS))), chunk)
        wall = time.perf_counter() - start
        win = _winner(controller, points, result)
        flags, notes = edge_report(FULL_GRIDS[controller], win["gains"], PHYSICAL_BOUNDS[controller])
        notes += constraint_notes(FULL_GRIDS[controller], points, result["score"], win["index"])
        if not np.isfinite(win["score"]):
            flags.append("every grid point is disqualified (non-finite or chattering)")
        flagged |= bool(flags)
        record["controllers"][controller] = {
            "grid": FULL_GRIDS[controller], "physical_bounds": PHYSICAL_BOUNDS[controller], "winner": win,
            "edge_flags": flags, "edge_notes": notes, "wall_s": round(wall, 1),
            "points": [list(p) for p in points], "score": [float(s) for s in result["score"]],
            "nest_tilt_deg": result["nest"].round(5).tolist(), "deck_tilt_deg": result["deck"].round(5).tolist(),
            "nonfinite_seas": result["nonfinite"].tolist(), "command_change_rms_worst": result["chatter"].round(4).tolist(),
            "nest_tilt_per_sea_deg": result["nest_per_sea"].round(5).tolist(),
            "deck_tilt_per_sea_deg": result["deck_per_sea"].round(5).tolist(),
        }
        summary = ", ".join(f"{k}={v:g}" for k, v in win["gains"].items())
        print(f"{controller}: {len(points)} points x {len(SEAS)} seas = {len(points) * len(SEAS)} envs in {wall:.0f} s; "
              f"winner {summary}, score {win['score']:.4f}", flush=True)
        for line in flags:
            print(f"  EDGE: {line}")
        for line in notes:
            print(f"  note: {line}")
        md.append(f"## {controller}: winner {summary}, score {win['score']:.4f} ({len(points)} points, {wall:.0f} s)\n")
        md += [f"- EDGE: {line}" for line in flags] + [f"- note: {line}" for line in notes]
        md.append("\n" + _table(controller, points, result, win["index"]) + "\n")
    out.mkdir(parents=True, exist_ok=True)
    (out / "full.md").write_text("\n".join(md) + "\n", encoding="utf-8")
    (out / "full.json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {out / 'full.md'} and {out / 'full.json'}")
    if not write:
        return 0
    if flagged:
        print(f"not writing {TUNED_JSON}: a winner sits on a grid edge that is no physical bound (widen FULL_GRIDS)")
        return 3
    if set(controllers) != set(CONTROLLERS):
        print(f"not writing {TUNED_JSON}: --write needs every controller {CONTROLLERS} in one run")
        return 2
    tuned = {
        "provisional": False,
        "command": command,
        "commit": record["commit"],
        "device": record["device"],
        "date": record["date"],
        "table": os.path.relpath(out / "full.md", ROOT),
        "seas": record["seas"], "warmup_s": WARMUP_S, "scored_s": SCORED_S,
        "gains": {c: record["controllers"][c]["winner"]["gains"] for c in CONTROLLERS},
        "score": {c: round(record["controllers"][c]["winner"]["score"], 5) for c in CONTROLLERS},
        "grid": {c: FULL_GRIDS[c] for c in CONTROLLERS},
    }
    text = json.dumps(tuned, indent=2)
    text = re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + ", ".join(x.strip() for x in m.group(1).split(",")) + "]", text)
    TUNED_JSON.write_text(text + "\n", encoding="utf-8")
    print(f"wrote {TUNED_JSON}")
    return 0


def _full_record(controller: str) -> dict[str, Any] | None:
    """The committed full grid's record of `controller` (bench/results/tune-baselines/full.json), if there."""
    path = RESULTS / "full.json"
    if not path.exists():
        return None
    return json.loads(path.read_text(encoding="utf-8"))["controllers"].get(controller)


def _compare_with_full(
    full: dict[str, Any] | None, points: list[tuple[float, ...]], result: dict[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Print how far this run's per-sea tilts are from the full grid's for the same points and seas; return, per
    point, whether the full grid disqualified it (chatter or non-finite on any of its seas, most of which the CPU
    check does not run) and its worst command change there (nan where the full grid lacks the point)."""
    disqualified, worst = np.zeros(len(points), bool), np.full(len(points), np.nan)
    if full is None:
        return disqualified, worst
    index = {tuple(p): i for i, p in enumerate(full["points"])}
    shared = [(i, index[p]) for i, p in enumerate(points) if p in index]
    if not shared:
        print("  (no point in common with the full grid's record)")
        return disqualified, worst
    mine = np.array([result["nest_per_sea"][i] for i, _ in shared])
    theirs = np.array([[full["nest_tilt_per_sea_deg"][j][s] for s in CPU_SEAS] for _, j in shared])
    print(f"  against {(RESULTS / 'full.json').relative_to(ROOT)} ({len(shared)} points x {len(CPU_SEAS)} seas): "
          f"Nest tilt differs by at most {np.abs(mine - theirs).max():.4f} deg")
    for i, j in shared:
        disqualified[i], worst[i] = not math.isfinite(full["score"][j]), full["command_change_rms_worst"][j]
    return disqualified, worst


def verdict(
    nest: np.ndarray, deck: np.ndarray, sea_winds: np.ndarray, valid: np.ndarray | None = None
) -> list[tuple[int, float, float]]:
    """Every valid point that beats point 0: (index, score gain over point 0, its paired standard error), best first.

    From (points, seas) tilts: a point's score is a weighted sum over seas of nest / (its sea
    state's mean deck), so the per-sea differences against point 0 (the same seas, common
    random numbers) give the score difference and, from their spread, its standard error.
    `valid` (points,) leaves out disqualified points (chatter, non-finite); default all.
    """
    present = [w for w in WINDS if np.any(sea_winds == w)]
    weight = np.array([1.0 / (len(present) * np.sum(sea_winds == w)) for w in sea_winds])
    deck_w = np.stack([deck[:, sea_winds == w].mean(1) for w in sea_winds], 1)  # (points, seas)
    ratio = nest / deck_w
    out = []
    for i in range(1, len(ratio)):
        if valid is not None and not valid[i]:
            continue
        diff = ratio[0] - ratio[i]  # > 0 where point i does better
        gain = float(weight @ diff)
        if gain > 0:
            se = float(np.sqrt(np.sum(weight**2)) * np.std(diff, ddof=1)) if diff.size > 1 else math.inf
            out.append((i, gain, se))
    return sorted(out, key=lambda t: -t[1])


def run_cpu(controllers: list[str], chunk: int, strict: bool) -> int:
    """The reduced grid around the shipped defaults on CPU_SEAS: 0 if the defaults win (or only tie) everywhere.

    A neighbour that beats the defaults by less than twice its paired standard error over these
    seas is a tie at this sample size (printed as such); `strict` counts any loss. A neighbour the
    committed full grid disqualified stays disqualified: its chatter or non-finite state may be on
    a sea the check does not run.
    """
    from nest_mjx.control.stabilisers import GAINS_TYPES, tuned_gains_record

    record = tuned_gains_record()
    if record.get("provisional"):
        print(f"note: {TUNED_JSON.name} is provisional (not yet the full grid's winners: `{FULL_COMMAND}`)")
    print(f"device {_device()}; commit {_commit()}; seas (U10, direction, seed) {[SEAS[j] for j in CPU_SEAS]}; "
          f"{WARMUP_S:g} s warm-up, {SCORED_S:g} s scored", flush=True)
    failed = []
    sea_winds = np.array([SEAS[j][0] for j in CPU_SEAS])
    for controller in controllers:
        defaults = GAINS_TYPES[controller]()._asdict()
        points = reduced_points(FULL_GRIDS[controller], defaults)
        start = time.perf_counter()
        result = evaluate(controller, points, list(CPU_SEAS), chunk)
        names = list(FULL_GRIDS[controller])
        print(f"{controller}: {len(points)} points x {len(CPU_SEAS)} seas in {time.perf_counter() - start:.0f} s")
        for i in np.argsort(result["score"], kind="stable"):
            gains = ", ".join(f"{k}={v:g}" for k, v in zip(names, points[i]))
            nest = " / ".join(f"{v:.3f}" for v in result["nest"][i])
            print(f"  {'default ' if i == 0 else '        '}score {result['score'][i]:.4f}  {gains}  Nest (deg) {nest}")
        out_of_full, full_chatter = _compare_with_full(_full_record(controller), points, result)
        for i in np.flatnonzero(out_of_full & np.isfinite(result["score"])):
            gains = ", ".join(f"{k}={v:g}" for k, v in zip(names, points[i]) if v != points[0][names.index(k)])
            print(f"  {gains}: disqualified by the full grid (worst command change {full_chatter[i]:.3f} over its "
                  f"{len(SEAS)} seas, CHATTER_MAX {CHATTER_MAX:g}, or non-finite), not on these {len(CPU_SEAS)}")
        if not np.isfinite(result["score"][0]) or out_of_full[0]:
            print("  the defaults are disqualified (non-finite or chattering)")
            failed.append(controller)
            continue
        beaten = verdict(result["nest_per_sea"], result["deck_per_sea"], sea_winds, np.isfinite(result["score"]) & ~out_of_full)
        for i, gain, se in beaten:
            gains = ", ".join(f"{k}={v:g}" for k, v in zip(names, points[i]) if v != points[0][names.index(k)])
            kind = "a tie within the seas' noise" if gain < 2.0 * se else "significant"
            print(f"  {gains} beats the defaults by {gain:.4f} (paired standard error {se:.4f}): {kind}")
        if any(strict or gain >= 2.0 * se for _, gain, se in beaten):
            failed.append(controller)
        elif not beaten:
            print("  the defaults win")
    if failed:
        print(f"the shipped defaults do NOT win for {', '.join(failed)} on the reduced grid")
        return 1
    print("the shipped defaults win every reduced grid" + ("" if strict else " (ties within the noise allowed)"))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", choices=("full", "cpu"), required=True,
                        help="full: the whole grid on all tuning seas (GPU); cpu: defaults and their neighbours")
    parser.add_argument("--controller", nargs="+", default=list(CONTROLLERS), choices=CONTROLLERS)
    parser.add_argument("--write", action="store_true", help="--grid full: write the winners to tuned_gains.json")
    parser.add_argument("--chunk", type=int, default=0,
                        help="envs per rollout call (default: all at once on a GPU, 64 on the CPU: docs/xla_cpu_batch_hang.py)")
    parser.add_argument("--strict", action="store_true",
                        help="--grid cpu: fail on any neighbour that beats the defaults, a tie within the noise too")
    parser.add_argument("--out", type=pathlib.Path, default=RESULTS, help=f"--grid full: table folder (default {RESULTS.relative_to(ROOT)})")
    args = parser.parse_args(argv)
    if args.write and args.grid != "full":
        parser.error("--write needs --grid full: only the full grid's winners may become the defaults")
    import jax

    chunk = args.chunk or (64 if jax.default_backend() == "cpu" else 1 << 20)
    command = "python bench/tune_baselines.py " + " ".join(sys.argv[1:] if argv is None else argv)
    if args.grid == "full":
        return run_full(args.controller, chunk, args.write, command, args.out.resolve())
    return run_cpu(args.controller, chunk, args.strict)


if __name__ == "__main__":
    sys.exit(main())
