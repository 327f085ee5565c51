"""The package layout's rules: imports run one way (waves <- nest_mjx; agents alone), one gravity everywhere."""

from __future__ import annotations

import ast
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
# Each nest_mjx subpackage (or top-level module) and the project packages it may import besides itself.
NEST_MJX_ALLOWED: dict[str, set[str]] = {
    "rotations": set(),
    "cli": set(),
    "sharding": set(),
    "nest": {"rotations"},
    "vessel": {"rotations", "nest", "waves"},
    "sensors": {"rotations", "waves"},
    "sim": {"rotations", "nest", "vessel", "sensors", "waves"},
    "control": {"rotations", "nest", "vessel", "sensors", "sim", "uav", "rendering", "waves"},  # the landers' twists, images
    "envs": {"rotations", "nest", "vessel", "sensors", "sim", "control", "uav", "rendering", "waves"},
    # The mission flies the landing env (its UAV, its renders) on top of the stabiliser trials.
    "evaluation": {"rotations", "nest", "vessel", "sensors", "sim", "control", "envs", "uav", "rendering", "sharding",
                   "waves"},
    "uav": {"rotations", "nest", "vessel", "sensors", "sim", "waves"},
    "rendering": {"rotations", "nest", "vessel", "waves"},  # the UAV's cameras and LiDAR: scene geometry + the sea
    # Seeing a trial: replays evaluation's trajectories (the UAV and its images will join); rerun only in here.
    "visualisation": {"rotations", "nest", "vessel", "sensors", "sim", "control", "evaluation", "uav", "rendering",
                      "waves"},
}


def _project_imports(path: pathlib.Path) -> set[str]:
    """Every project module a file imports (anywhere in it, lazy imports too), dotted."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return {n for n in names if n.split(".")[0] in {"waves", "nest_mjx", "agents"}}


def _unit(module: str) -> str:
    """The layer a dotted project module belongs to: `waves`, `agents` or a nest_mjx subpackage."""
    parts = module.split(".")
    return parts[0] if parts[0] != "nest_mjx" or len(parts) == 1 else parts[1]


def _files(package: str) -> list[pathlib.Path]:
    return sorted((ROOT / package).rglob("*.py"))


def test_waves_imports_only_itself():
    for path in _files("waves"):
        assert {_unit(m) for m in _project_imports(path)} <= {"waves"}, path


def test_agents_never_import_the_simulator_or_the_ocean():
    for path in _files("agents"):
        assert {_unit(m) for m in _project_imports(path)} <= {"agents"}, path


# Within agents: each part and the agents parts it may import besides itself. The trainers (sac, ppo) stand apart;
# what runs a trained policy (inference, lander_inference, jax_policy) imports no trainer.
AGENTS_ALLOWED: dict[str, set[str]] = {
    "inference": {"lander_inference"},
    "lander_inference": {"inference"},
    "jax_policy": {"core", "inference", "lander_inference"},
    "core": {"inference"},
    "sac": {"core"},
    "ppo": {"core", "inference", "lander_inference", "jax_policy"},
    "export": {"core", "inference", "lander_inference", "ppo"},
}
MAX_MODULES_PER_PACKAGE = 12  # past a dozen modules, a package is split into subpackages by concern


def _agents_part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_the_agents_trainers_stand_apart():
    for path in _files("agents"):
        part = _agents_part(".".join(path.relative_to(ROOT).with_suffix("").parts))
        if part == "__init__":
            assert not _project_imports(path), path
            continue
        imported = {_agents_part(m) for m in _project_imports(path)} - {part, "__init__"}
        assert imported <= AGENTS_ALLOWED[part], (path, imported - AGENTS_ALLOWED[part])


def test_no_package_holds_more_than_a_dozen_modules():
    for package in ("waves", "nest_mjx", "agents"):
        for folder in [ROOT / package, *(p.parent for p in (ROOT / package).rglob("*/__init__.py"))]:
            modules = [p for p in folder.glob("*.py") if p.name != "__init__.py"]
            assert len(modules) <= MAX_MODULES_PER_PACKAGE, (folder, len(modules))


def test_nest_mjx_layers_import_downward_only():
    seen = set()
    for path in _files("nest_mjx"):
        rel = path.relative_to(ROOT / "nest_mjx")
        if rel.name == "__init__.py" and len(rel.parts) == 1:
            continue
        unit = rel.parts[0].removesuffix(".py")
        seen.add(unit)
        assert unit in NEST_MJX_ALLOWED, f"{rel}: a new subpackage needs its row in NEST_MJX_ALLOWED"
        used = {_unit(m) for m in _project_imports(path)} - {unit, "nest_mjx"}
        assert used <= NEST_MJX_ALLOWED[unit], f"{rel} imports {sorted(used - NEST_MJX_ALLOWED[unit])}"
    assert seen == set(NEST_MJX_ALLOWED)


def test_the_checker_catches_an_upward_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from nest_mjx.evaluation import trials\n")
    assert {_unit(m) for m in _project_imports(bad)} == {"evaluation"}


def test_one_gravity_for_the_ocean_the_rigid_bodies_and_the_imu():
    from nest_mjx.sensors.imu import ImuParams
    from nest_mjx.vessel.mjcf import vessel_model
    from waves import GRAVITY

    np.testing.assert_array_equal(vessel_model().opt.gravity, [0.0, 0.0, -GRAVITY])
    assert ImuParams().gravity == GRAVITY
    assert ImuParams().accel_turn_on_sigma == pytest.approx(3e-3 * 9.80665)  # datasheet mg use standard g0
