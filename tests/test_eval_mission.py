"""eval.py's whole mission end to end, for real, on a tiny batch: every column of the paper's table filled.

One run of eval.py's `__main__` in a child process (one compile each of the warm-up, the launch and the flight),
CPU-sized and honest about it:
- one trial per sea state (`--trials 1`, seed 0: calm, moderate, rough), the `locked` stabiliser (the cheapest to
  compile), a 1 s warm-up (the compiled warm-up is the one of any length), the scripted reference lander; every trial
  is decided and its columns filled, and the calm one lands (the rougher ones may crash at touchdown: on the locked
  deck in rough seas the scripted lander crashed on seed 0 in a fresh install of 2026-12-18, mujoco 4.1.0 and jax
  0.10.2, where the same code had landed in CI three days before; what lands there is what the mission's table measures, not what its plumbing must do);
- landing task v1 with the test-only start box of tests/test_landing_env.py (1-1.5 m from the pad, 4.5-5 m above the
  sea, instead of 2-8 m and 6-12 m), so every landing is decided within ~20 s; every other number is the task's;
- the child compiles with LLVM's cheap settings (conftest's CHEAP_COMPILE): half the compile time for twice the run time,
  which here is the better trade (the three programs' XLA compile, 70 s instead of 186 s on 2 shared cores);
  with the session's persistent compilation cache, as tests/test_train_cli.py's children;
- the three trials in chunks of two (`CHUNK`), the path of every CPU evaluation of more missions than
  `mission.MISSION_CPU_CHUNK`.
The same run records the calm trial for rerun (`--rerun`, issue 15): the recording is checked against what that run
scored. The bookkeeping around it (flags, JSON, Wilson intervals, the outcome table, the learned lander's plug) is
tested with a fake mission in tests/test_eval_cli.py.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import child_env

from nest_mjx.control.landers import ACTIONS
from nest_mjx.evaluation import report
from nest_mjx.evaluation.paper import SEA_STATES
from nest_mjx.uav.task import LandingTask

ROOT = Path(__file__).resolve().parent.parent
SHORT = dataclasses.replace(LandingTask(), start_distance=(1.0, 1.5), start_height=(4.5, 5.0))
COLUMNS = ("mean_deck_tilt_deg", "mean_nest_tilt_deg", "efficacy_pct", "below_1deg_pct", "center_distance_m", "time_s")
#: Missions per compiled run here: the three trials fly in two runs (the second padded), as a CPU evaluation of more
#: than `mission.MISSION_CPU_CHUNK` missions does, with one compiled shape.
CHUNK = 2
#: eval.py run as `python eval.py ARGS`, the mission's task swapped for the short one first.
CHILD = f"""
import runpy, sys
from nest_mjx.evaluation import mission
from nest_mjx.uav.task import LandingTask
mission.TASK = LandingTask(start_distance={SHORT.start_distance}, start_height={SHORT.start_height})
mission.MISSION_CPU_CHUNK = {CHUNK}
sys.argv = ["eval.py", *sys.argv[1:]]
runpy.run_path("eval.py", run_name="__main__")
"""


WARMUP_S = 1.0


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, str, Path]:
    """(the JSON, stdout, the calm trial's rerun recording) of `eval.py --controller locked --trials 1 --lander scripted
    --warmup 1 --rerun FILE` on the short task."""
    folder = tmp_path_factory.mktemp("mission")
    out, rrd = folder / "mission.json", folder / "calm.rrd"
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, "--controller", "locked", "--trials", "1", "--lander", "scripted", "--warmup",
         str(WARMUP_S), "--json", str(out), "--rerun", str(rrd), "--quiet"],
        cwd=ROOT, capture_output=True, text=True, timeout=900, env=child_env(cheap=True),
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(out.read_text()), proc.stdout, rrd


TILTS = COLUMNS[:4]
LANDING = COLUMNS[4:]


def test_every_trial_is_decided_with_its_columns_filled(run) -> None:
    doc, _, _ = run
    assert doc["run"]["task"] == json.loads(json.dumps(SHORT.record())) and doc["run"]["lander"] == "scripted" and doc["run"]["mission"] == "on"
    assert [r["wind_speed"] for r in doc["trials"]] == list(SEA_STATES.values())
    for row in doc["trials"]:
        assert row["outcome"] in report.OUTCOMES and row["landed"] == (row["outcome"] == "landed"), row
        assert row["task_version"] == 1 and all(isinstance(row[c], float) and math.isfinite(row[c]) for c in TILTS), row
        assert 0.0 < row["mean_deck_tilt_deg"] < 10.0 and 0.0 <= row["below_1deg_pct"] <= 100.0
        if row["outcome"] in ("landed", "crashed_touchdown"):  # a first contact: its time and speeds are measured
            assert 0.0 < row["time_s"] < 30.0 and row["touchdown_vertical_mps"] >= 0.0 <= row["touchdown_horizontal_mps"]
            # The tilts' window: launch to the outcome, decided at the settle check 2 s after first contact at the latest.
            assert row["time_s"] - 1e-3 <= row["duration_s"] <= row["time_s"] + SHORT.settle_s + 0.1 + 1e-3
        if row["landed"]:  # on the pad, touched down within the task's limits, the window 2 s past first contact
            assert 0.0 <= row["center_distance_m"] < SHORT.pad_radius, row
            assert row["touchdown_vertical_mps"] <= SHORT.touchdown_vertical, row
            assert row["touchdown_horizontal_mps"] <= SHORT.touchdown_horizontal, row
            assert row["duration_s"] >= row["time_s"] + SHORT.settle_s - 1e-3
            assert row["settle_feet_on_pad"] == 4 and 0.0 <= row["settle_tilt_deg"] < SHORT.upright_deg, row
        soft = (row["outcome"] == "crashed_touchdown" and row["touchdown_vertical_mps"] <= SHORT.touchdown_vertical
                and row["touchdown_horizontal_mps"] <= SHORT.touchdown_horizontal)
        if soft:  # a soft touchdown that crashed failed the settle check: its record says which part
            assert row["settle_feet_on_pad"] < 4 or row["settle_tilt_deg"] >= SHORT.upright_deg, row
    # The calm trial lands (the scripted lander landed the paper's 5 calm trials, bench/results/cpu-mission-paper); the
    # rougher seas' outcomes are what the mission measures, not a property of the plumbing (in rough seas it crashed
    # at touchdown in 2 of those 5).
    assert doc["trials"][0]["landed"], doc["trials"][0]


def test_the_summary_and_its_outcome_breakdown_are_consistent(run) -> None:
    doc, out, _ = run
    summary = out.split("Sea state")[1]
    lines = {line.split()[0]: line for line in summary.splitlines() if line.split()[:1] in (["calm"], ["moderate"], ["rough"])}
    assert len(lines) == 3 and not any("n/f" in line for line in lines.values())
    for name, state in doc["summary"]["sea_states"].items():
        rows = [r for r in doc["trials"] if r["wind_speed"] == SEA_STATES[name]]
        assert sum(state["outcomes"].values()) == state["trials"] == len(rows) == 1
        landed = int(rows[0]["landed"])
        assert state["outcomes"] == {o: int(o == rows[0]["outcome"]) for o in report.OUTCOMES}
        assert (state["success"]["landed"], state["success"]["trials"], state["success"]["rate_pct"]) == (landed, 1, 100.0 * landed)
        assert all(state[c]["mean"] == pytest.approx(rows[0][c]) for c in TILTS + (LANDING if landed else ()))
        # 1 of 1 landed or 0 of 1, Wilson 95 %; the landing columns are of the landed trials: empty (—) without one
        assert ("100.0 [20.7, 100.0] (100)" if landed else "0.0 [0.0, 79.3] (100)") in lines[name]
        assert ("—" in lines[name]) == (not landed), lines[name]
    assert report.MISSION_FOOTNOTE in out and report.CALIBRATION_FOOTNOTE in out
    assert "lander scripted (REFERENCE:" in out


# ---------------------------------------------------------------- the calm trial's recording (issue 15)
def _temporal(rrd: Path) -> dict[str, list[tuple[float, dict]]]:
    """Every temporal row of the recording by entity: (sim_time s, {column: value}), in time order."""
    from rerun.chunk import RrdReader

    rows: dict[str, list] = {}
    for chunk in RrdReader(rrd).stream():
        if not chunk.is_static:
            batch = chunk.to_record_batch().to_pydict()
            times = [t.total_seconds() for t in batch.pop("sim_time")]
            rows.setdefault(chunk.entity_path, []).extend(
                (t, {k: v[i] for k, v in batch.items()}) for i, t in enumerate(times))
    return {entity: sorted(r, key=lambda row: row[0]) for entity, r in rows.items()}


def test_the_recording_is_the_scored_flight(run) -> None:
    """The calm trial's recording: the UAV animated with the vessel and its images, one row per 10 Hz decision from
    the launch to the outcome; its Nest tilts average to the printed one, and the UAV's last pose over the recorded
    pad is the scored centre distance."""
    import mujoco
    from nest_mjx.evaluation import mission
    from nest_mjx.rotations import tilt

    doc, out, rrd = run
    row = doc["trials"][0]
    assert f"wrote {rrd} (trial 1)" in out and row["landed"]
    rows = _temporal(rrd)
    assert {"/uav/rgb", "/uav/thermal", "/uav/lidar", "/series/landing/action", "/transforms/uav_free",
            "/transforms/nest_plate_free", "/series/tilt/nest"} <= set(rows)
    decisions = round(row["duration_s"] * SHORT.decision_hz)
    for entity in rows:
        assert len(rows[entity]) == decisions, entity  # every series, the sea and the images at the decision rate
    dt = 1.0 / SHORT.decision_hz
    assert rows["/uav/rgb"][0][0] == pytest.approx(WARMUP_S) and rows["/series/tilt/nest"][-1][0] == pytest.approx(
        WARMUP_S + decisions * dt)  # images at each decision's start, poses at its end
    nest = np.array([r["Scalars:scalars"][0] for _, r in rows["/series/tilt/nest"]])
    assert nest.mean() == pytest.approx(row["mean_nest_tilt_deg"], rel=1e-4)
    actions = np.array([r["Scalars:scalars"][0] for _, r in rows["/series/landing/action"]])
    assert set(actions) <= set(range(len(ACTIONS))) and len(set(actions)) > 1
    plate = rows["/transforms/nest_plate_free"][-1][1]
    xyzw = np.array(plate["Transform3D:quaternion"][0])
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, np.roll(xyzw, 1))
    rotation = rotation.reshape(3, 3)
    assert np.degrees(float(tilt(np.roll(xyzw, 1)))) == pytest.approx(nest[-1], abs=1e-3)
    model = mission.mission_env("locked").sim.model
    pad = np.array(plate["Transform3D:translation"][0]) + rotation @ model.geom("pad").pos
    offset = np.array(rows["/transforms/uav_free"][-1][1]["Transform3D:translation"][0]) - pad
    normal = rotation[:, 2]
    assert np.linalg.norm(offset - (offset @ normal) * normal) == pytest.approx(row["center_distance_m"], abs=0.003)
