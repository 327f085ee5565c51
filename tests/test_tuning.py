"""The baselines' gains reproduce: the defaults are the tuner's JSON and its grid checks hold (that pid_ff stabilises a
rough tuning sea is asked in tests/test_stabilisers.py, inside its one compiled five-controller rollout)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from nest_mjx.control.stabilisers import GAINS_TYPES, baseline, tuned_gains_record
from nest_mjx.evaluation.trials import CONTROLLERS, default_simulator


@pytest.fixture(scope="module")
def tuner(load_script):
    return load_script("bench/tune_baselines.py", "tune_baselines")


def test_defaults_are_the_tuned_json() -> None:
    record = tuned_gains_record()
    assert set(record["gains"]) == set(GAINS_TYPES)
    for controller, gains_type in GAINS_TYPES.items():
        assert gains_type()._asdict() == record["gains"][controller], controller  # exactly, field for field
        _, params, _ = baseline(controller, default_simulator())
        assert params == gains_type()
    assert set(GAINS_TYPES) | {"locked", "sac"} == set(CONTROLLERS)


def test_the_json_names_the_command_that_makes_it(tuner) -> None:
    record = tuned_gains_record()
    assert record["command"] == tuner.FULL_COMMAND
    assert tuner.TUNED_JSON.read_text(encoding="utf-8")  # the file the tuner writes is the one the package reads
    if record["provisional"]:
        return
    # A written record: the winners of the grid that is in the tuner now, every gain on its axis.
    assert record["grid"] == tuner.FULL_GRIDS
    for controller, gains in record["gains"].items():
        for name, value in gains.items():
            assert value in tuner.FULL_GRIDS[controller][name], (controller, name, value)


def test_full_grids_cover_every_gain_and_stay_gpu_sized(tuner) -> None:
    envs = 0
    for controller, grid in tuner.FULL_GRIDS.items():
        assert list(grid) == list(GAINS_TYPES[controller]._fields)
        for name, values in grid.items():
            assert values == sorted(set(values)) and len(values) >= 3, (controller, name)
        for name, bound in tuner.PHYSICAL_BOUNDS[controller].items():
            assert bound == min(grid[name]) == 0.0, (controller, name)
        envs += len(tuner.full_points(controller)) * len(tuner.SEAS)
    assert envs <= 20_000  # ~3 minutes on one H100 (bench/tune_baselines.py's docstring)


def test_edge_check_flags_an_edge_winner(tuner) -> None:
    grid = {"kp": [10.0, 20.0, 40.0, 80.0], "ki": [0.0, 1.0, 2.0], "kd": [0.0, 0.05, 0.1]}
    bounds = {"ki": 0.0, "kd": 0.0}
    points = list(itertools.product(*grid.values()))
    p = np.array(points)

    # Optimum beyond the largest kp: flagged; ki at its physical bound 0 is only noted.
    score = (np.log(p[:, 0]) - np.log(200.0)) ** 2 + p[:, 1] + (p[:, 2] - 0.05) ** 2
    _, winner = tuner.best_point(grid, points, score)
    assert winner == {"kp": 80.0, "ki": 0.0, "kd": 0.05}
    flags, notes = tuner.edge_report(grid, winner, bounds)
    assert len(flags) == 1 and flags[0].startswith("kp = 80") and "highest" in flags[0]
    assert len(notes) == 1 and notes[0].startswith("ki = 0") and "physical bound" in notes[0]

    # Optimum inside on every axis: nothing to report.
    score = (np.log(p[:, 0]) - np.log(30.0)) ** 2 + (p[:, 1] - 1.0) ** 2 + (p[:, 2] - 0.05) ** 2
    _, winner = tuner.best_point(grid, points, score)
    assert winner == {"kp": 40.0, "ki": 1.0, "kd": 0.05}
    assert tuner.edge_report(grid, winner, bounds) == ([], [])

    # The lowest edge of an axis without a physical bound is flagged too.
    flags, _ = tuner.edge_report(grid, {"kp": 10.0, "ki": 1.0, "kd": 0.05}, bounds)
    assert len(flags) == 1 and "lowest" in flags[0]


def test_reduced_grid_is_the_defaults_and_their_neighbours(tuner) -> None:
    for controller, grid in tuner.FULL_GRIDS.items():
        defaults = GAINS_TYPES[controller]()._asdict()
        points = tuner.reduced_points(grid, defaults)
        centre = tuple(defaults[k] for k in grid)
        assert points[0] == centre  # the defaults, always; the CPU check asks whether they win
        assert len(points) == len(set(points)) <= 1 + 2 * len(grid)
        for point in points[1:]:
            (axis,) = [i for i, (a, b) in enumerate(zip(point, centre)) if a != b]  # one gain moved
            values = grid[list(grid)[axis]]
            below = [v for v in values if v < centre[axis]]
            above = [v for v in values if v > centre[axis]]
            assert point[axis] in (below[-1:] + above[:1])
    # Off the grid (a provisional value): the nearest grid values on either side.
    grid = {"kp": [32.0, 64.0], "ki": [0.0, 2.0, 4.0]}
    assert tuner.reduced_points(grid, {"kp": 45.0, "ki": 2.0}) == [(45.0, 2.0), (32.0, 2.0), (64.0, 2.0), (45.0, 0.0), (45.0, 4.0)]


def test_tuning_seas_are_unseen_and_cover_the_circle(tuner) -> None:
    winds = sorted({w for w, _, _ in tuner.SEAS})
    assert winds == [2.0, 4.0, 6.0]
    seeds = [s for _, _, s in tuner.SEAS]
    assert min(seeds) >= 10**6 and len(set(seeds)) == len(seeds)  # eval: 0..14 (paper), 0..3N-1 (--trials N)
    directions = sorted({d for _, d, _ in tuner.SEAS})
    assert max(np.diff(directions + [directions[0] + 360.0])) <= 90.0  # the whole circle, no quadrant left out
    cpu = [tuner.SEAS[i] for i in tuner.CPU_SEAS]
    assert sorted({w for w, _, _ in cpu}) == winds and len(set(tuner.CPU_SEAS)) == len(cpu)


def test_scores_are_per_sea_state_ratios(tuner) -> None:
    winds = np.array([2.0, 2.0, 4.0, 6.0])
    nest = np.array([[0.1, 0.3, 1.0, 1.0], [0.2, 0.2, 0.5, 2.0]])
    deck = np.array([[0.5, 0.5, 2.0, 4.0], [0.5, 0.5, 2.0, 4.0]])
    bad = np.array([[False] * 4, [False, False, False, True]])
    out = tuner.scores(nest, deck, bad, winds)
    np.testing.assert_allclose(out["score"][0], np.mean([0.4, 0.5, 0.25]))
    assert out["score"][1] == np.inf  # non-finite physics on any sea disqualifies the point
    out = tuner.scores(nest[:, 3:], deck[:, 3:], bad[:1, 3:].repeat(2, 0), winds[3:])  # one sea state present
    np.testing.assert_allclose(out["score"], [0.25, 0.5])
    change = np.full((2, 4), 0.1)
    change[0, 2] = tuner.CHATTER_MAX + 0.01  # chatters on one sea: disqualified like a non-finite run
    out = tuner.scores(nest, deck, np.zeros_like(bad), winds, change)
    assert out["score"][0] == np.inf and np.isfinite(out["score"][1])


def test_cpu_verdict_tells_a_real_loss_from_a_tie(tuner) -> None:
    winds = np.repeat([2.0, 4.0, 6.0], 2)
    deck = np.ones((3, 6))
    rng = np.random.default_rng(0)
    defaults = 0.3 + 0.05 * rng.standard_normal(6)
    noise = 0.01 * rng.standard_normal(6)
    nest = np.stack([defaults, defaults - 0.05 + noise, defaults - 0.001 + noise])  # a real gain, a tie
    beaten = tuner.verdict(nest, deck, winds)
    assert [i for i, _, _ in beaten] == [1, 2]
    (_, gain1, se1), (_, gain2, se2) = beaten
    assert gain1 > 2 * se1 and gain2 < 2 * se2
    assert tuner.verdict(nest[[1, 0, 2]], deck, winds) == []  # the best point first: nothing beats it
    assert [i for i, _, _ in tuner.verdict(nest, deck, winds, np.array([True, False, True]))] == [2]  # disqualified


def test_cpu_check_keeps_the_full_grids_disqualifications(tuner, capsys) -> None:
    points = [(64.0, 16.0, 6.4), (90.0, 16.0, 6.4), (45.0, 16.0, 6.4)]
    per_sea = [[0.2] * len(tuner.SEAS) for _ in points]
    full = {"points": [list(p) for p in points[::-1]], "score": [0.18, float("inf"), 0.17],  # grid order differs
            "nest_tilt_per_sea_deg": per_sea}
    result = {"nest_per_sea": np.full((3, len(tuner.CPU_SEAS)), 0.2)}
    full["command_change_rms_worst"] = [0.1, 0.33, 0.2]
    disqualified, worst = tuner._compare_with_full(full, points, result)
    assert disqualified.tolist() == [False, True, False] and worst.tolist() == [0.2, 0.33, 0.1]
    assert "differs by at most 0.0000 deg" in capsys.readouterr().out
    assert tuner._compare_with_full(None, points, result)[0].tolist() == [False] * 3


def test_the_residual_grid_picks_the_least_tilt_and_says_whether_it_is_bracketed(load_script) -> None:
    """bench/residual_scale.py on records of a known plan: each reach's paired mean against the base, the lowest
    mean over the sea states chosen, inside the grid or on its edge."""
    grid = load_script("bench/residual_scale.py", "residual_scale_grid")
    winds = (2.0, 4.0, 6.0)  # calm, moderate, rough (nest_mjx.evaluation.paper.SEA_STATES)
    base = [{"wind_speed": w, "wind_direction_deg": float(i), "mean_nest_tilt_deg": 0.2 + 0.01 * i}
            for w in winds for i in range(4)]
    shifted = lambda d: [t | {"mean_nest_tilt_deg": t["mean_nest_tilt_deg"] + d} for t in base]  # noqa: E731
    rows = grid.grid_rows(base, {0.1: shifted(0.004), 0.25: shifted(-0.002), 0.5: shifted(0.001)})
    assert [round(rows[s]["mean_deg"], 6) for s in (0.1, 0.25, 0.5)] == [0.004, -0.002, 0.001]
    assert rows[0.25]["seas"]["rough"]["a_lower_pct"] == 100.0
    assert grid.best_reach(rows) == (0.25, True)
    assert grid.best_reach({s: rows[s] for s in (0.25, 0.5)}) == (0.25, False)
