"""Stabilisers: every active one beats the locked platform in every sea state and cuts its rough-sea Nest tilt to under
a quarter; pid_ff halves the locked Nest's tilt on two rough tuning seas.

One compiled rollout runs all five controllers side by side (a per-env switch, `_switch`), and the tuning seas
under locked and pid_ff in the same batch, so the module costs one compilation. Since the full tuning grid the
baselines and the shipped SAC policy are close (rough Nest tilt over 1000 trials: pid_ff 0.30, pid 0.31, feedforward
0.37 deg, H200; BENCHMARKS.md, "Stabiliser II"), so no ranking among them is asked here. On this module's short
trials (12 s from power-on unscored, 8 s scored) the rough-sea Nest tilt measured 0.48 (pid), 0.49 (pid_ff), 0.52
(sac) and 0.58 deg (feedforward) against 3.32 deg locked (CPU, commit 481681f): 0.14-0.17 x locked, where the test
asks for < 0.25 x, a margin noise does not cross and that a broken feedforward sign or a policy that ignores its
input would (either leaves the Nest near the deck's tilt or worse).
"""

from __future__ import annotations

import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.inference import Policy, base_command
from eval import policy_stabiliser
from nest_mjx.rotations import mat_from_rpy
from nest_mjx.control.stabilisers import StabiliserObs, baseline, levelling_setpoint, linear_form, side_by_side
from nest_mjx.sim.low_level import Command
from nest_mjx.evaluation import trials
from nest_mjx.evaluation.trials import default_simulator, rollout_metrics_jit, run_trials, sea_states

ROOT = Path(__file__).resolve().parents[1]
WINDS = np.repeat([2.0, 4.0, 6.0], 2)
DIRECTIONS = np.tile([0.0, 67.5], 3)
SEEDS = 100 + np.arange(6)
WARMUP_S, SCORED_S = 12.0, 8.0
CONTROLLERS = ("locked", "pid", "feedforward", "pid_ff", "sac")
# Two rough seas of bench/tune_baselines.py's (never the evaluation's), each once under locked and once under pid_ff,
# in the same rollout (test_pid_ff_beats_locked_in_a_rough_sea).
TUNING_WINDS, TUNING_DIRECTIONS, TUNING_SEEDS = np.full(2, 6.0), np.array([105.0, 285.0]), 10**6 + np.array([18, 22])
TUNING_CONTROLLERS = ("locked", "pid_ff")
#: A test-only stabiliser that swings the Nest from one end of its roll to the other: full roll rate one way, then the
#: other, SWING_STEPS control steps each (2 s; the roll workspace is crossed in under 1 s at the full rate), so the
#: legs arrive at their stroke's ends 4 times in the scored 8 s. Index len(CONTROLLERS) of `_switch`.
SWING, SWING_STEPS = "swing", 100


def _swing(params, obs, step):
    """SWING: full roll rate one way for SWING_STEPS control steps, then the other way (memory: the step count)."""
    return Command(jnp.array([jnp.where(step // SWING_STEPS % 2 == 0, 1.0, -1.0), 0.0]), jnp.ones(())), step + 1


def _switch(sim):
    """(one stabiliser that is (*CONTROLLERS, SWING)[i] by its per-env parameter i, its memory): the baselines at their
    tuned defaults, sac the shipped weights/stabiliser.npz (`side_by_side`)."""
    sac = policy_stabiliser(Policy.load(str(ROOT / "weights" / "stabiliser.npz")))
    return side_by_side([baseline(name, sim) for name in CONTROLLERS[:-1]] + [sac, (_swing, (), jnp.zeros((), jnp.int32))])


@pytest.fixture(scope="module")
def results() -> dict[str, dict[str, np.ndarray]]:
    """Per controller, its mean deck and Nest tilts (deg) over the seas; under "tuning", the tuning seas' by controller.
    Every controller on the seas and the tuning seas under locked and pid_ff: one batch, one compilation."""
    sim = default_simulator()
    runs = [(c, WINDS, DIRECTIONS, SEEDS) for c in CONTROLLERS]
    runs += [(c, TUNING_WINDS, TUNING_DIRECTIONS, TUNING_SEEDS) for c in TUNING_CONTROLLERS]
    runs += [(SWING, WINDS[:2], DIRECTIONS[:2], SEEDS[:2])]
    index = {c: i for i, c in enumerate((*CONTROLLERS, SWING))}
    which = jnp.asarray(np.concatenate([np.full(len(seeds), index[c]) for c, _, _, seeds in runs]))
    sea = sea_states(*(np.concatenate([run[i] for run in runs]) for i in (1, 2, 3)))
    dt = sim.config.control_dt
    switch, memory = _switch(sim)
    out = jax.device_get(rollout_metrics_jit(sim, switch, which, memory, sea, round(WARMUP_S / dt),
                                             round(SCORED_S / dt), per_env_params=True))
    assert not out["nonfinite"].any()
    split = np.cumsum([len(run[3]) for run in runs])[:-1]
    deck, nest = (np.split(np.degrees(out[key]), split) for key in ("mean_deck_tilt", "mean_nest_tilt"))
    hits, speed_sum, speed_max = (np.split(out[key], split) for key in ("stop_hits", "stop_hit_speed_sum",
                                                                        "stop_hit_speed_max"))
    tilts = [{"mean_deck_tilt_deg": d, "mean_nest_tilt_deg": t, "stop_hits": h, "stop_hit_speed_sum": s,
              "stop_hit_speed_max": m} for d, t, h, s, m in zip(deck, nest, hits, speed_sum, speed_max)]
    return (dict(zip(CONTROLLERS, tilts)) | {"tuning": dict(zip(TUNING_CONTROLLERS, tilts[len(CONTROLLERS):-1]))}
            | {SWING: tilts[-1]})


@pytest.mark.parametrize("wind", [2.0, 4.0, 6.0])
@pytest.mark.parametrize("controller", ["pid", "feedforward", "pid_ff", "sac"])
def test_active_stabilisers_reduce_nest_tilt(results, controller: str, wind: float) -> None:
    mask = WINDS == wind
    locked = results["locked"]["mean_nest_tilt_deg"][mask].mean()
    active = results[controller]["mean_nest_tilt_deg"][mask].mean()
    assert active < 0.9 * locked


@pytest.mark.parametrize("controller", ["pid", "feedforward", "pid_ff", "sac"])
def test_active_stabilisers_cut_the_rough_tilt_to_a_quarter(results, controller: str) -> None:
    rough = WINDS == 6.0
    locked = results["locked"]["mean_nest_tilt_deg"][rough].mean()
    assert results[controller]["mean_nest_tilt_deg"][rough].mean() < 0.25 * locked, {
        c: results[c]["mean_nest_tilt_deg"][rough] for c in CONTROLLERS}


def test_pid_ff_beats_locked_in_a_rough_sea(results) -> None:
    """Real physics on two rough tuning seas (not the evaluation's), each under `locked` and under `pid_ff`."""
    locked, pid_ff = results["tuning"]["locked"], results["tuning"]["pid_ff"]
    np.testing.assert_allclose(pid_ff["mean_deck_tilt_deg"], locked["mean_deck_tilt_deg"], rtol=0.05)  # the same seas
    assert locked["mean_nest_tilt_deg"].min() > 1.0  # a rough sea: the locked Nest rides the deck
    assert np.all(pid_ff["mean_nest_tilt_deg"] < 0.5 * locked["mean_nest_tilt_deg"]), results["tuning"]


def test_same_seas_for_every_controller(results) -> None:
    # The deck's own motion hardly depends on the Nest: every controller met the same waves.
    decks = np.stack([results[c]["mean_deck_tilt_deg"] for c in CONTROLLERS])
    assert np.allclose(decks, decks[0], rtol=0.05)


def test_stop_hits_count_the_legs_arriving_at_their_stroke_ends(results) -> None:
    # The locked Nest holds its legs at mid-stroke: no hit. The swing drives the Nest from one end of its roll to the
    # other every 2 s: in the scored 8 s (4 swings) each env's legs arrive at a stop at least 4 times, at leg speeds
    # within the drivers' limit (max_leg_speed 0.25 m/s, a little over where the position actuator overshoots).
    assert not results["locked"]["stop_hits"].any()
    swing = results[SWING]
    assert np.all(swing["stop_hits"] >= 4), swing
    mean_speed = swing["stop_hit_speed_sum"] / swing["stop_hits"]
    assert np.all((0.02 < mean_speed) & (mean_speed <= swing["stop_hit_speed_max"])), swing
    assert np.all(swing["stop_hit_speed_max"] < 1.2 * default_simulator().config.vessel.nest.max_leg_speed), swing


def test_trials_do_not_depend_on_batching(results, monkeypatch) -> None:
    # CPU runs go in chunks (and pad the last one); seas and sensor noise come from each trial's own seed, so three
    # trials in chunks of two, through run_trials, match the same trials inside the five-controller batch.
    monkeypatch.setattr(trials, "CPU_CHUNK", 2)
    finished = []
    chunked = run_trials("locked", WINDS[:3], DIRECTIONS[:3], SEEDS[:3], warmup_s=WARMUP_S, scored_s=SCORED_S,
                         progress=finished.append)
    assert finished == [2, 1]  # each chunk's real trials, as they finish (eval.py's progress bar)
    assert not chunked["stop_hits_per_min"].any() and np.isnan(chunked["stop_hit_speed_max_mps"]).all()  # locked
    for key in ("mean_deck_tilt_deg", "mean_nest_tilt_deg"):
        np.testing.assert_allclose(chunked[key], results["locked"][key][:3], rtol=1e-3)


def test_a_sea_of_a_given_wave_age_keeps_it() -> None:
    fetch_limited = sea_states(WINDS[:2], DIRECTIONS[:2], SEEDS[:2])
    given = sea_states(WINDS[:2], DIRECTIONS[:2], SEEDS[:2], omega_c=np.array([0.84, 5.0]))
    np.testing.assert_allclose(given.omega_c, [0.84, 5.0])
    assert np.all((fetch_limited.omega_c > 0.84) & (fetch_limited.omega_c < 5.0))
    np.testing.assert_array_equal(given.key, fetch_limited.key)


def _pair(winds: np.ndarray) -> dict[str, np.ndarray]:
    """run_trials of two locked trials in one chunk: the rollout compiled for test_trials_do_not_depend_on_batching."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(trials, "CPU_CHUNK", 2)
        return run_trials("locked", winds, DIRECTIONS[:2], SEEDS[:2], warmup_s=WARMUP_S, scored_s=SCORED_S)


@pytest.fixture(scope="module")
def healthy_pair() -> dict[str, np.ndarray]:
    return _pair(WINDS[:2])


@pytest.mark.parametrize("fault, wind", [("non-finite", np.nan), ("huge force", 1e30)])
def test_a_physics_fault_ends_its_trial_and_leaves_the_other_bit_identical(healthy_pair, fault: str, wind: float) -> None:
    """Issue 17's physics faults in the evaluation's own run: trial 1's forces made non-finite (a NaN wind) or huge
    (a 1e30 m/s wind: its drag and its waves past float32) from its first step. It is flagged and scored NaN (eval.py counts it `n/f`
    and leaves it out of the means); trial 0 beside it is bit for bit the trial without it."""
    faulty = _pair(np.array([WINDS[0], wind]))
    assert faulty["nonfinite"].tolist() == [False, True] and not healthy_pair["nonfinite"].any()
    for key in ("mean_deck_tilt_deg", "mean_nest_tilt_deg", "below_1deg_pct"):
        assert faulty[key][0] == healthy_pair[key][0] and math.isnan(faulty[key][1]), (fault, key)


def test_levelling_setpoint_cancels_vessel_attitude() -> None:

    vessel = jnp.array([0.08, -0.05])
    rel = levelling_setpoint(vessel)
    plate = mat_from_rpy(vessel[0], vessel[1], 0.0) @ mat_from_rpy(rel[0], rel[1], 0.0)
    # The plate normal is world up, up to the linkage's parasitic yaw (second order, ~1e-4 rad here).
    assert float(jnp.abs(plate[:2, 2]).max()) < 1e-3
    assert float(jnp.abs(mat_from_rpy(vessel[0], vessel[1], 0.0)[:2, 2]).max()) > 0.04


@pytest.mark.parametrize("name", ["pid", "pid_ff"])
def test_the_linear_form_commands_what_the_baseline_does(name: str) -> None:
    """The (A, B, C) a residual policy's file holds for its base, run by `agents.inference.base_command` in numpy,
    gives the jax baseline's commands and integral over 60 steps of random observations, clipped ones included."""
    sim = default_simulator()
    fn, gains, integral = baseline(name, sim)
    form = linear_form(name, sim)
    rng = np.random.default_rng(3)
    memory = np.zeros(2, np.float32)
    clipped = 0
    for _ in range(60):
        parts = rng.normal(size=(6, 2)) * np.array([[0.05], [0.15], [0.01], [0.05], [0.02], [0.3]]).astype(np.float32)
        obs = StabiliserObs(*map(jnp.asarray, parts))
        command, integral = fn(gains, obs, integral)
        expected, memory = base_command(np, form, np.asarray(obs.vector()), memory, np.zeros(2, np.float32))
        np.testing.assert_allclose(expected, np.asarray(command.platform_rate), atol=2e-5)
        np.testing.assert_allclose(memory, np.asarray(integral), atol=1e-6)
        clipped += int(np.any(np.abs(expected) == 1.0))
    assert 0 < clipped < 60  # both sides of the clip were compared
