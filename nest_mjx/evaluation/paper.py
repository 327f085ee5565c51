"""The paper's Table 1 (15 landing trials, shipped as `nest_mjx/evaluation/data/paper_table1.csv`): loader and sea states.

The table's caption groups the trials: calm = trials 1-5 (U10 = 2 m/s), moderate = 6-10
(4 m/s), rough = 11-15 (6 m/s), each at wind directions 0, 22.5, 45, 67.5 and 90 deg
relative to the bow; every one landed (`PAPER_LANDED_PCT`). `SEA_STATES` mirrors `waves.PRESETS` (a test keeps them equal) so
that the evaluator's bookkeeping needs no jax import.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from importlib import resources

SEA_STATES: dict[str, float] = {"calm": 2.0, "moderate": 4.0, "rough": 6.0}
#: Every one of the paper's 15 trials landed ("the system achieved a 100% landing success rate"): its share per sea state.
PAPER_LANDED_PCT = 100.0


@dataclass(frozen=True)
class PaperTrial:
    """One row of the paper's Table 1 (tilts in deg, percentages in %, distance in m, time in s)."""

    trial: int
    wind_speed: float
    wind_direction_deg: float
    mean_platform_tilt_deg: float
    mean_nest_tilt_deg: float
    efficacy_pct: float
    below_1deg_pct: float
    center_distance_m: float
    time_s: float


def paper_trials() -> list[PaperTrial]:
    """The paper's 15 trials in table order."""
    text = resources.files("nest_mjx.evaluation").joinpath("data/paper_table1.csv").read_text(encoding="utf-8")
    return [
        PaperTrial(
            trial=int(row["trial"]),
            wind_speed=float(row["wind_speed_mps"]),
            wind_direction_deg=float(row["wind_direction_deg"]),
            mean_platform_tilt_deg=float(row["mean_platform_tilt_deg"]),
            mean_nest_tilt_deg=float(row["mean_nest_tilt_deg"]),
            efficacy_pct=float(row["efficacy_pct"]),
            below_1deg_pct=float(row["below_1deg_pct"]),
            center_distance_m=float(row["center_distance_m"]),
            time_s=float(row["time_s"]),
        )
        for row in csv.DictReader(io.StringIO(text))
    ]
