"""The shipped encoder weight is the one the committed bench/encoder_fusion.py run chose, inside its grid."""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "bench" / "results" / "encoder-fusion" / "cpu-12seas.json"
sys.path.insert(0, str(ROOT / "bench"))

import encoder_fusion  # noqa: E402

from nest_mjx.sensors.suite import SensorSuite  # noqa: E402


def test_shipped_encoder_weight_is_the_recorded_winner_and_bracketed():
    record = json.loads(RECORD.read_text())
    pooled = {float(w): e for w, e in record["pooled_error_deg"].items()}
    assert sorted(pooled) == [float(w) for w in encoder_fusion.GRID]  # the grid the script has now
    winner = min(pooled, key=pooled.get)
    assert winner == record["winner"] == SensorSuite().encoder_weight
    assert encoder_fusion.GRID[0] < winner < encoder_fusion.GRID[-1]


def test_the_blend_lowered_every_feedback_controllers_nest_tilt():
    """What it buys, from the record: the controllers that level on the platform estimate gain, none loses > 2 %."""
    runs = json.loads(RECORD.read_text())["per_controller"]
    for name, run in runs.items():
        assert run["nest_tilt_deg_winner"] < 1.02 * run["nest_tilt_deg_weight0"], name
    for name in ("pid", "pid_ff"):
        assert runs[name]["nest_tilt_deg_winner"] < 0.85 * runs[name]["nest_tilt_deg_weight0"], name
