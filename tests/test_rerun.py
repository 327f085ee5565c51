"""rerun recordings (issue 15): `eval.py --rerun` writes one trial, from the run that scored it, that rerun's own
reader (`rerun.chunk.RrdReader`) finds whole; bad input exits 2; nothing but the recorder imports rerun."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
import types
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from nest_mjx.rotations import tilt
from nest_mjx.visualisation.sea_mesh import SeaPatch

ROOT = Path(__file__).resolve().parent.parent
# Two trials per sea state, 5 s + 15 s, locked: the shape tests/test_stabilisers.py runs, so the suite compiles it once.
WARMUP_S, DURATION_S, TRIAL = 5.0, 15.0, 5  # trial 5: the second rough one
ARGS = ["--controller", "locked", "--trials", "2", "--warmup", str(WARMUP_S), "--duration", str(DURATION_S),
        "--mission", "off"]  # recordings are of the stabiliser window


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory, load_script) -> types.SimpleNamespace:
    """eval.py --rerun on trial 5, with what run_trials returned to it and the recording's chunks by entity."""
    from rerun.chunk import RrdReader

    from nest_mjx.evaluation import trials

    folder = tmp_path_factory.mktemp("rerun")
    eval_cli = load_script("eval.py", "eval_cli")
    returned = {}
    with pytest.MonkeyPatch.context() as patch:
        run = trials.run_trials
        patch.setattr(trials, "run_trials", lambda *a, **k: returned.setdefault("results", run(*a, **k)))
        args = [*ARGS, "--trial", str(TRIAL), "--rerun", str(folder / "trial.rrd"), "--json", str(folder / "out.json")]
        assert eval_cli.main(args) == 0
    chunks = defaultdict(list)
    for chunk in RrdReader(folder / "trial.rrd").stream():
        chunks[(chunk.entity_path, chunk.is_static)].append(chunk.to_record_batch())
    return types.SimpleNamespace(
        results=returned["results"], chunks=chunks, json=json.loads((folder / "out.json").read_text()),
        blueprints=RrdReader(folder / "trial.rrd").blueprints(), sim=eval_cli.simulator("as-built"))


def _column(recorded: types.SimpleNamespace, entity: str, name: str) -> list:
    """Every temporal row of one column of an entity, in time order."""
    rows = [(t, v) for batch in recorded.chunks[(entity, False)]
            for t, v in zip(batch.column("sim_time").to_pylist(), batch.column(name).to_pylist(), strict=True)]
    return [v for _, v in sorted(rows, key=lambda row: row[0])]


def test_the_expected_entities_are_there(recorded) -> None:
    temporal = {entity for entity, static in recorded.chunks if not static}
    static = {entity for entity, is_static in recorded.chunks if is_static}
    joints = {f"/transforms/{recorded.sim.model.joint(j).name}" for j in range(recorded.sim.model.njnt)}
    series = {"/series/tilt/deck", "/series/tilt/nest", "/series/legs", "/series/actions", "/series/thrust"}
    assert temporal == joints | series | {"/sea", "/thrusters"}
    assert {"/wind", "/sea", "/model/nest_usv/visual_geometries/hull/geom_0",
            "/model/nest_usv/visual_geometries/nest_plate/pad"} <= static
    hull = recorded.chunks[("/model/nest_usv/visual_geometries/hull/geom_0", True)]
    assert any("Mesh3D:triangle_indices" in batch.schema.names for batch in hull)  # the hull mesh itself
    assert len(recorded.blueprints) == 1  # the default layout travels with the file


def test_each_series_holds_duration_times_rate_rows(recorded) -> None:
    duration, control_rate = WARMUP_S + DURATION_S, 1.0 / recorded.sim.config.control_dt
    steps = round(duration * control_rate)
    for entity, static in recorded.chunks:
        if not static:  # the sea at its own rate, everything else at the control rate
            rate = SeaPatch().rate_hz if entity == "/sea" else control_rate
            assert len(_column(recorded, entity, "sim_time")) == round(duration * rate), entity
    legs = np.array(_column(recorded, "/series/legs", "Scalars:scalars"))
    assert legs.shape == (steps, 3)
    vertices = _column(recorded, "/sea", "Mesh3D:vertex_positions")
    assert {len(v) for v in vertices} == {(SeaPatch().cells + 1) ** 2}  # the decimated patch, every frame


def test_a_pose_in_the_file_is_the_simulators(recorded) -> None:
    """The hull's transform at t = 12 s is the trial's qpos then, whose tilt is the scored run's deck tilt."""
    trajectory, sim = recorded.results["trajectory"], recorded.sim
    step = round(12.0 / sim.config.control_dt) - 1  # rows are stamped at the end of their step
    adr = sim.layout.hull_qpos
    translation = np.array(_column(recorded, "/transforms/hull_free", "Transform3D:translation")[step][0])
    xyzw = np.array(_column(recorded, "/transforms/hull_free", "Transform3D:quaternion")[step][0])
    np.testing.assert_allclose(translation, trajectory.frames.qpos[step, adr : adr + 3], atol=1e-6)
    wxyz = trajectory.frames.qpos[step, adr + 3 : adr + 7]
    np.testing.assert_allclose(xyzw, np.roll(wxyz, -1) / np.linalg.norm(wxyz), atol=1e-6)
    deck = np.array(_column(recorded, "/series/tilt/deck", "Scalars:scalars"))[:, 0]
    assert np.degrees(float(tilt(np.roll(xyzw, 1)))) == pytest.approx(deck[step], abs=1e-3)
    # The trajectory is the run that was scored: its scored steps average to the printed metric.
    scored = round(WARMUP_S / sim.config.control_dt)
    printed = recorded.json["trials"][TRIAL - 1]["mean_deck_tilt_deg"]
    assert deck[scored:].mean() == pytest.approx(printed, rel=1e-4)


def test_bad_input_exits_2_with_one_line(tmp_path: Path) -> None:
    (tmp_path / "a_file").write_text("")
    bad = [
        ["--trial", "16", "--rerun", str(tmp_path / "t.rrd")],  # the paper has 15
        ["--trials", "1", "--trial", "4", "--rerun-spawn"],  # 3 trials
        ["--trial", "0", "--rerun", str(tmp_path / "t.rrd")],
        ["--trial", "2"],  # nothing to record it to
        ["--rerun", str(tmp_path / "missing" / "t.rrd")],
        ["--rerun", str(tmp_path / "a_file" / "t.rrd")],
        ["--rerun", str(tmp_path / "t.json")],
    ]
    stabiliser_only = [sys.executable, "eval.py", "--controller", "locked", "--mission", "off"]
    procs = [(args, subprocess.Popen([*stabiliser_only, *args], cwd=ROOT,
                                     text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)) for args in bad]
    for args, proc in procs:
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 2 and out == "", (args, err)
        assert len(err.splitlines()) == 1 and err.startswith("eval.py: "), (args, err)


def _imports_rerun(path: Path) -> bool:
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                 else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
        if any(name.split(".")[0] == "rerun" for name in names):
            return True
    return False


def test_rerun_is_imported_only_inside_the_visualisation_package() -> None:
    packages = (path for folder in ("waves", "nest_mjx", "agents") for path in (ROOT / folder).rglob("*.py"))
    files = [ROOT / "train.py", ROOT / "eval.py", *packages]
    importers = {p.relative_to(ROOT).as_posix() for p in files if _imports_rerun(p)}
    assert importers and all(p.startswith("nest_mjx/visualisation/") for p in importers), importers


def test_nothing_but_the_recorder_imports_rerun() -> None:
    code = ("import sys, nest_mjx, agents, train, eval, nest_mjx.evaluation.trials, nest_mjx.envs.stabiliser, "
            "nest_mjx.visualisation.sea_mesh; assert not [m for m in sys.modules if m.split('.')[0] == 'rerun']")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, timeout=120)
