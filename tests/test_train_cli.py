"""train.py end to end at toy size: bad input, the run folder, the exported policy, eval.py on it, exact resume, the
faults a run must survive (kills, a full disk, a read-only folder, files from another version of the code), and the
progress bar and learning curve."""

from __future__ import annotations

import csv
import importlib.util
import io
import json
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import child_env

from agents.inference import Policy

ROOT = Path(__file__).resolve().parent.parent


def _run(script: str, *args: str, cheap: bool = False, **env: str) -> subprocess.CompletedProcess:
    """`python script args` from the repository root, in `child_env(cheap, **env)` (conftest.py): the toy run's epoch,
    compiled in one child, is not compiled again in this process (the resume test) or the next child."""
    return subprocess.run([sys.executable, script, *args], cwd=ROOT, capture_output=True, text=True, timeout=900,
                          env=child_env(cheap, **env))


@pytest.mark.parametrize(
    "args",
    [["--sea", "stormy"], ["--envs", "0"], ["--steps", "-5"], ["--seed", "x"], ["--resume", "/nonexistent/run"],
     ["--envs", "256"], ["--agent", "lander", "--envs", "48"], ["--max-minutes", "0"], ["--sensors", "perfect"],
     ["--checkpoint-every", "-1"], ["--backend", "mjwarp"],
     ["--agent", "pilot"], ["--stabiliser", "weights/stabiliser.npz"], ["--agent", "lander", "--stabiliser", "README.md"],
     ["--agent", "lander", "--stabiliser", "/nonexistent/stabiliser.npz"], ["--agent", "lander", "--resume", "/nonexistent"],
     ["--agent", "stabiliser", "--memory", "frames"], ["--agent", "lander", "--memory", "on"]],
)
def test_bad_input_is_one_line_and_exit_2(args: list[str]) -> None:
    proc = _run("train.py", *args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("train.py: ") and "Traceback" not in proc.stderr


@pytest.mark.skipif(importlib.util.find_spec("warp") is not None, reason="warp-lang is installed here")
@pytest.mark.parametrize("script", ["train.py", "eval.py"])
def test_the_warp_backend_without_warp_lang_is_one_line(script: str) -> None:
    proc = _run(script, "--backend", "warp", *(["--controller", "locked"] if script == "eval.py" else []))
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1 and "warp-lang" in proc.stderr
    assert "Failed to import" not in proc.stdout  # MJX's own two lines at import, kept out (cli.import_mjx_quietly)


TOY_ARGS = ["--agent", "stabiliser", "--sea", "calm", "--envs", "2", "--steps", "600",
            "--learn-after", "2"]  # 3 epochs of 200; stored from the 100th step, learning from epoch 2


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("runs") / "toy"
    proc = _run("train.py", *TOY_ARGS, "--out", str(folder))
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


def test_the_learning_curve_is_drawn_or_its_absence_said(run_folder: Path, tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    assert (run_folder / "learning_curve.png").stat().st_size > 0  # matplotlib: a main dependency
    monkeypatch.syspath_prepend(str(ROOT))
    import train

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # as if not installed
    said = train._plot([{"wall_s": 1.0, "efficacy_pct": 50.0}], str(tmp_path))
    assert said.startswith("learning_curve.png skipped: matplotlib cannot be imported")
    assert not (tmp_path / "learning_curve.png").exists()


def test_a_finished_run_is_not_overwritten(run_folder: Path) -> None:
    proc = _run("train.py", "--agent", "stabiliser", "--envs", "2", "--steps", "200", "--out", str(run_folder))
    assert proc.returncode == 2 and "--resume" in proc.stderr


def test_the_sensor_suite_is_recorded_and_kept_on_resume(run_folder: Path) -> None:
    assert json.loads((run_folder / "config.json").read_text())["sensors"] == "as-built"
    assert json.loads((run_folder / "config.json").read_text())["backend"] == "jax"  # the default "auto", resolved
    assert "sensors as-built" in (run_folder / "log.txt").read_text()
    proc = _run("train.py", "--resume", str(run_folder), "--sensors", "ideal")  # refused before anything runs
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1 and "'as-built'" in proc.stderr


def test_eval_runs_the_exported_policy(run_folder: Path, tmp_path: Path) -> None:
    out = tmp_path / "sac.json"  # 0.3 s of 15 trials: compiling the rollout is all it costs, so compile it cheaply
    proc = _run("eval.py", "--controller", "sac", "--weights", str(run_folder / "policy.npz"), "--trials", "paper",
                "--warmup", "0.1", "--duration", "0.2", "--mission", "off", "--json", str(out), cheap=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    trials = json.loads(out.read_text())["trials"]
    assert len(trials) == 15 and all(t["controller"] == "sac" for t in trials)


# ---------------------------------------------------------------- exact resume

TIMING_COLUMNS = ("wall_s", "steps_per_s")


class _Trainer:
    """train.main in this process, with make_train compiled once for every run, and Ctrl-C on cue.

    `ctrl_c=(epoch, where)` raises a real SIGINT during that epoch (1-based, counted within
    the call): where "dispatch" inside the epoch_fn call, after the epoch is launched; where
    "wait" while the host waits for that epoch's metrics (jax.device_get), where a user's
    Ctrl-C mostly lands.
    """

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        import jax

        import agents.sac.train as sac_train

        monkeypatch.syspath_prepend(str(ROOT))
        import train

        self.train, self.compiled, self.ctrl_c = train, {}, None
        self.calls, self.pending = 0, None
        real_make_train, real_device_get = sac_train.make_train, jax.device_get

        def make_train(env, config):
            if config not in self.compiled:
                self.compiled[config] = real_make_train(env, config)
            init_fn, epoch_fn = self.compiled[config]

            def cued_epoch_fn(state):
                self.calls += 1
                state, metrics = epoch_fn(state)  # asynchronous: the epoch is still running
                if self.ctrl_c == (self.calls, "dispatch"):
                    signal.raise_signal(signal.SIGINT)
                elif self.ctrl_c == (self.calls, "wait"):
                    self.pending = metrics
                return state, metrics

            return init_fn, cued_epoch_fn

        def device_get(x):
            if x is self.pending:
                self.pending = None
                signal.raise_signal(signal.SIGINT)
            return real_device_get(x)

        monkeypatch.setattr(sac_train, "make_train", make_train)
        monkeypatch.setattr(jax, "device_get", device_get)

    def __call__(self, *args: str, ctrl_c: tuple[int, str] | None = None) -> int:
        self.calls, self.ctrl_c, self.pending = 0, ctrl_c, None
        return self.train.main(list(args))


@pytest.fixture(scope="module")
def trainer():
    with pytest.MonkeyPatch.context() as monkeypatch:
        yield _Trainer(monkeypatch)


def _rows(folder: Path) -> list[dict]:
    with open(folder / "metrics.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in csv.DictReader(f)]


def _arrays(path: Path, skip: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    with np.load(path) as f:
        return {k: f[k] for k in f.files if k not in skip}


def _assert_bitwise_equal(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        assert a[k].tobytes() == b[k].tobytes(), f"{k} differs"


@pytest.fixture(scope="module")
def stopped_in_epoch_2(trainer, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The toy run stopped by a Ctrl-C while the host waits for epoch 2's metrics (shared: copy it before use)."""
    folder = tmp_path_factory.mktemp("stopped") / "run"
    assert trainer(*TOY_ARGS, "--out", str(folder), ctrl_c=(2, "wait")) == 130
    return folder


@pytest.mark.parametrize("where", ["wait", "dispatch"])
def test_ctrl_c_then_resume_equals_the_uninterrupted_run(run_folder: Path, trainer, tmp_path: Path, where: str,
                                                         request: pytest.FixtureRequest) -> None:
    # run_folder: the same run uninterrupted, in a process of its own.
    folder = tmp_path / "interrupted"
    if where == "wait":
        shutil.copytree(request.getfixturevalue("stopped_in_epoch_2"), folder)
    else:
        assert trainer(*TOY_ARGS, "--out", str(folder), ctrl_c=(2, where)) == 130
    # The epoch in flight finished and was logged: the checkpoint is the state after the last row.
    stopped = _rows(folder)
    assert [r["epoch"] for r in stopped] == ["1", "2"]
    assert int(_arrays(folder / "checkpoint.npz")[".env_steps"]) == int(stopped[-1]["env_steps"]) == 400
    assert "interrupted after epoch 2" in (folder / "log.txt").read_text()

    assert trainer("--resume", str(folder)) == 0
    assert "epoch 3/3  600 steps" in (folder / "log.txt").read_text()
    assert _rows(folder) == _rows(run_folder)  # row for row, timing aside
    _assert_bitwise_equal(_arrays(folder / "policy.npz"), _arrays(run_folder / "policy.npz"))  # weight for weight
    _assert_bitwise_equal(_arrays(folder / "checkpoint.npz", skip=("__extra__",)),  # and the rest of the state
                          _arrays(run_folder / "checkpoint.npz", skip=("__extra__",)))


# ---------------------------------------------------------------- faults a run survives


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize("flag", [["--sea", "rough"], ["--seed", "1"], ["--envs", "4"], ["--steps", "800"],
                                  ["--out", "runs/elsewhere"], ["--residual-scale", "0.1"], ["--backend", "warp"]])
def test_a_flag_that_resume_would_ignore_is_refused_and_nothing_written(run_folder: Path, flag: list[str]) -> None:
    before = _snapshot(run_folder)
    proc = _run("train.py", "--resume", str(run_folder), *flag)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.splitlines()) == 1 and proc.stderr.startswith(f"train.py: {flag[0]} ") and flag[1] in proc.stderr
    assert _snapshot(run_folder) == before


def test_a_flag_that_repeats_the_recorded_setting_is_accepted(run_folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(ROOT))
    import train

    parser = train._parser()
    args = parser.parse_args(["--resume", str(run_folder), "--sea", "calm", "--seed", "0", "--out", str(run_folder),
                              "--backend", "auto"])  # auto is JAX on this CPU, as recorded
    assert train._settings(args, parser) == (json.loads((run_folder / "config.json").read_text()), str(run_folder))


def test_a_residuals_reach_is_recorded_and_a_run_without_a_base_has_none(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """A new run's settings carry --residual-scale (0.25 by default) only with a base; on resume, a run from before
    the flag (a residual with no recorded reach) is read as the reach it trained with."""
    monkeypatch.syspath_prepend(str(ROOT))
    import train

    parser = train._parser()

    def settings(*flags: str) -> dict:
        return train._settings(parser.parse_args(["--agent", "stabiliser", "--out", str(tmp_path / "new"), *flags]),
                               parser)[0]

    assert settings("--base", "pid_ff", "--residual-scale", "0.1")["residual_scale"] == 0.1
    assert settings("--base", "pid_ff")["residual_scale"] == 0.25
    assert "residual_scale" not in settings() and "residual_scale" not in settings("--base", "none")
    old = tmp_path / "old"
    old.mkdir()
    (old / "checkpoint.npz").write_bytes(b"")
    (old / "config.json").write_text(json.dumps({"agent": "stabiliser", "base": "pid_ff", "devices": 1}))
    recorded = train._settings(parser.parse_args(["--resume", str(old), "--residual-scale", "0.25"]), parser)[0]
    assert recorded["residual_scale"] == 0.25


def test_a_lander_run_from_before_the_frames_memory_reads_its_memory_on_as_latent(tmp_path: Path,
                                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """`--memory on` was the latent memory before `--memory frames` came: such a run resumes as `latent` (and a
    lander run from before --memory as `off`); a new lander run records the flag it was given."""
    monkeypatch.syspath_prepend(str(ROOT))
    import train

    parser = train._parser()
    for recorded, read in (({"memory": "on"}, "latent"), ({}, "off")):
        old = tmp_path / f"old-{read}"
        old.mkdir()
        (old / "checkpoint.npz").write_bytes(b"")
        (old / "config.json").write_text(json.dumps({"agent": "lander", "devices": 1} | recorded))
        assert train._settings(parser.parse_args(["--resume", str(old), "--memory", read]), parser)[0]["memory"] == read
    new = parser.parse_args(["--agent", "lander", "--memory", "frames", "--out", str(tmp_path / "new")])
    assert train._settings(new, parser)[0]["memory"] == "frames"


def _copy_run(run_folder: Path, to: Path) -> Path:
    to.mkdir()
    for name in ("config.json", "checkpoint.npz"):
        (to / name).write_bytes((run_folder / name).read_bytes())
    return to


def _one_line_refusal(trainer, capsys: pytest.CaptureFixture, folder: Path) -> str:
    """train.py --resume folder in this process: it must exit 2 with one line, writing nothing; that line."""
    before = _snapshot(folder)
    with pytest.raises(SystemExit) as exit_:
        trainer("--resume", str(folder))
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and len(err.splitlines()) == 1 and err.startswith("train.py: "), err
    assert _snapshot(folder) == before
    return err


def _rewrite_checkpoint(path: Path, change) -> None:
    arrays = _arrays(path)
    change(arrays)
    np.savez(path, **arrays)


ACTOR_MEAN_W = ".train_state.actor['mean']['w']"


def test_a_checkpoint_with_a_renamed_parameter_is_refused_naming_it(run_folder: Path, trainer, tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture) -> None:
    folder = _copy_run(run_folder, tmp_path / "renamed")
    _rewrite_checkpoint(folder / "checkpoint.npz",
                        lambda a: a.update({ACTOR_MEAN_W.replace("mean", "mu"): a.pop(ACTOR_MEAN_W)}))
    err = _one_line_refusal(trainer, capsys, folder)
    assert ACTOR_MEAN_W in err and "['mu']" in err


def test_a_checkpoint_of_another_network_size_is_refused_naming_the_layer(run_folder: Path, trainer, tmp_path: Path,
                                                                         capsys: pytest.CaptureFixture) -> None:
    folder = _copy_run(run_folder, tmp_path / "resized")
    _rewrite_checkpoint(folder / "checkpoint.npz", lambda a: a.update({ACTOR_MEAN_W: np.zeros((32, 2), np.float32)}))
    err = _one_line_refusal(trainer, capsys, folder)
    assert ACTOR_MEAN_W in err and "float32[32, 2] in the file, float32[64, 2]" in err


def test_a_run_of_other_hyperparameters_is_refused_naming_them(run_folder: Path, trainer, tmp_path: Path,
                                                               capsys: pytest.CaptureFixture) -> None:
    # Shapes that still fit: only config.json tells that another version of the code trained it.
    folder = _copy_run(run_folder, tmp_path / "regamma")
    config = json.loads((folder / "config.json").read_text())
    config["train_config"]["sac"]["gamma"] = 0.9
    (folder / "config.json").write_text(json.dumps(config))
    assert "sac.gamma: 0.9 -> 0.5" in _one_line_refusal(trainer, capsys, folder)


def test_a_run_of_another_device_count_is_refused(run_folder: Path, trainer, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture) -> None:
    """Its envs and replay rows were split over that many devices (nest_mjx.sharding): resume it on as many."""
    folder = _copy_run(run_folder, tmp_path / "four")
    config = json.loads((folder / "config.json").read_text())
    assert config["devices"] == 1
    (folder / "config.json").write_text(json.dumps(config | {"devices": 4}))
    assert "trains on 4 devices and JAX sees 1" in _one_line_refusal(trainer, capsys, folder)


class _ReadOnly:
    """A folder nothing can be created in: chmod where that binds (not root), else chattr +i; skip if neither."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def __enter__(self) -> Path:
        self.folder.chmod(0o555)
        if self._writable():
            subprocess.run(["chattr", "+i", str(self.folder)], capture_output=True)
        if self._writable():
            self.__exit__()
            pytest.skip("cannot make a folder read-only here (root without chattr)")
        return self.folder

    def __exit__(self, *exc: object) -> None:
        subprocess.run(["chattr", "-i", str(self.folder)], capture_output=True)
        self.folder.chmod(0o755)

    def _writable(self) -> bool:
        probe = self.folder / "probe"
        try:
            probe.touch()
        except OSError:
            return False
        probe.unlink()
        return True


def test_a_read_only_run_folder_is_one_line_before_training(run_folder: Path, trainer, tmp_path: Path,
                                                           capsys: pytest.CaptureFixture) -> None:
    folder = _copy_run(run_folder, tmp_path / "read-only")
    with _ReadOnly(folder):
        err = _one_line_refusal(trainer, capsys, folder)
    assert "cannot write the run folder" in err and str(folder) in err


def _steps(folder: Path) -> int:
    return int(_arrays(folder / "checkpoint.npz")[".env_steps"])


def _temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".tmp-"))


def test_kills_and_a_full_disk_then_resume_equal_the_uninterrupted_run(
    run_folder: Path, stopped_in_epoch_2: Path, trainer, tmp_path: Path, capsys: pytest.CaptureFixture,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import agents.core.atomic_file as atomic_file

    # run_folder: the same run uninterrupted. Each kill is os._exit(137) at a fault point (agents/core/atomic_file.py),
    # from the checkpoint after epoch 2 of 3 on.
    folder = tmp_path / "killed"
    shutil.copytree(stopped_in_epoch_2, folder)
    crash, exported = atomic_file.CRASH_ENV, (folder / "policy.npz").read_bytes()
    # 1. Killed with epoch 3 in flight: the checkpoint after epoch 2 stands (less than one interval lost).
    proc = _run("train.py", "--resume", str(folder), **{crash: "epoch:1"})
    assert proc.returncode == 137, proc.stderr[-2000:]
    assert _steps(folder) == 400 and "resuming after epoch 2 (400 steps)" in proc.stdout
    # 2. Resumed, then killed writing the export: the checkpoint is the finished run's, the policy the last
    # export, byte for byte.
    proc = _run("train.py", "--resume", str(folder), **{crash: "policy-write:1"})
    assert proc.returncode == 137, proc.stderr[-2000:]
    assert _steps(folder) == 600 and (folder / "policy.npz").read_bytes() == exported
    # 3. Killed writing a checkpoint: the one before is byte for byte intact; the temporary file is left behind.
    finished = (folder / "checkpoint.npz").read_bytes()
    proc = _run("train.py", "--resume", str(folder), **{crash: "checkpoint-write:1"})
    assert proc.returncode == 137, proc.stderr[-2000:]
    assert (folder / "checkpoint.npz").read_bytes() == finished
    assert _temporaries(folder)[0].startswith(".tmp-checkpoint.npz-")
    # 4. The disk full at the checkpoint write: one line, status 1, the checkpoint intact, no temporary file left.
    capsys.readouterr()
    monkeypatch.setattr(atomic_file, "_hits", atomic_file.Counter())
    monkeypatch.setenv(crash, "checkpoint-write:1:ENOSPC")
    assert trainer("--resume", str(folder)) == 1
    err = capsys.readouterr().err
    assert err.splitlines() == [f"train.py: [Errno 28] No space left on device: '{folder / 'checkpoint.npz'}'; "
                                f"the checkpoint after epoch 3 stands: python train.py --resume {folder}"]
    assert (folder / "checkpoint.npz").read_bytes() == finished and _temporaries(folder) == []
    # 5. Resumed once more: the run is the uninterrupted one, row for row and bit for bit.
    monkeypatch.delenv(crash)
    assert trainer("--resume", str(folder)) == 0
    assert _rows(folder) == _rows(run_folder)
    _assert_bitwise_equal(_arrays(folder / "policy.npz"), _arrays(run_folder / "policy.npz"))
    _assert_bitwise_equal(_arrays(folder / "checkpoint.npz", skip=("__extra__",)),
                          _arrays(run_folder / "checkpoint.npz", skip=("__extra__",)))


# train.py's progress: a tqdm bar on a terminal's stderr, none with --quiet, stdout as before; the learning curve
# redrawn at every checkpoint. One toy epoch each, in this process (the trainer above has compiled the epoch).


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal, so that tqdm draws on it."""

    def isatty(self) -> bool:
        return True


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
