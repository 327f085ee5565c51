"""train.py's progress: a tqdm bar on a terminal's stderr, none with --quiet, stdout as before; the learning
curve redrawn at every checkpoint. One toy epoch each, in this process (test_train_cli's trainer compiles once)."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import pytest

from test_train_cli import TOY_ARGS, _Trainer


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal, so that tqdm draws on it."""

    def isatty(self) -> bool:
        return True


@pytest.fixture(scope="module")
def trainer():
    with pytest.MonkeyPatch.context() as monkeypatch:
        yield _Trainer(monkeypatch)


def _one_epoch(trainer: _Trainer, folder: Path, monkeypatch: pytest.MonkeyPatch, *flags: str) -> tuple[str, list]:
    """Train one epoch of the toy run with a checkpoint after it; (what stderr got, [(epochs, png exists)] per plot)."""
    plots, real_plot = [], trainer.train._plot

    def plot(rows: list[dict], out: str, *how) -> str | None:
        said = real_plot(rows, out, *how)
        plots.append((len(rows), (Path(out) / "learning_curve.png").is_file()))
        return said

    monkeypatch.setattr(trainer.train, "_plot", plot)
    monkeypatch.setattr(sys, "stderr", _Terminal())
    args = [*TOY_ARGS, "--checkpoint-every", "0", "--max-minutes", "1e-6", "--out", str(folder), *flags]
    assert trainer(*args) == 0
    return sys.stderr.getvalue(), plots


def test_a_terminal_sees_the_bar_and_the_checkpoint_draws_the_curve(trainer, tmp_path: Path, capsys,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    err, plots = _one_epoch(trainer, tmp_path / "run", monkeypatch)
    assert "training" in err and "1/3" in err and "<" in err and ("epoch/s" in err or "s/epoch" in err)  # "<": the ETA
    assert plots == [(1, True), (1, True)]  # at the checkpoint after epoch 1, then at the end
    out = capsys.readouterr().out
    assert "\r" not in out and out.splitlines()[1].startswith("epoch 1/3  200 steps")  # stdout as without a bar


def test_quiet_draws_no_bar(trainer, tmp_path: Path, capsys, monkeypatch: pytest.MonkeyPatch) -> None:
    err, plots = _one_epoch(trainer, tmp_path / "run", monkeypatch, "--quiet")
    assert err == "" and plots == [(1, True), (1, True)]
    assert "epoch 1/3  200 steps" in capsys.readouterr().out
