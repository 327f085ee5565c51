"""eval.py and its bookkeeping: bad input, the paper's table, metrics, CI, seeds, directions, quadrants, sensor
suites and JSON, with a fake simulator."""

from __future__ import annotations

import io

import json
import math
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import nest_mjx.evaluation
from nest_mjx.cli import BACKEND_NAMES, FAULT_NAMES, RESIDUAL_BASES, SENSOR_SUITE_NAMES
from nest_mjx.sim.config import BACKEND_CHOICES
from nest_mjx.control.stabilisers import LINEAR_FORMS
from nest_mjx.evaluation import report
from nest_mjx.evaluation.metrics import efficacy_pct, summarise, t_quantile
from nest_mjx.evaluation.paper import SEA_STATES, paper_trials
from nest_mjx.sensors.suite import SENSOR_SUITES

ROOT = Path(__file__).resolve().parent.parent
TRIAL_KEYS = {
    "trial", "wind_speed", "wind_direction_deg", "quadrant", "controller", "sensors", "duration_s", "mean_deck_tilt_deg",
    "mean_nest_tilt_deg", "efficacy_pct", "below_1deg_pct", "center_distance_m", "time_s", "landed",
}
METRICS = ("mean_deck_tilt_deg", "mean_nest_tilt_deg", "efficacy_pct", "below_1deg_pct")
OFF = ("--mission", "off")  # the stabiliser alone, today's window and output (the mission's own tests: below)


@pytest.fixture(scope="module")
def eval_cli(load_script) -> types.ModuleType:
    return load_script("eval.py", "eval_cli")


@pytest.fixture
def fake_trials(monkeypatch: pytest.MonkeyPatch, eval_cli: types.ModuleType) -> types.ModuleType:
    """A stand-in `nest_mjx.evaluation.trials`: deterministic metrics from the conditions, every call recorded;
    eval.py's simulator(name) gives a stand-in too (`("simulator", name)`)."""
    fake = types.ModuleType("nest_mjx.evaluation.trials")
    fake.CONTROLLERS = ("locked", "pid", "feedforward")
    fake.calls = []
    fake.nonfinite_index = None

    def run_trials(controller, wind_speed, wind_direction_deg, seeds, warmup_s=20.0, scored_s=60.0, sim=None,
                   progress=None):
        fake.calls.append(dict(controller=controller, wind_speed=np.array(wind_speed), seeds=np.array(seeds),
                               wind_direction_deg=np.array(wind_direction_deg), warmup_s=warmup_s, scored_s=scored_s,
                               sim=sim))
        for _ in range(len(seeds) if progress is not None else 0):
            progress(1)
        deck = 0.5 + 0.4 * wind_speed + 0.01 * wind_direction_deg + 0.001 * (seeds % 7)
        nest = deck * (0.1 + 0.01 * (seeds % 5))
        below = 100.0 - wind_speed - 0.01 * wind_direction_deg
        nonfinite = np.zeros(len(seeds), dtype=bool)
        if fake.nonfinite_index is not None:
            nonfinite[fake.nonfinite_index] = True
            deck[fake.nonfinite_index] = np.nan
        return {"mean_deck_tilt_deg": deck, "mean_nest_tilt_deg": nest, "below_1deg_pct": below, "nonfinite": nonfinite}

    fake.run_trials = run_trials
    monkeypatch.setattr(eval_cli, "simulator", lambda name, fault="none", onset_s=0.0, backend="auto": (
        ("simulator", name) if fault == "none" else ("simulator", name, fault, onset_s)))
    monkeypatch.setitem(sys.modules, "nest_mjx.evaluation.trials", fake)
    monkeypatch.setattr(nest_mjx.evaluation, "trials", fake, raising=False)
    return fake


def _run_json(eval_cli: types.ModuleType, tmp_path: Path, *args: str) -> dict:
    out = tmp_path / "out.json"
    assert eval_cli.main([*args, "--json", str(out)]) == 0
    return json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))


def _bad_inputs(tmp_path: Path) -> list[list[str]]:
    (tmp_path / "a_file").write_text("")
    return [
        ["--controller", "bogus"],
        [],
        ["--controller", "locked", "--trials", "abc"],
        ["--controller", "locked", "--trials", "0"],
        ["--controller", "locked", "--trials", "-3"],
        ["--controller", "locked", "--duration", "-1"],
        ["--controller", "locked", "--duration", "0"],
        ["--controller", "locked", "--warmup", "-0.5"],
        ["--controller", "locked", "--warmup", "nan"],
        ["--controller", "locked", "--seed", "-1"],
        ["--controller", "locked", "--seed", str(2**31 - 5)],
        ["--controller", "locked", "--json", str(tmp_path / "missing" / "out.json")],
        ["--controller", "locked", "--json", str(tmp_path / "a_file" / "out.json")],
        ["--controller", "locked", "--json", str(tmp_path)],
        ["--controller", "locked", "--frobnicate"],
        ["--controller", "locked", "--trials", "5", "--directions", "90", "10"],
        ["--controller", "locked", "--trials", "5", "--directions", "0", "400"],
        ["--controller", "locked", "--trials", "5", "--directions", "0", "nan"],
        ["--controller", "locked", "--trials", "5", "--directions", "0"],
        ["--controller", "locked", "--directions", "0", "90"],  # the paper's trials keep their directions
        ["--controller", "locked", "--sensors", "perfect"],
        ["--controller", "locked", "--mission", "maybe"],
        ["--controller", "locked", "--degrade", "smoke"],
        ["--controller", "locked", "--lander", str(tmp_path / "missing.npz")],
        ["--controller", "locked", "--lander", str(tmp_path / "a_file")],  # not a lander file (or none loads yet)
        ["--controller", "locked", "--mission", "off", "--lander", "scripted"],  # the lander flies the mission
        ["--controller", "locked", "--mission", "off", "--degrade", "visual"],
        ["--controller", "locked", "--duration", "30"],  # the mission is scored from launch to outcome
    ]


def test_bad_input_exits_2_with_one_line(tmp_path: Path) -> None:
    procs = [(args, subprocess.Popen([sys.executable, "eval.py", *args], cwd=ROOT, text=True,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE)) for args in _bad_inputs(tmp_path)]
    for args, proc in procs:
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 2, (args, err)
        assert "Traceback" not in err and out == "", (args, err)
        assert len(err.splitlines()) == 1 and err.startswith("eval.py: "), (args, err)


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_unwritable_json_directory_exits_2(tmp_path: Path, eval_cli: types.ModuleType) -> None:
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(SystemExit) as exc:
        eval_cli.main(["--controller", "locked", "--json", str(locked / "out.json")])
    assert exc.value.code == 2


def test_bad_input_is_rejected_before_the_simulator_is_imported(
    eval_cli: types.ModuleType, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for name in ("trials", "mission"):
        monkeypatch.setitem(sys.modules, f"nest_mjx.evaluation.{name}", None)  # importing it would raise ImportError
        monkeypatch.delattr(nest_mjx.evaluation, name, raising=False)
    for args in _bad_inputs(tmp_path):
        with pytest.raises(SystemExit) as exc:
            eval_cli.main(args)
        assert exc.value.code == 2, args


def test_controller_missing_from_the_simulator_exits_2(
    eval_cli: types.ModuleType, fake_trials: types.ModuleType, capsys: pytest.CaptureFixture
) -> None:
    fake_trials.CONTROLLERS = ("locked", "pid")
    with pytest.raises(SystemExit) as exc:
        eval_cli.main(["--controller", "feedforward"])
    assert exc.value.code == 2 and not fake_trials.calls
    assert capsys.readouterr().err.startswith("eval.py: controller 'feedforward'")


def test_paper_json_schema_and_efficacy(eval_cli, fake_trials, tmp_path: Path) -> None:
    doc = _run_json(eval_cli, tmp_path, *OFF, "--controller", "pid", "--trials", "paper", "--duration", "30", "--warmup", "5")
    assert set(doc) == {"run", "trials", "summary"} and len(doc["trials"]) == 15
    run = dict(doc["run"])
    commit, dirty = run.pop("commit"), run.pop("commit_dirty")
    assert run == {"controller": "pid", "weights": None, "weights_sha256": None, "sensors": "as-built", "fault": "none",
                   "trials": "paper", "directions_deg": None, "seed": 0, "warmup_s": 5.0, "duration_s": 30.0,
                   "backend": "jax"}  # the default, auto, on this CPU
    assert commit == eval_cli.git_commit()[0] and dirty in (True, False, None)  # dirty: the tree may change meanwhile
    (call,) = fake_trials.calls
    assert call["warmup_s"] == 5.0 and call["scored_s"] == 30.0 and call["sim"] == ("simulator", "as-built")
    for row, paper in zip(doc["trials"], paper_trials(), strict=True):
        assert set(row) == TRIAL_KEYS
        assert type(row["trial"]) is int and row["trial"] == paper.trial
        assert (row["wind_speed"], row["wind_direction_deg"]) == (paper.wind_speed, paper.wind_direction_deg)
        assert row["controller"] == "pid" and row["sensors"] == "as-built" and row["duration_s"] == 30.0
        assert all(type(row[m]) is float for m in METRICS)
        assert row["center_distance_m"] is None and row["time_s"] is None and row["landed"] is None
        expected = (1.0 - row["mean_nest_tilt_deg"] / row["mean_deck_tilt_deg"]) * 100.0
        assert row["efficacy_pct"] == pytest.approx(expected, rel=1e-12)
    summary = doc["summary"]
    assert set(summary) == {"nonfinite_trials", "sea_states", "quadrants"} and summary["nonfinite_trials"] == 0
    assert list(summary["sea_states"]) == ["calm", "moderate", "rough"]
    for name, state in summary["sea_states"].items():
        assert set(state) == {"wind_speed", "trials", "nonfinite_trials", *METRICS}
        assert state["wind_speed"] == SEA_STATES[name] and state["trials"] == 5 and state["nonfinite_trials"] == 0
        assert all(set(state[m]) == {"mean", "ci95_half_width"} for m in METRICS)


def test_json_records_what_produced_it(eval_cli, fake_trials, tmp_path: Path, monkeypatch) -> None:
    """Seed, warm-up, duration, sensor suite, the weights' path and SHA-256, and the commit."""
    import hashlib
    import shutil

    weights = tmp_path / "policy.npz"
    shutil.copy(eval_cli.DEFAULT_WEIGHTS, weights)
    fake_trials.CONTROLLERS = (*fake_trials.CONTROLLERS, "sac")
    run_trials = fake_trials.run_trials
    monkeypatch.setattr(fake_trials, "run_trials", lambda *a, stabiliser, **k: run_trials(*a, **k))
    monkeypatch.setattr(eval_cli, "policy_stabiliser", lambda policy: ("act", "params", ()))
    monkeypatch.setattr(eval_cli, "git_commit", lambda: ("0123abc", True))
    doc = _run_json(eval_cli, tmp_path, *OFF, "--controller", "sac", "--weights", str(weights), "--trials", "2",
                    "--seed", "9", "--warmup", "3", "--duration", "7", "--sensors", "no-offset")
    assert doc["run"] == {
        "controller": "sac", "weights": str(weights), "weights_sha256": hashlib.sha256(weights.read_bytes()).hexdigest(),
        "sensors": "no-offset", "fault": "none", "trials": 2, "directions_deg": [0.0, 360.0], "seed": 9,
        "warmup_s": 3.0,
        "duration_s": 7.0, "backend": "jax", "commit": "0123abc", "commit_dirty": True,
    }


@pytest.mark.parametrize("controller", ["locked", "pid", "feedforward", "pid_ff"])
def test_weights_with_a_baseline_controller_is_refused(eval_cli, fake_trials, controller: str, capsys) -> None:
    """--weights sets the SAC policy only: with a baseline it would be silently ignored (issue 17)."""
    with pytest.raises(SystemExit) as exc:
        eval_cli.main([*OFF, "--controller", controller, "--weights", eval_cli.DEFAULT_WEIGHTS])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and not fake_trials.calls
    assert err.splitlines() == [f"eval.py: --weights is the SAC policy's file: --controller {controller} takes none "
                                "(see --help)"]


def test_sac_without_weights_runs_the_shipped_policy(eval_cli, fake_trials, tmp_path: Path, monkeypatch) -> None:
    fake_trials.CONTROLLERS = (*fake_trials.CONTROLLERS, "sac")
    run_trials = fake_trials.run_trials
    monkeypatch.setattr(fake_trials, "run_trials", lambda *a, stabiliser, **k: run_trials(*a, **k))
    monkeypatch.setattr(eval_cli, "policy_stabiliser", lambda policy: ("act", "params", ()))
    doc = _run_json(eval_cli, tmp_path, *OFF, "--controller", "sac", "--trials", "1")
    assert doc["run"]["weights"] == eval_cli.DEFAULT_WEIGHTS
    assert doc["run"]["weights_sha256"] == eval_cli.sha256_of(eval_cli.DEFAULT_WEIGHTS)


def test_git_commit_is_null_outside_a_work_tree(eval_cli, tmp_path: Path) -> None:
    assert eval_cli.git_commit(str(tmp_path)) == (None, None)
    commit, dirty = eval_cli.git_commit()
    if commit is not None:  # this checkout is a git work tree
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True).stdout
        assert commit == head.strip() and isinstance(dirty, bool)


def test_tables_say_what_the_spread_is(eval_cli, fake_trials, capsys) -> None:
    assert eval_cli.main([*OFF, "--controller", "locked", "--trials", "3"]) == 0
    out = capsys.readouterr().out
    summary, quadrants = out.split("by quadrant")
    for table in (summary, quadrants):
        assert "± = half-width of the 95 % confidence interval of the mean" in table
    assert "(x) = the paper's mean of its 5 trials" in summary
    assert "were fitted to the paper's deck tilts" in summary  # calibration is not validation


def test_summary_ci_is_student_t(eval_cli, fake_trials, tmp_path: Path) -> None:
    doc = _run_json(eval_cli, tmp_path, *OFF, "--controller", "locked", "--trials", "4")
    for name, state in doc["summary"]["sea_states"].items():
        for metric in METRICS:
            x = np.array([r[metric] for r in doc["trials"] if r["wind_speed"] == SEA_STATES[name]])
            half = stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
            assert state[metric]["mean"] == pytest.approx(x.mean(), rel=1e-12)
            assert state[metric]["ci95_half_width"] == pytest.approx(half, rel=1e-9)


def test_t_quantile_and_summarise() -> None:
    for dof in [*range(1, 41), 99, 1000]:
        assert t_quantile(dof) == pytest.approx(stats.t.ppf(0.975, dof), rel=1e-9)
    mean, half = summarise(np.array([1.0, 2.0, 3.0, 4.0]))
    assert mean == 2.5 and half == pytest.approx(3.182446305284263 * math.sqrt(5.0 / 3.0) / 2.0, rel=1e-12)
    assert summarise(np.array([7.0]))[0] == 7.0 and math.isnan(summarise(np.array([7.0]))[1])
    assert all(math.isnan(v) for v in summarise(np.array([])))
    assert efficacy_pct(2.0, 0.5) == pytest.approx(75.0)


def test_paper_seeds_are_the_same_for_every_controller(eval_cli, fake_trials, capsys) -> None:
    for controller in ("locked", "pid", "feedforward"):
        assert eval_cli.main([*OFF, "--controller", controller, "--trials", "paper", "--seed", "7"]) == 0
    calls = fake_trials.calls
    assert [c["controller"] for c in calls] == ["locked", "pid", "feedforward"]
    for call in calls:
        np.testing.assert_array_equal(call["seeds"], 7 + np.arange(15))
        np.testing.assert_array_equal(call["wind_direction_deg"], calls[0]["wind_direction_deg"])
        np.testing.assert_array_equal(call["wind_speed"], calls[0]["wind_speed"])


def test_random_trials_run_in_one_call(eval_cli, fake_trials, capsys) -> None:
    for controller in ("locked", "feedforward"):
        assert eval_cli.main([*OFF, "--controller", controller, "--trials", "6", "--seed", "3"]) == 0
    first, second = fake_trials.calls
    assert first["seeds"].size == 3 * 6 and np.unique(first["seeds"]).size == 18
    np.testing.assert_array_equal(first["wind_speed"], np.repeat([2.0, 4.0, 6.0], 6))
    assert np.all((first["wind_direction_deg"] >= 0) & (first["wind_direction_deg"] < 360))  # the full circle
    assert np.any(first["wind_direction_deg"] > 180)
    np.testing.assert_array_equal(first["seeds"], second["seeds"])
    np.testing.assert_array_equal(first["wind_direction_deg"], second["wind_direction_deg"])
    out = capsys.readouterr().out
    assert "±" in out and "wall time:" in out and "directions 0..360 deg" in out and "by quadrant" in out
    assert not any(line.startswith("Trial ") for line in out.splitlines())  # no per-trial table


def test_nonfinite_trials_are_counted_not_averaged(eval_cli, fake_trials, tmp_path: Path, capsys) -> None:
    fake_trials.nonfinite_index = 3  # trial 4: calm, 67.5 deg
    doc = _run_json(eval_cli, tmp_path, *OFF, "--controller", "locked")
    assert all(doc["trials"][3][m] is None for m in METRICS)
    calm = doc["summary"]["sea_states"]["calm"]
    assert doc["summary"]["nonfinite_trials"] == 1 and calm["trials"] == 5 and calm["nonfinite_trials"] == 1
    finite = [r["mean_nest_tilt_deg"] for r in doc["trials"][:5] if r["mean_nest_tilt_deg"] is not None]
    assert len(finite) == 4 and calm["mean_nest_tilt_deg"]["mean"] == pytest.approx(np.mean(finite))
    out = capsys.readouterr().out
    assert "n/f" in out and "non-finite in 1 trial" in out


def test_paper_table_prints_ours_beside_the_paper(eval_cli, fake_trials, capsys) -> None:
    assert eval_cli.main([*OFF, "--controller", "locked"]) == 0
    out = capsys.readouterr().out
    assert "(2.364)" in out and "— (0.101)" in out and "— (21.81)" in out  # trial 6 deck; trial 1 UAV columns
    for name in SEA_STATES:
        assert f"\n{name.rjust(9)}" in out
    assert "wall time:" in out


def test_paper_table_is_the_papers() -> None:
    rows = paper_trials()
    assert [r.trial for r in rows] == list(range(1, 16))
    assert [(r.wind_speed, r.wind_direction_deg) for r in rows] == [
        (w, d) for w in (2.0, 4.0, 6.0) for d in (0.0, 22.5, 45.0, 67.5, 90.0)
    ]
    assert (rows[12].mean_platform_tilt_deg, rows[11].time_s) == (3.060, 97.24)
    eff = efficacy_pct([r.mean_platform_tilt_deg for r in rows], [r.mean_nest_tilt_deg for r in rows])
    np.testing.assert_allclose(eff, [r.efficacy_pct for r in rows], atol=0.15)  # the paper rounds its tilts


def test_sea_states_match_the_wave_presets() -> None:
    import waves

    assert SEA_STATES == waves.PRESETS


# ---------------------------------------------------------------- directions and quadrants


def test_directions_choose_the_band(eval_cli, fake_trials, capsys) -> None:
    for band in (["0", "90"], ["200", "250"], ["-45", "45"]):
        assert eval_cli.main([*OFF, "--controller", "locked", "--trials", "50", "--seed", "4", "--directions", *band]) == 0
    old, mid, wrap = (c["wind_direction_deg"] for c in fake_trials.calls)
    # 0 90: the draws the evaluation made before --directions existed; others are the same draws, scaled.
    np.testing.assert_array_equal(old, np.random.default_rng(4).uniform(0.0, 90.0, size=150))
    assert np.all((200 <= mid) & (mid < 250))
    assert np.all((wrap >= 315) | (wrap < 45)) and np.all((0 <= wrap) & (wrap < 360))  # recorded modulo 360
    np.testing.assert_allclose(mid, 200.0 + old * 50.0 / 90.0, atol=1e-9)
    np.testing.assert_allclose(np.mod(wrap + 45.0, 360.0), old, atol=1e-9)
    assert "directions -45..45 deg" in capsys.readouterr().out


def test_quadrant_binning_with_wrap_around() -> None:
    cases = {
        0.0: "following", 44.999: "following", 359.999: "following", 360.0: "following", 315.0: "following",
        -1.0: "following", -45.0: "following", 720.0: "following", 400.0: "following", -1e-20: "following",
        45.0: "beam_starboard", 90.0: "beam_starboard", 134.999: "beam_starboard", 405.0: "beam_starboard",
        450.0: "beam_starboard",
        135.0: "head", 180.0: "head", 224.999: "head", -180.0: "head",
        225.0: "beam_port", 270.0: "beam_port", 314.999: "beam_port", -45.0001: "beam_port", -90.0: "beam_port",
    }
    masks = report.quadrant_masks(np.array(list(cases)))
    assert list(masks) == ["following", "beam_starboard", "head", "beam_port"]
    assert np.all(sum(m.astype(int) for m in masks.values()) == 1)  # every direction in exactly one quadrant
    got = [next(q for q, m in masks.items() if m[i]) for i in range(len(cases))]
    assert got == list(cases.values())
    plan = report.random_plan(1, 0, (-1e-12, 0.0 + 1e-12))
    assert np.all((plan.wind_direction_deg >= 0) & (plan.wind_direction_deg < 360))


def test_quadrant_summary_per_sea_state(eval_cli, fake_trials, tmp_path: Path, capsys) -> None:
    fake_trials.nonfinite_index = 7
    doc = _run_json(eval_cli, tmp_path, *OFF, "--controller", "feedforward", "--trials", "40", "--seed", "11")
    rows, quadrants = doc["trials"], doc["summary"]["quadrants"]
    assert doc["run"]["directions_deg"] == [0.0, 360.0] and doc["run"]["trials"] == 40
    assert list(quadrants) == list(SEA_STATES)
    for name, by_quadrant in quadrants.items():
        assert list(by_quadrant) == list(report.QUADRANTS)
        assert sum(q["trials"] for q in by_quadrant.values()) == 40
        for q, state in by_quadrant.items():
            assert state["direction_deg"] == list(report.QUADRANTS[q])
            mine = [r for r in rows if r["wind_speed"] == SEA_STATES[name] and r["quadrant"] == q]
            lo, hi = report.QUADRANTS[q]
            assert all((lo <= r["wind_direction_deg"] < hi) if lo < hi else not (hi <= r["wind_direction_deg"] < lo)
                       for r in mine)
            assert state["trials"] == len(mine) > 2  # 40 uniform draws: every quadrant holds several
            assert state["nonfinite_trials"] == sum(r["mean_deck_tilt_deg"] is None for r in mine)
            for metric in ("mean_nest_tilt_deg", "efficacy_pct"):
                x = np.array([r[metric] for r in mine if r[metric] is not None])
                half = stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
                assert state[metric]["mean"] == pytest.approx(x.mean(), rel=1e-12)
                assert state[metric]["ci95_half_width"] == pytest.approx(half, rel=1e-9)
    assert sum(q["nonfinite_trials"] for q in quadrants["calm"].values()) == 1
    table = capsys.readouterr().out.split("by quadrant")[1]
    nest = quadrants["rough"]["head"]["mean_nest_tilt_deg"]
    head_row = next(line for line in table.splitlines() if line.split()[:2] == ["rough", "head"])
    assert "135-225" in head_row and f"{nest['mean']:.3f} ± {nest['ci95_half_width']:.3f}" in head_row
    assert sum(line.split()[:1] == ["calm"] for line in table.splitlines()) == 4  # one row per quadrant


def test_empty_quadrants_are_kept_in_json_left_out_of_the_table(eval_cli, fake_trials, tmp_path: Path, capsys) -> None:
    doc = _run_json(eval_cli, tmp_path, *OFF, "--controller", "locked", "--trials", "3", "--directions", "100", "120")
    rough = doc["summary"]["quadrants"]["rough"]
    assert rough["beam_starboard"]["trials"] == 3 and rough["head"]["trials"] == 0
    assert rough["head"]["mean_nest_tilt_deg"] == {"mean": None, "ci95_half_width": None}
    table = capsys.readouterr().out.split("by quadrant")[1]
    assert "beam stbd" in table and "head" not in table.split("\n", 1)[1]


# ---------------------------------------------------------------- sensor suites


def test_sensors_pick_the_named_suite(eval_cli, fake_trials, tmp_path: Path, capsys) -> None:
    doc = _run_json(eval_cli, tmp_path, *OFF, "--controller", "pid", "--sensors", "ideal")
    (call,) = fake_trials.calls
    assert call["sim"] == ("simulator", "ideal")
    assert doc["run"]["sensors"] == "ideal" and all(r["sensors"] == "ideal" for r in doc["trials"])
    assert capsys.readouterr().out.startswith("controller pid, sensors ideal:")


@pytest.mark.parametrize("fault", FAULT_NAMES[1:])
def test_a_fault_breaks_the_sensors_from_the_end_of_the_warmup(eval_cli, fake_trials, fault: str, tmp_path: Path,
                                                                 capsys) -> None:
    doc = _run_json(eval_cli, tmp_path, *OFF, "--controller", "pid", "--sensors", "ideal", "--fault", fault,
                    "--warmup", "7")
    (call,) = fake_trials.calls
    assert call["sim"] == ("simulator", "ideal", fault, 7.0)
    assert doc["run"]["fault"] == fault and doc["run"]["sensors"] == "ideal"
    assert capsys.readouterr().out.startswith(f"controller pid, sensors ideal, fault {fault}:")


def test_the_mission_flies_on_the_faulty_sensors(eval_cli, fake_mission) -> None:
    from nest_mjx.sensors.suite import with_fault

    assert eval_cli.main(["--controller", "locked", "--fault", "gps-dropout", "--warmup", "9"]) == 0
    (env,) = fake_mission.envs
    assert env["sensors"] == with_fault("as-built", "gps-dropout", 9.0) and env["sensors"].fault.onset_s == 9.0


def test_the_faulty_simulator_is_the_healthy_one_with_its_fault(eval_cli) -> None:
    sim = eval_cli.simulator("no-offset", "imu-delayed", 40.0)
    assert sim.config.sensors.imu == SENSOR_SUITES["no-offset"].imu and sim.config.sensors.fault.kind == "imu-delayed"
    assert eval_cli.simulator("as-built", "none", 40.0) is eval_cli.simulator("as-built")  # the shared default one


def test_sensor_suite_names_are_the_suites(eval_cli) -> None:
    assert SENSOR_SUITE_NAMES == tuple(SENSOR_SUITES)
    assert RESIDUAL_BASES == LINEAR_FORMS  # train.py --base's choices are the baselines with a linear form
    assert BACKEND_NAMES == BACKEND_CHOICES  # --backend's choices before jax is imported
    assert eval_cli.simulator("no-offset").config.sensors == SENSOR_SUITES["no-offset"]


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal, so that tqdm draws on it."""

    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("quiet", [False, True])
def test_progress_bar_on_a_terminal_unless_quiet(eval_cli, fake_trials, monkeypatch, capsys, quiet: bool) -> None:
    monkeypatch.setattr(sys, "stderr", _Terminal())
    assert eval_cli.main([*OFF, "--controller", "pid", "--trials", "2", *(["--quiet"] if quiet else [])]) == 0
    bar = sys.stderr.getvalue()
    assert (bar == "") if quiet else ("6/6" in bar and "trial" in bar)
    assert "\r" not in capsys.readouterr().out  # the tables stay clean


# ---------------------------------------------------------------- the mission (bookkeeping, with a fake mission)

MISSION_KEYS = TRIAL_KEYS | {"outcome", "task_version", "lander", "degrade", "touchdown_vertical_mps", "touchdown_horizontal_mps",
                             "settle_feet_on_pad", "settle_tilt_deg"}
CODES = {"landed": 1, "crashed_water": 2, "crashed_hull": 3, "crashed_touchdown": 4, "lost": 5, "timed_out": 6}


@pytest.fixture
def fake_mission(monkeypatch: pytest.MonkeyPatch, fake_trials: types.ModuleType, eval_cli, tmp_path: Path):
    """A stand-in `nest_mjx.evaluation.mission`: the fake trials' tilts, outcomes from the seeds (landed but every
    4th lost and every 7th a hard touchdown), every call recorded; weights/lander.npz absent."""
    fake = types.ModuleType("nest_mjx.evaluation.mission")
    fake.DEGRADE_MODALITY = {"none": None, "visual": "rgb", "thermal": "thermal", "lidar": "lidar"}
    fake.envs, fake.calls = [], []
    task = types.SimpleNamespace(version=1, record=lambda: {"version": 1, "timeout_s": 90.0})

    def mission_env(stabiliser, sensors="as-built", degrade="none", warmup_s=40.0, backend="auto"):
        fake.envs.append(dict(stabiliser=stabiliser, sensors=sensors, degrade=degrade, warmup_s=warmup_s))
        return types.SimpleNamespace(task=task, sim=None)

    def run_missions(env, lander, wind_speed, wind_direction_deg, seeds, progress=None):
        tilts = fake_trials.run_trials("mission", wind_speed, wind_direction_deg, seeds, progress=progress)
        fake.calls.append(dict(lander=lander, seeds=np.array(seeds), wind_direction_deg=np.array(wind_direction_deg)))
        outcome = np.where(seeds % 4 == 3, CODES["lost"], np.where(seeds % 7 == 5, CODES["crashed_touchdown"], 1))
        touched = outcome != CODES["lost"]
        return tilts | {
            "outcome": outcome,
            "center_distance_m": np.where(touched, 0.05 + 0.01 * (seeds % 5) + 0.02 * wind_speed, np.nan),
            "time_s": np.where(touched, 10.0 + 3.0 * wind_speed + (seeds % 3), np.nan),
            "window_s": np.where(touched, 12.0 + 3.0 * wind_speed + (seeds % 3), 6.0),
            "touchdown_mps": np.where(touched[:, None], [[0.6, 0.2]], np.nan),
            "settle": np.where(touched[:, None], [[4.0, 0.05]], np.nan),
        }

    fake.mission_env, fake.run_missions = mission_env, run_missions
    fake.reference_lander = lambda name, env: ("reference", name)
    fake.outcome_names = lambda codes, bad: [None if b else {v: k for k, v in CODES.items()}[int(c)]
                                             for c, b in zip(codes, bad)]
    monkeypatch.setitem(sys.modules, "nest_mjx.evaluation.mission", fake)
    monkeypatch.setattr(nest_mjx.evaluation, "mission", fake, raising=False)
    monkeypatch.setattr(eval_cli, "DEFAULT_LANDER", str(tmp_path / "no_lander.npz"))
    return fake


def test_the_mission_is_the_default_and_fills_every_column(eval_cli, fake_mission, tmp_path: Path, capsys) -> None:
    from nest_mjx.evaluation.report import CALIBRATION_FOOTNOTE, MISSION_FOOTNOTE

    doc = _run_json(eval_cli, tmp_path, "--controller", "pid", "--trials", "paper", "--warmup", "5")
    (call,) = fake_mission.calls
    assert fake_mission.envs == [dict(stabiliser="pid", sensors=SENSOR_SUITES["as-built"], degrade="none",
                                      warmup_s=5.0)]
    assert call["lander"] == ("reference", "classical")  # the default where weights/lander.npz is absent
    np.testing.assert_array_equal(call["seeds"], np.arange(15))  # the stabiliser trials' seeds
    run = doc["run"]
    assert (run["mission"], run["lander"], run["lander_weights"], run["degrade"]) == ("on", "classical", None, "none")
    assert run["duration_s"] is None and run["task"] == {"version": 1, "timeout_s": 90.0}
    for row in doc["trials"]:
        assert set(row) == MISSION_KEYS and row["task_version"] == 1 and row["lander"] == "classical"
        assert all(type(row[m]) is float for m in METRICS)
        assert row["landed"] == (row["outcome"] == "landed")
        lost = row["outcome"] == "lost"
        assert (row["center_distance_m"] is None) == lost and (row["time_s"] is None) == lost
        assert row["duration_s"] == (6.0 if lost else row["time_s"] + 2.0)
    out = capsys.readouterr().out
    assert "lander classical (sensor-based reference: thermal marker + LiDAR; the default: weights/lander.npz is absent)" in out
    assert MISSION_FOOTNOTE in out and CALIBRATION_FOOTNOTE in out
    trial_1 = next(line for line in out.splitlines() if line.split()[:1] == ["1"])
    assert "— " not in trial_1 and "(0.101)" in trial_1 and "(21.81)" in trial_1 and trial_1.endswith("landed (landed)")
    assert "Landed (%)" in out and "outcomes of the finite trials per sea state" in out


def test_the_outcome_breakdown_and_the_wilson_intervals_agree_with_the_trials(
    eval_cli, fake_trials, fake_mission, tmp_path: Path
) -> None:
    import nest_mjx.evaluation.report as rep

    fake_trials.nonfinite_index = 2  # calm, seed 2: it would have landed, but the physics went non-finite
    doc = _run_json(eval_cli, tmp_path, "--controller", "locked", "--trials", "12", "--seed", "0")
    rows = doc["trials"]
    assert rows[2]["outcome"] is None and rows[2]["landed"] is None and rows[2]["center_distance_m"] is None
    for name, state in doc["summary"]["sea_states"].items():
        mine = [r for r in rows if r["wind_speed"] == SEA_STATES[name]]
        finite = [r for r in mine if r["outcome"] is not None]
        assert set(state["outcomes"]) == set(rep.OUTCOMES)
        assert sum(state["outcomes"].values()) == len(finite) == state["trials"] - state["nonfinite_trials"]
        assert all(state["outcomes"][o] == sum(r["outcome"] == o for r in finite) for o in rep.OUTCOMES)
        landed = [r for r in finite if r["landed"]]
        success = state["success"]
        assert (success["landed"], success["trials"]) == (len(landed), len(finite)) and 0 < len(landed) < len(finite)
        ci = stats.binomtest(len(landed), len(finite)).proportion_ci(confidence_level=0.95, method="wilson")
        assert success["ci95_pct"] == pytest.approx([100 * ci.low, 100 * ci.high], rel=1e-9)
        assert success["rate_pct"] == pytest.approx(100 * len(landed) / len(finite))
        for col in ("center_distance_m", "time_s"):  # the landed trials' means, not the hard touchdowns'
            x = np.array([r[col] for r in landed])
            half = stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
            assert state[col]["mean"] == pytest.approx(x.mean(), rel=1e-12)
            assert state[col]["ci95_half_width"] == pytest.approx(half, rel=1e-9)
    assert doc["summary"]["quadrants"]["calm"]["following"]["outcomes"].keys() == set(rep.OUTCOMES)


def test_the_outcome_table_counts_every_finite_trial(eval_cli, fake_mission, capsys) -> None:
    from nest_mjx.evaluation.report import OUTCOMES

    assert eval_cli.main(["--controller", "locked", "--trials", "8", "--lander", "scripted", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "lander scripted (REFERENCE: flies on the simulator's ground truth, which no deployed lander has)" in out
    table = out.split("outcomes of the finite trials per sea state:")[1].split("\n\n")[1].splitlines()
    assert table[0].split() == ["Sea", "state", "Trials", *OUTCOMES, "n/f"]
    seeds = {"calm": np.arange(8), "moderate": np.arange(8, 16), "rough": np.arange(16, 24)}
    for line in table[2:5]:
        name, trials, landed, water, hull, touchdown, lost, timed_out, nonfinite = line.split()
        s = seeds[name]
        assert int(lost) == np.sum(s % 4 == 3) and int(touchdown) == np.sum((s % 4 != 3) & (s % 7 == 5))
        assert int(landed) + int(lost) + int(touchdown) == int(trials) == 8 and water == hull == timed_out == "0"
    summary = next(line for line in out.splitlines() if line.split()[:1] == ["calm"])
    assert "62.5 [30.6, 86.3] (100)" in summary  # 5 of 8 landed, Wilson 95 %; the paper's 5 of 5


def test_wilson_interval() -> None:
    from nest_mjx.evaluation.metrics import wilson_interval

    for k, n in [(0, 1), (1, 1), (15, 15), (0, 15), (7, 15), (999, 1000), (500, 1000)]:
        ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert wilson_interval(k, n) == pytest.approx((ci.low, ci.high), rel=1e-9, abs=1e-12)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_degrade_builds_the_env_and_is_recorded(eval_cli, fake_mission, tmp_path: Path) -> None:
    doc = _run_json(eval_cli, tmp_path, "--controller", "locked", "--trials", "1", "--degrade", "thermal",
                    "--sensors", "ideal", "--seed", "4")
    assert fake_mission.envs == [dict(stabiliser="locked", sensors=SENSOR_SUITES["ideal"], degrade="thermal",
                                      warmup_s=40.0)]
    assert doc["run"]["degrade"] == "thermal" and all(r["degrade"] == "thermal" for r in doc["trials"])
    np.testing.assert_array_equal(fake_mission.calls[0]["seeds"], 4 + np.arange(3))


def test_a_learned_lander_plugs_in(eval_cli, fake_mission, tmp_path: Path, monkeypatch, capsys) -> None:
    """`--lander PATH` (and the default weights/lander.npz where it exists) goes through
    `agents.inference.load_lander` to `run_missions` untouched when it has init and act."""
    import hashlib

    import agents.inference

    path = tmp_path / "lander.npz"
    path.write_bytes(b"weights")
    lander = types.SimpleNamespace(init=lambda n: (), act=lambda obs, memory: (None, memory))
    monkeypatch.setattr(agents.inference, "load_lander", lambda p: lander if p == str(path) else pytest.fail(p),
                        raising=False)
    for args in (["--lander", str(path)], []):
        monkeypatch.setattr(eval_cli, "DEFAULT_LANDER", str(path))
        doc = _run_json(eval_cli, tmp_path, "--controller", "locked", "--trials", "1", *args)
        assert fake_mission.calls[-1]["lander"] is lander
        assert (doc["run"]["lander"], doc["run"]["lander_weights"]) == ("learned", str(path))
        assert doc["run"]["lander_weights_sha256"] == hashlib.sha256(b"weights").hexdigest()
        assert f"lander learned ({path})" in capsys.readouterr().out


def test_a_learned_lander_not_available_yet_is_one_line(eval_cli, fake_mission, tmp_path: Path, monkeypatch,
                                                        capsys) -> None:
    import agents.inference

    path = tmp_path / "lander.npz"
    path.write_bytes(b"weights")
    monkeypatch.delattr(agents.inference, "load_lander", raising=False)
    for args in (["--lander", str(path)], []):
        monkeypatch.setattr(eval_cli, "DEFAULT_LANDER", str(path))
        with pytest.raises(SystemExit) as exc:
            eval_cli.main(["--controller", "locked", *args])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and not fake_mission.calls and len(err.splitlines()) == 1
        assert err.startswith(f"eval.py: --lander {str(path)!r}: learned lander not available yet")


def test_the_mission_progress_bar(eval_cli, fake_mission, monkeypatch, capsys) -> None:
    monkeypatch.setattr(sys, "stderr", _Terminal())
    assert eval_cli.main(["--controller", "pid", "--trials", "2", "--lander", "scripted"]) == 0
    assert "6/6" in sys.stderr.getvalue() and "pid, scripted" in sys.stderr.getvalue()
    assert "\r" not in capsys.readouterr().out


def test_outcomes_are_the_landing_outcomes() -> None:
    from nest_mjx.uav.outcome import LandingOutcome

    assert report.OUTCOMES == tuple(o.name.lower() for o in LandingOutcome if o != LandingOutcome.FLYING)


def test_references_and_forced_degradations(eval_cli) -> None:
    """The lander protocol's two references, and `--degrade`: the named modality dropped in every episode's draw,
    the others as the suite draws them."""
    import jax
    import jax.numpy as jnp

    from nest_mjx.control.landers import ACTION_IDS, FAST_BEYOND, scripted_lander
    from nest_mjx.evaluation import mission
    from nest_mjx.rendering import MODALITIES, RENDER_SUITES, RenderConfig, draw_degradation

    assert mission.forced_suite("none") == RENDER_SUITES["as-built"]
    assert tuple(mission.DEGRADE_MODALITY) == eval_cli.DEGRADES
    for name, modality in (("visual", "rgb"), ("thermal", "thermal"), ("lidar", "lidar")):
        suite = mission.forced_suite(name)
        for m, faults, base in zip(MODALITIES, suite.faults(), RENDER_SUITES["as-built"].faults(), strict=True):
            assert faults.p_dropped == (1.0 if m == modality else base.p_dropped) and faults.noise == base.noise
        dropped = jax.vmap(lambda k: draw_degradation(suite, k).dropped)(jax.random.split(jax.random.PRNGKey(0), 8))
        np.testing.assert_array_equal(np.asarray(dropped), np.tile(np.array(MODALITIES) == modality, (8, 1)))

    n = 2
    truth = {"pad_offset": jnp.array([[2.0, 0.0, -5.0], [0.0, 0.0, -0.1]]), "rel_vel": jnp.zeros((n, 3)),
             "pad_vel": jnp.zeros((n, 3))}
    scripted = mission.ScriptedLander()
    assert scripted.privileged
    ids, memory = scripted.act({"truth": truth}, scripted.init(n))
    np.testing.assert_array_equal(ids, jax.vmap(scripted_lander)(truth))
    np.testing.assert_array_equal(memory, np.full(n, FAST_BEYOND, np.float32))
    # the switch rides in the memory: one hash (one compiled flight) for every value, and each value acts as its own
    sooner, later = mission.ScriptedLander(fast_beyond=0.25), mission.ScriptedLander(fast_beyond=0.5)
    assert sooner == scripted == later and hash(sooner) == hash(scripted) == hash(later)
    far = {"pad_offset": jnp.array([[0.4, 0.0, -1.0]]), "rel_vel": jnp.zeros((1, 3)), "pad_vel": jnp.zeros((1, 3))}
    coarse, fine = (lander.act({"truth": far}, lander.init(1))[0] for lander in (sooner, later))
    assert coarse == ACTION_IDS["forward"] and fine == ACTION_IDS["forward_slow"]  # 0.4 m: beyond 0.25, within 0.5
    render = RenderConfig()
    classical = mission.ClassicalLander(0.1, render)
    assert not getattr(classical, "privileged", False) and hash(classical) == hash(mission.ClassicalLander(0.1, render))
    obs = {"rgb": jnp.zeros((n, 64, 64, 3)), "thermal": jnp.zeros((n, 32, 32)), "lidar": jnp.full((n, 16, 64), 5.0),
           "mask": jnp.ones((n, 3)), "nav": jnp.zeros((n, 13))}
    ids, (sensed, switch) = classical.act(obs, classical.init(n))
    assert ids.shape == (n,) and ids.dtype == jnp.int32 and sensed.offset.shape == (n, 2)
    np.testing.assert_array_equal(switch, np.full(n, FAST_BEYOND, np.float32))
    sooner = mission.ClassicalLander(0.1, render, fast_beyond=0.25)  # its switch rides in the memory, as above
    assert sooner == classical and hash(sooner) == hash(classical)
    np.testing.assert_array_equal(sooner.act(obs, sooner.init(n))[1][1], np.full(n, 0.25, np.float32))



def test_a_learned_lander_file_runs_as_its_greedy_actor(eval_cli, tmp_path: Path) -> None:
    """A file `agents.inference.load_lander` reads (a tiny random lander) is, for the mission, its greedy JAX lander,
    its memory carried from zeros, and picks the actions the numpy-only lander picks."""
    import jax.numpy as jnp

    from agents.inference import load_lander
    from agents.jax_policy import JaxLander
    from agents.lander_inference import LanderPolicy, LanderSpec, weight_shapes

    rng = np.random.default_rng(0)
    weights = {k: rng.normal(0.0, 0.3, shape).astype(np.float32)
               for k, shape in weight_shapes(LanderSpec(memory=1), 16, 32, 1, 14).items()}
    path = tmp_path / "lander.npz"
    LanderPolicy.from_parts(LanderSpec(memory=1), weights | {"nav_mean": np.zeros(13, np.float32),
                                                     "nav_std": np.ones(13, np.float32)}).save(str(path))
    loaded = load_lander(str(path))
    lander = eval_cli.learned_lander(loaded)
    assert isinstance(lander, JaxLander) and lander.init(4).shape == (4, 16)
    obs = {"rgb": rng.uniform(size=(4, 64, 64, 3)), "thermal": rng.uniform(size=(4, 32, 32)),
           "lidar": rng.uniform(0.0, 12.0, size=(4, 16, 64)), "mask": np.array([[1, 1, 1], [0, 1, 1], [1, 0, 1], [1, 1, 0]]),
           "nav": rng.normal(size=(4, 13))}
    obs = {k: v.astype(np.float32) for k, v in obs.items()}
    ids, memory = lander.act({k: jnp.asarray(v) for k, v in obs.items()}, lander.init(4))
    expected, numpy_memory = loaded.step(obs, loaded.initial_memory((4,)))
    np.testing.assert_array_equal(np.asarray(ids), np.argmax(expected, axis=-1))
    np.testing.assert_allclose(np.asarray(memory), numpy_memory, atol=1e-5)
    ids, _ = lander.act({k: jnp.asarray(v) for k, v in obs.items()}, memory)
    np.testing.assert_array_equal(np.asarray(ids), loaded.act(obs, numpy_memory))
    protocol = types.SimpleNamespace(init=lambda n: (), act=lambda o, m: (None, m))
    assert eval_cli.learned_lander(protocol) is protocol


@pytest.mark.parametrize("env, expected", [({}, "default"), ({"NEST_MJX_JAX_CACHE": "off"}, None),
                                           ({"NEST_MJX_JAX_CACHE": "/tmp/elsewhere"}, "/tmp/elsewhere")])
def test_the_scripts_keep_compiled_programs_where_asked(monkeypatch, env: dict, expected: str | None) -> None:
    """train.py and eval.py give JAX a persistent compilation cache (a resumed run loads its programs): by default
    under ~/.cache, elsewhere or not at all as NEST_MJX_JAX_CACHE says, and never over a folder JAX already has."""
    import jax

    from nest_mjx import cli

    kept = jax.config.jax_compilation_cache_dir  # this session's (conftest.py)
    assert kept
    monkeypatch.delenv("NEST_MJX_JAX_CACHE", raising=False)
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    try:
        cli.use_compilation_cache()
        assert jax.config.jax_compilation_cache_dir == kept
        jax.config.update("jax_compilation_cache_dir", None)
        cli.use_compilation_cache()
        assert jax.config.jax_compilation_cache_dir == (cli.DEFAULT_CACHE if expected == "default" else expected)
    finally:
        jax.config.update("jax_compilation_cache_dir", kept)
