"""`bench/run.py`, the one benchmark command: thresholds read from a training run's metrics, a stage whose record
exists skipped (the resume), and the summary's tables from the records. No benchmark runs here (they are timings)."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys

import pytest
from conftest import ROOT

HEADER = "epoch,env_steps,wall_s,efficacy_pct\n"


@pytest.fixture(scope="module")
def runner(load_script):
    return load_script("bench/run.py", "bench_runner")


def test_time_to_efficacy_is_the_first_epoch_past_each_threshold(runner, tmp_path):
    metrics = tmp_path / "metrics.csv"
    metrics.write_text(HEADER + "1,100,40.0,nan\n2,200,50.0,86.0\n3,300,60.0,84.0\n4,400,70.0,91.5\n")
    reached = runner.time_to_efficacy(metrics)
    assert reached == {"wall_s_to_85pct": 50.0, "wall_s_to_90pct": 70.0, "final_efficacy_pct": 91.5, "transitions": 400}
    metrics.write_text(HEADER + "1,100,40.0,nan\n2,200,50.0,80.0\n")
    assert runner.time_to_efficacy(metrics)["wall_s_to_90pct"] is None


def test_the_shipped_record_never_reached_90_pct(runner):
    """The 2-minute power-on retrain (63-76 % training efficacy) passes neither threshold."""
    reached = runner.time_to_efficacy(ROOT / "bench/results/h200-stabiliser-poweron-2min/metrics.csv")
    assert reached["wall_s_to_85pct"] is None and reached["wall_s_to_90pct"] is None
    assert 60.0 < reached["final_efficacy_pct"] < 80.0


def test_a_recorded_stage_is_skipped_and_the_summary_holds_its_table(runner, tmp_path, monkeypatch):
    record = {"device": "cpu", "rows": [{"batch": 1, "fields_per_s": 8763.2}, {"batch": 16, "fields_per_s": 8266.0}]}
    (tmp_path / "waves.json").write_text(json.dumps(record))
    monkeypatch.setattr(runner.subprocess, "run", lambda *a, **k: pytest.fail(f"ran {a}"))
    monkeypatch.setattr(runner, "git_commit", lambda: ("abc1234", False))
    monkeypatch.setattr(sys, "argv", ["run.py", "--out", str(tmp_path), "--stages", "waves"])
    runner.main()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["records"]["waves"] == record and summary["commit"] == "abc1234"
    table = (tmp_path / "summary.md").read_text()
    assert "| batch | fields_per_s |" in table and "| 16 | 8266 |" in table and "| 1 | 8763 |" in table


def test_an_unknown_stage_is_refused(runner, tmp_path):
    with pytest.raises(ValueError, match="unknown stage"):
        runner.commands("nope", tmp_path, ["1"], 1.0)


def test_python_m_bench_is_the_runner(tmp_path):
    """`python -m bench` (bench/__main__.py) takes run.py's flags: a recorded stage is summarised, nothing is run."""
    record = {"device": "cpu", "rows": [{"batch": 4, "fields_per_s": 123.0}]}
    (tmp_path / "waves.json").write_text(json.dumps(record))
    proc = subprocess.run([sys.executable, "-m", "bench", "--out", str(tmp_path), "--stages", "waves"], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads((tmp_path / "summary.json").read_text())["records"]["waves"] == record


def test_the_gpu_session_script_parses_and_runs_every_stage_its_usage_names():
    """bench/gpu_session.sh is what a GPU call runs: a syntax error or a stage named but missing costs device time."""
    script = ROOT / "bench" / "gpu_session.sh"
    assert subprocess.run(["bash", "-n", str(script)], capture_output=True).returncode == 0
    lines = script.read_text(encoding="utf-8").splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("#   stages:"))
    usage = itertools.takewhile(lambda line: line.startswith("#      "), lines[start + 1:])
    named = set(lines[start].removeprefix("#   stages:").split()) | {w for line in usage for w in line[1:].split()}
    branches = {line.strip().split(")")[0] for line in lines
                if line.startswith("        ") and not line.startswith("         ") and ")" in line.split()[0]}
    assert named == branches - {"*"}, (named ^ (branches - {"*"}))
