"""The power-on constants are the ones the committed cold-start run chose (bench/cold_start.py --rescore prints them)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "bench" / "results" / "cold-start" / "cpu-48seas.json"
sys.path.insert(0, str(ROOT / "bench"))

import cold_start  # noqa: E402

from nest_mjx.sensors.settling import WARMUP_S  # noqa: E402
from nest_mjx.sensors.attitude_filter import AttitudeParams  # noqa: E402


def test_shipped_schedule_is_the_recorded_winner_and_bracketed():
    record = json.loads(RECORD.read_text())
    best = min(record["grid"], key=lambda r: r["mean_error_deg"])
    winner = {k: best[k] for k in cold_start.GRID}
    assert winner == {k: getattr(AttitudeParams(), k) for k in cold_start.GRID}
    assert cold_start.edges(winner) == []
    assert len(record["grid"]) == np.prod([len(v) for v in cold_start.GRID.values()])  # the grid the script has now


def test_trial_warmup_is_the_slowest_recorded_controllers():
    record = json.loads(RECORD.read_text())
    warmups = [cold_start.warmup_from(np.asarray(r["windows_deg"])) for r in record["warmup"].values()]
    assert WARMUP_S == max(warmups)


def test_warmup_criterion_on_a_synthetic_settling_curve():
    windows = np.array([2.0, 1.5, 1.2, 1.05, 1.0, 1.0, 1.0])
    assert cold_start.warmup_from(windows) == 30.0  # (1.05 + 1.0) / 2 is the first pair within 10 % of 1.0
