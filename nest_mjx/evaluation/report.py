"""Evaluation bookkeeping around `run_trials` and `run_missions`: which trials to run, per-trial records, sea-state
summaries, tables, JSON.

Pure numpy. Random trials draw their directions over the full circle by default
(`DIRECTION_RANGE_DEG`), and the summary bins them by quadrant (`QUADRANTS`): a direction
is where the waves travel toward, counter-clockwise from the bow (+x; 90 deg = toward
port), as in `waves.sea_state`; following seas [315, 45) deg, waves on the starboard beam
(from starboard, toward port) [45, 135), head seas [135, 225), waves on the port beam
[225, 315); each bin holds its lower edge, and directions are taken modulo 360.

A trial whose physics went non-finite keeps its row (its metrics become nan here, null in
JSON, `n/f` in tables) and is left out of every mean; the summary counts them.
Ours and the paper's values sit side by side as `ours (paper)`. The UAV columns (center
distance, time) and the landing figures come from a mission (`Landing`, eval.py's default):
per trial its outcome (`OUTCOMES`), center distance and time; per sea state the share
landed with its 95 % Wilson interval, every outcome's count, and the UAV columns' means
over the landed trials. Without a mission (`--mission off`) they are `—` and null.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from nest_mjx.evaluation.metrics import efficacy_pct, sea_state_masks, summarise, summarise_by_sea_state, wilson_interval
from nest_mjx.evaluation.paper import PAPER_LANDED_PCT, SEA_STATES, PaperTrial, paper_trials

METRICS: tuple[str, ...] = ("mean_deck_tilt_deg", "mean_nest_tilt_deg", "efficacy_pct", "below_1deg_pct")
UAV_METRICS: tuple[str, ...] = ("center_distance_m", "time_s")
#: How a landing ends, `nest_mjx.uav.outcome.LandingOutcome`'s names but FLYING, in its order (a test keeps them equal).
OUTCOMES: tuple[str, ...] = ("landed", "crashed_water", "crashed_hull", "crashed_touchdown", "lost", "timed_out")
# Our column -> (the paper's field, table header, decimals as printed in the paper).
_COLUMNS: dict[str, tuple[str, str, int]] = {
    "mean_deck_tilt_deg": ("mean_platform_tilt_deg", "Platform tilt (deg)", 3),
    "mean_nest_tilt_deg": ("mean_nest_tilt_deg", "Nest tilt (deg)", 3),
    "efficacy_pct": ("efficacy_pct", "Efficacy (%)", 2),
    "below_1deg_pct": ("below_1deg_pct", "Below 1 deg (%)", 2),
    "center_distance_m": ("center_distance_m", "Center dist (m)", 3),
    "time_s": ("time_s", "Time (s)", 2),
}
DIRECTION_RANGE_DEG: tuple[float, float] = (0.0, 360.0)  # random trials: the full circle
#: Quadrant -> (from, to) deg, half open [from, to), modulo 360; "following" wraps through 0.
QUADRANTS: dict[str, tuple[float, float]] = {
    "following": (315.0, 45.0),
    "beam_starboard": (45.0, 135.0),
    "head": (135.0, 225.0),
    "beam_port": (225.0, 315.0),
}
_QUADRANT_LABELS: dict[str, str] = {
    "following": "following", "beam_starboard": "beam stbd", "head": "head", "beam_port": "beam port",
}


@dataclass(frozen=True)
class Landing:
    """A mission's landings, per trial ((T,) each), and what flew them.

    `outcome`: an `OUTCOMES` name, None where the physics went non-finite; `center_distance_m`
    (at the settle check) and `time_s` (launch to first contact): nan where there was none;
    `window_s`: how long the mission's tilts were scored (launch to the outcome);
    `touchdown_mps` ((T, 2)): the speed relative to the pad at first contact, along its normal
    and across it (the task's limits: 1.0 and 0.5 m/s), nan where there was none; `settle` ((T, 2)):
    at the settle check, the feet touching the pad (of 4) and the UAV's tilt (rad), nan where there
    was none (a `crashed_touchdown` with touchdown speeds inside the limits failed one of them)."""

    outcome: Sequence[str | None]
    center_distance_m: np.ndarray
    time_s: np.ndarray
    window_s: np.ndarray
    touchdown_mps: np.ndarray
    settle: np.ndarray
    lander: str
    degrade: str
    task_version: int

    @property
    def landed(self) -> np.ndarray:
        """(T,) bool: the trial landed."""
        return np.array([o == "landed" for o in self.outcome], dtype=bool)


@dataclass(frozen=True)
class TrialPlan:
    """The trials of one evaluation, each a (T,) array: 1-based trial number, U10 (m/s), direction (deg), seed."""

    trial: np.ndarray
    wind_speed: np.ndarray
    wind_direction_deg: np.ndarray
    seeds: np.ndarray

    def __len__(self) -> int:
        return int(self.trial.size)


def paper_plan(base_seed: int) -> TrialPlan:
    """The paper's 15 conditions; trial i (0-based) gets seed base_seed + i, the same for every controller."""
    rows = paper_trials()
    return TrialPlan(
        trial=np.array([r.trial for r in rows]),
        wind_speed=np.array([r.wind_speed for r in rows]),
        wind_direction_deg=np.array([r.wind_direction_deg for r in rows]),
        seeds=base_seed + np.arange(len(rows)),
    )


def random_plan(
    per_sea_state: int, base_seed: int, directions_deg: tuple[float, float] = DIRECTION_RANGE_DEG
) -> TrialPlan:
    """`per_sea_state` trials at each of calm/moderate/rough, directions uniform in `directions_deg`, distinct seeds.

    Directions come from `numpy.random.default_rng(base_seed)`, so every controller sees the same
    seas (and a band (lo, hi) reuses the same draws scaled), recorded modulo 360 in [0, 360).
    """
    lo, hi = directions_deg
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi <= lo + 360.0):
        raise ValueError(f"directions_deg must be finite with low < high <= low + 360, got {directions_deg}")
    count = per_sea_state * len(SEA_STATES)
    drawn = np.random.default_rng(base_seed).uniform(lo, hi, size=count)
    return TrialPlan(
        trial=np.arange(1, count + 1),
        wind_speed=np.repeat(np.array(list(SEA_STATES.values())), per_sea_state),
        wind_direction_deg=_wrap_deg(drawn),
        seeds=base_seed + np.arange(count),
    )


def _wrap_deg(direction_deg: np.ndarray) -> np.ndarray:
    """Directions modulo 360 in [0, 360) (np.mod can round a tiny negative angle up to 360.0 itself)."""
    wrapped = np.mod(np.asarray(direction_deg, dtype=np.float64), 360.0)
    return np.where(wrapped >= 360.0, 0.0, wrapped)


def quadrant_masks(direction_deg: np.ndarray) -> dict[str, np.ndarray]:
    """Boolean mask per quadrant of `QUADRANTS`; every finite direction falls in exactly one."""
    d = _wrap_deg(direction_deg)
    return {
        name: (d >= lo) & (d < hi) if lo < hi else (d >= lo) | (d < hi)
        for name, (lo, hi) in QUADRANTS.items()
    }


def trial_metrics(results: Mapping[str, np.ndarray]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Per-trial metric columns (float64, efficacy computed from the mean tilts; nan where non-finite) and that mask."""
    nonfinite = np.asarray(results["nonfinite"], dtype=bool)
    deck = np.asarray(results["mean_deck_tilt_deg"], dtype=np.float64)
    nest = np.asarray(results["mean_nest_tilt_deg"], dtype=np.float64)
    columns = {
        "mean_deck_tilt_deg": deck,
        "mean_nest_tilt_deg": nest,
        "efficacy_pct": efficacy_pct(deck, nest),
        "below_1deg_pct": np.asarray(results["below_1deg_pct"], dtype=np.float64),
    }
    return {name: np.where(nonfinite, np.nan, v) for name, v in columns.items()}, nonfinite


def trial_records(
    plan: TrialPlan,
    metrics: Mapping[str, np.ndarray],
    controller: str,
    duration_s: float | None,
    sensors: str = "as-built",
    landing: Landing | None = None,
) -> list[dict[str, object]]:
    """One JSON-ready dict per trial (`duration_s` = the scored window, `sensors` the suite's name). UAV fields None
    without a `landing`; with one, they are filled (None where not measured, nan where non-finite), `duration_s` is
    each trial's scored mission window, and `outcome`, `task_version`, `lander` and `degrade` are added."""
    quadrant = np.full(len(plan), "", dtype=object)
    for name, mask in quadrant_masks(plan.wind_direction_deg).items():
        quadrant[mask] = name
    return [
        {
            "trial": int(plan.trial[i]),
            "wind_speed": float(plan.wind_speed[i]),
            "wind_direction_deg": float(plan.wind_direction_deg[i]),
            "quadrant": quadrant[i],
            "controller": controller,
            "sensors": sensors,
            "duration_s": float(duration_s) if landing is None else float(landing.window_s[i]),
            **{name: float(metrics[name][i]) for name in METRICS},
            **{name: None for name in UAV_METRICS},
            "landed": None,
        }
        | ({} if landing is None else _landing_fields(landing, i))
        for i in range(len(plan))
    ]


def _landing_fields(landing: Landing, i: int) -> dict[str, object]:
    outcome = landing.outcome[i]

    def measured(values: np.ndarray) -> float | None:
        value = float(values[i])
        return math.nan if outcome is None else (None if math.isnan(value) else value)

    feet = measured(landing.settle[:, 0])  # a count where measured
    return {
        "center_distance_m": measured(landing.center_distance_m),
        "time_s": measured(landing.time_s),
        "touchdown_vertical_mps": measured(landing.touchdown_mps[:, 0]),
        "touchdown_horizontal_mps": measured(landing.touchdown_mps[:, 1]),
        "settle_feet_on_pad": feet if feet is None or math.isnan(feet) else int(feet),
        "settle_tilt_deg": measured(np.degrees(landing.settle[:, 1])),
        "landed": None if outcome is None else outcome == "landed",
        "outcome": outcome,
        "task_version": int(landing.task_version),
        "lander": landing.lander,
        "degrade": landing.degrade,
    }


def _group_summary(
    metrics: Mapping[str, np.ndarray], nonfinite: np.ndarray, masks: Mapping[str, np.ndarray], landing: Landing | None
) -> dict:
    """Per mask: trial counts and each metric's mean and 95 % CI half width over its finite trials; with a `landing`,
    the landings too (`_landing_summary`)."""
    stats = summarise_by_sea_state(metrics, {name: m & ~nonfinite for name, m in masks.items()})
    return {
        name: {
            "trials": int(mask.sum()),
            "nonfinite_trials": int((mask & nonfinite).sum()),
            **{m: {"mean": mean, "ci95_half_width": hw} for m, (mean, hw) in stats[name].items()},
            **({} if landing is None else _landing_summary(landing, mask & ~nonfinite)),
        }
        for name, mask in masks.items()
    }


def _landing_summary(landing: Landing, finite: np.ndarray) -> dict[str, object]:
    """Over the finite trials of a group: the share landed with its 95 % Wilson interval (%), every outcome's count,
    and the UAV columns' mean and 95 % CI half width over the landed trials."""
    landed = finite & landing.landed
    k, n = int(landed.sum()), int(finite.sum())
    lo, hi = wilson_interval(k, n)
    outcome = np.array([str(o) for o in landing.outcome], dtype=object)
    return {
        "success": {"landed": k, "trials": n, "rate_pct": 100.0 * k / n if n else math.nan,
                    "ci95_pct": [100.0 * lo, 100.0 * hi]},
        "outcomes": {o: int((finite & (outcome == o)).sum()) for o in OUTCOMES},
        **{
            col: dict(zip(("mean", "ci95_half_width"), summarise(np.asarray(values)[landed]), strict=True))
            for col, values in (("center_distance_m", landing.center_distance_m), ("time_s", landing.time_s))
        },
    }


def sea_state_summary(
    plan: TrialPlan, metrics: Mapping[str, np.ndarray], nonfinite: np.ndarray, landing: Landing | None = None
) -> dict[str, object]:
    """Per sea state, and per sea state and quadrant (`QUADRANTS`, empty ones included): trial counts
    and each metric's mean and 95 % CI half width over its finite trials; with a `landing`, the landings too."""
    masks = sea_state_masks(plan.wind_speed, SEA_STATES)
    quadrants = quadrant_masks(plan.wind_direction_deg)
    by_state = _group_summary(metrics, nonfinite, masks, landing)
    return {
        "nonfinite_trials": int(nonfinite.sum()),
        "sea_states": {name: {"wind_speed": SEA_STATES[name], **s} for name, s in by_state.items()},
        "quadrants": {
            name: {
                q: {"direction_deg": list(QUADRANTS[q]), **s}
                for q, s in _group_summary(metrics, nonfinite, {q: mask & quadrants[q] for q in QUADRANTS},
                                           landing).items()
            }
            for name, mask in masks.items()
        },
    }


def paper_sea_state_means() -> dict[str, dict[str, float]]:
    """The paper's per-sea-state means, keyed by our column names (`mean_deck_tilt_deg` = its platform tilt)."""
    rows = paper_trials()
    masks = sea_state_masks(np.array([r.wind_speed for r in rows]), SEA_STATES)
    return {
        name: {col: float(np.mean([getattr(r, field) for r in rows], where=mask)) for col, (field, _, _) in _COLUMNS.items()}
        for name, mask in masks.items()
    }


def _number(value: float | None, decimals: int) -> str:
    if value is None:
        return "—"
    return f"{value:.{decimals}f}" if math.isfinite(value) else "n/f"


def _cell(ours: float | None, paper: float, decimals: int, half_width: float = math.nan) -> str:
    spread = f" ± {half_width:.{decimals}f}" if math.isfinite(half_width) else ""
    return f"{_number(ours, decimals)}{spread} ({paper:.{decimals}f})"


def _render(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    widths = [max([len(h), *(len(r[j]) for r in rows)]) for j, h in enumerate(header)]
    lines = [header, ["-" * w for w in widths], *rows]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in lines)


def format_trial_table(records: Sequence[Mapping[str, object]], paper: Sequence[PaperTrial]) -> str:
    """The paper's Table 1 layout, every cell `ours (paper)`; records and paper rows in the same trial order.
    A mission's records (with an `outcome`) add the outcome column (the paper's trials all landed)."""
    if len(records) != len(paper):
        raise ValueError(f"{len(records)} records for {len(paper)} paper trials")
    mission = bool(records) and "outcome" in records[0]
    header = ["Trial", "Wind (m/s)", "Dir (deg)", *(h for _, h, _ in _COLUMNS.values()), *(["Outcome"] * mission)]
    rows = [
        [
            str(rec["trial"]),
            f"{rec['wind_speed']:.1f}",
            f"{rec['wind_direction_deg']:.1f}",
            *(_cell(rec[col], getattr(p, field), dec) for col, (field, _, dec) in _COLUMNS.items()),
            *([f"{rec['outcome'] or 'n/f'} (landed)"] if mission else []),
        ]
        for rec, p in zip(records, paper, strict=True)
    ]
    return _render(header, rows) + (f"\n{MISSION_FOOTNOTE}" if mission else "") + f"\n{CALIBRATION_FOOTNOTE}"


#: The line under every table with a `±`: what the spread is.
CI_FOOTNOTE = "± = half-width of the 95 % confidence interval of the mean (Student t over the finite trials)"
#: The line under every table with the paper's deck tilts beside ours: that agreement was fitted, not predicted.
CALIBRATION_FOOTNOTE = ("platform (deck) tilt: the hull size, the pressure decay and the fetch law were fitted to the "
                        "paper's deck tilts (README, Calibration), so agreement there is by construction")
#: The line under every table of a mission: what its windows and rates are.
MISSION_FOOTNOTE = ("mission: the tilt columns from the UAV's launch to its outcome (2 s after touchdown on a landing), "
                    "sampled at every 10 Hz decision; per sea state, Center dist and Time are means over the landed "
                    "trials, Landed their share of the finite trials [95 % Wilson interval]")


def format_summary_table(summary: Mapping[str, object], paper_means: Mapping[str, Mapping[str, float]]) -> str:
    """Per sea state `mean ± CI half width (paper's mean)` for every column; `—` for the UAV columns without a
    mission, whose summary adds the share landed (`rate [Wilson interval] (paper's)`); footnote lines say what
    `±` and `(...)` are."""
    mission = any("success" in s for s in summary["sea_states"].values())
    header = ["Sea state", "Wind (m/s)", "Trials", *(h for _, h, _ in _COLUMNS.values()), *(["Landed (%)"] * mission)]
    rows = []
    for name, s in summary["sea_states"].items():
        trials = f"{s['trials']}" + (f" ({s['nonfinite_trials']} n/f)" if s["nonfinite_trials"] else "")
        cells = [
            _cell(s[col]["mean"], paper_means[name][col], dec, s[col]["ci95_half_width"])
            if col in s and (col in METRICS or s["success"]["landed"])
            else _cell(None, paper_means[name][col], dec)
            for col, (_, _, dec) in _COLUMNS.items()
        ]
        if mission:
            rate, (lo, hi) = s["success"]["rate_pct"], s["success"]["ci95_pct"]
            span = f" [{lo:.1f}, {hi:.1f}]" if math.isfinite(lo) else ""
            cells.append(f"{_number(rate, 1)}{span} ({PAPER_LANDED_PCT:.0f})")
        rows.append([name, f"{s['wind_speed']:.1f}", trials, *cells])
    return (_render(header, rows) + f"\n{CI_FOOTNOTE}; (x) = the paper's mean of its 5 trials"
            + (f"\n{MISSION_FOOTNOTE}" if mission else "") + f"\n{CALIBRATION_FOOTNOTE}")


#: What each outcome means (`nest_mjx.uav.outcome`, task v1), under the outcome table.
OUTCOME_FOOTNOTE = ("crashed_water: a check point under the sea; crashed_hull: inside the hull's box; crashed_touchdown: "
                    "first contact too fast, or not on the pad and upright 2 s after it; lost: the marker out of every "
                    "sensor's view over 5 s or the UAV over 20 m from the pad; timed_out: no contact within 90 s")


def format_outcome_table(summary: Mapping[str, object]) -> str:
    """Per sea state of a mission: how many finite trials ended in each outcome (`OUTCOMES`), and the non-finite."""
    header = ["Sea state", "Trials", *OUTCOMES, "n/f"]
    rows = [
        [name, str(s["trials"]), *(str(s["outcomes"][o]) for o in OUTCOMES), str(s["nonfinite_trials"])]
        for name, s in summary["sea_states"].items()
    ]
    return _render(header, rows) + f"\n{OUTCOME_FOOTNOTE}"


#: The quadrant table's columns: (metric, header, decimals).
_QUADRANT_COLUMNS: tuple[tuple[str, str, int], ...] = (
    ("mean_deck_tilt_deg", "Platform tilt (deg)", 3),
    ("mean_nest_tilt_deg", "Nest tilt (deg)", 3),
    ("efficacy_pct", "Efficacy (%)", 2),
)


def format_quadrant_table(summary: Mapping[str, object]) -> str:
    """Per sea state and quadrant with trials: `mean ± CI half width` of the tilts and efficacy (no paper values:
    the paper's trials are all following to beam seas from starboard); a footnote line says what `±` is."""
    header = ["Sea state", "Quadrant", "Dir (deg)", "Trials", *(h for _, h, _ in _QUADRANT_COLUMNS)]
    rows = []
    for name, quadrants in summary["quadrants"].items():
        for q, s in quadrants.items():
            if not s["trials"]:
                continue
            trials = f"{s['trials']}" + (f" ({s['nonfinite_trials']} n/f)" if s["nonfinite_trials"] else "")
            lo, hi = s["direction_deg"]
            cells = []
            for col, _, dec in _QUADRANT_COLUMNS:
                hw = s[col]["ci95_half_width"]
                cells.append(_number(s[col]["mean"], dec) + (f" ± {hw:.{dec}f}" if math.isfinite(hw) else ""))
            rows.append([name, _QUADRANT_LABELS[q], f"{lo:g}-{hi:g}", trials, *cells])
    return _render(header, rows) + f"\n{CI_FOOTNOTE}"


def _jsonable(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value


def to_json(
    records: Sequence[Mapping[str, object]], summary: Mapping[str, object], run: Mapping[str, object] | None = None
) -> str:
    """`{"run": {...}, "trials": [...], "summary": {...}}` as strict JSON (nan and inf become null);
    `run`, the evaluation's settings (controller, sensor suite, ...), only where given."""
    doc = ({"run": dict(run)} if run is not None else {}) | {"trials": list(records), "summary": summary}
    return json.dumps(_jsonable(doc), indent=2, allow_nan=False)
