"""Baseline stabilisers: both active baselines beat the locked platform in every sea state."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from nest_mjx.rotations import mat_from_rpy
from nest_mjx.control.stabilisers import levelling_setpoint
from nest_mjx.evaluation import trials
from nest_mjx.evaluation.trials import run_trials

WINDS = np.repeat([2.0, 4.0, 6.0], 2)
DIRECTIONS = np.tile([0.0, 67.5], 3)
SEEDS = 100 + np.arange(6)


@pytest.fixture(scope="module")
def results() -> dict[str, dict[str, np.ndarray]]:
    return {c: run_trials(c, WINDS, DIRECTIONS, SEEDS, warmup_s=5.0, scored_s=15.0) for c in ("locked", "pid", "feedforward")}


@pytest.mark.parametrize("wind", [2.0, 4.0, 6.0])
@pytest.mark.parametrize("controller", ["pid", "feedforward"])
def test_active_stabilisers_reduce_nest_tilt(results, controller: str, wind: float) -> None:
    mask = WINDS == wind
    locked = results["locked"]["mean_nest_tilt_deg"][mask].mean()
    active = results[controller]["mean_nest_tilt_deg"][mask].mean()
    assert active < 0.9 * locked


def test_same_seas_for_every_controller(results) -> None:
    # The deck's own motion hardly depends on the Nest: every controller met the same waves.
    decks = np.stack([r["mean_deck_tilt_deg"] for r in results.values()])
    assert np.allclose(decks, decks[0], rtol=0.05)


def test_trials_do_not_depend_on_batching(results, monkeypatch) -> None:
    # CPU runs go in chunks (and pad the last one); seas and sensor noise come from each
    # trial's own seed, so three trials in chunks of two match the six-trial batch.
    monkeypatch.setattr(trials, "CPU_CHUNK", 2)
    chunked = run_trials("locked", WINDS[:3], DIRECTIONS[:3], SEEDS[:3], warmup_s=5.0, scored_s=15.0)
    for key in ("mean_deck_tilt_deg", "mean_nest_tilt_deg"):
        np.testing.assert_allclose(chunked[key], results["locked"][key][:3], rtol=1e-3)


def test_levelling_setpoint_cancels_vessel_attitude() -> None:

    vessel = jnp.array([0.08, -0.05])
    rel = levelling_setpoint(vessel)
    plate = mat_from_rpy(vessel[0], vessel[1], 0.0) @ mat_from_rpy(rel[0], rel[1], 0.0)
    # The plate normal is world up, up to the linkage's parasitic yaw (second order, ~1e-4 rad here).
    assert float(jnp.abs(plate[:2, 2]).max()) < 1e-3
    assert float(jnp.abs(mat_from_rpy(vessel[0], vessel[1], 0.0)[:2, 2]).max()) > 0.04
