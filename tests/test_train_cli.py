"""train.py end to end at toy size: bad input, the run folder, the exported policy, and eval.py on it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agents.inference import Policy

ROOT = Path(__file__).resolve().parent.parent


def _run(script: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, script, *args], cwd=ROOT, capture_output=True, text=True, timeout=900)


@pytest.mark.parametrize(
    "args",
    [["--sea", "stormy"], ["--envs", "0"], ["--steps", "-5"], ["--seed", "x"], ["--resume", "/nonexistent/run"],
     ["--envs", "256"], ["--max-minutes", "0"]],
)
def test_bad_input_is_one_line_and_exit_2(args: list[str]) -> None:
    proc = _run("train.py", *args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("train.py: ") and "Traceback" not in proc.stderr


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("runs") / "toy"
    proc = _run("train.py", "--sea", "calm", "--envs", "2", "--steps", "200", "--out", str(folder))
    assert proc.returncode == 0, proc.stderr[-2000:]
    return folder


def test_run_folder_holds_weights_metrics_config_log(run_folder: Path) -> None:
    for name in ("config.json", "metrics.csv", "log.txt", "checkpoint.npz", "policy.npz"):
        assert (run_folder / name).is_file(), name
    config = json.loads((run_folder / "config.json").read_text())
    assert config["sea"] == "calm" and config["envs"] == 2
    policy = Policy.load(str(run_folder / "policy.npz"))
    action = policy(np.zeros(10, np.float32))
    assert action.shape == (2,) and np.all(np.abs(action) <= 1.0)
    assert "efficacy" in (run_folder / "log.txt").read_text()


def test_a_finished_run_is_not_overwritten(run_folder: Path) -> None:
    proc = _run("train.py", "--envs", "2", "--steps", "200", "--out", str(run_folder))
    assert proc.returncode == 2 and "--resume" in proc.stderr


def test_eval_runs_the_exported_policy(run_folder: Path, tmp_path: Path) -> None:
    out = tmp_path / "sac.json"
    proc = _run("eval.py", "--controller", "sac", "--weights", str(run_folder / "policy.npz"), "--trials", "paper",
                "--warmup", "0.1", "--duration", "0.2", "--json", str(out))
    assert proc.returncode == 0, proc.stderr[-2000:]
    trials = json.loads(out.read_text())["trials"]
    assert len(trials) == 15 and all(t["controller"] == "sac" for t in trials)
