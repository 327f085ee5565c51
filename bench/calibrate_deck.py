"""Deck-tilt calibration sweep: the locked-platform deck tilt of vessel variants vs the paper's table.

    python bench/calibrate_deck.py --scale 0.4 0.8 1.0 1.2 [--seeds 4] [--warmup 10] [--duration 30]
    python bench/calibrate_deck.py --record bench/results/calibration/deck.json   # what README.md quotes

Each variant Froude-scales the default 5 m catamaran by `scale`: lengths x scale, masses
x scale^3 (so the draft scales too), damping coefficients as the force and velocity
scales demand (linear: translation x scale^2.5, rotation x scale^4.5; quadratic: x
scale^2 and x scale^5, so every damping ratio is kept), thrust x scale^3 and the wave
tile's minimum with the hull; the Nest is unchanged. It runs the paper's 15 conditions
(fetch-limited seas, `waves.sea_state.FETCH_M`) with `--seeds` wave seeds each, platform
locked, printing the mean deck tilt per sea state next to the paper's (0.62 / 2.11 /
2.97 deg).

`--record PATH` runs what README.md's "Calibration" quotes and writes it as JSON: the
default vessel on the paper's 15 trials exactly as `python eval.py --controller locked
--trials paper --mission off` runs them (seeds 0..14, `WARMUP_S` unscored, 60 s scored), and the
`RECORD_SCALES` sweep and the `RECORD_WHAT_IFS` (each calibration choice undone) at `--seeds 2
--warmup 8 --duration 20`, with the commit and the
fingerprint of the settings it ran (`config_fingerprint`). The numbers live in the record,
not here: tests/test_document_numbers.py checks the README against the record and the
record's fingerprint against the code's current settings.
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import subprocess
import time

import numpy as np

from nest_mjx.vessel.hull import HullParams
from nest_mjx.vessel.hydrostatics import DampingParams
from nest_mjx.sim.simulator import SimConfig, Simulator
from nest_mjx.control.stabilisers import baseline
from nest_mjx.evaluation.report import paper_plan
from nest_mjx.sensors.settling import WARMUP_S
from nest_mjx.evaluation.trials import rollout_metrics_jit, run_trials, sea_states
from nest_mjx.vessel.mjcf import VesselConfig
from waves import WaveGrid
from waves.sea_state import FETCH_M
from waves.spectra import OMEGA_C_FULLY_DEVELOPED

PAPER_MEANS = {2.0: 0.62, 4.0: 2.11, 6.0: 2.97}
RECORD_SCALES = (0.4, 0.8, 1.0, 1.2)  # a 2, 4, 5 and 6 m hull
#: The record's what-ifs, each one choice undone: name -> (scale, sweep keywords).
RECORD_WHAT_IFS = {
    "2 m hull, no pressure decay": (0.4, {"pressure_decay": False}),
    "5 m hull, no pressure decay": (1.0, {"pressure_decay": False}),
    "5 m hull, fully developed seas": (1.0, {"fully_developed": True}),
}
SWEEP = {"seeds": 2, "warmup": 8.0, "duration": 20.0}  # the sweep's protocol in the record
SEA_NAMES = {2.0: "calm", 4.0: "moderate", 6.0: "rough"}


def config_fingerprint(config: SimConfig = SimConfig()) -> str:
    """SHA-256 of the settings a locked-deck trial depends on: the vessel (hull, Nest, physics), the wave grid,
    the hull damping and windage, the pressure decay, the control step and the low-level layers (the position
    hold), the GPS and compass it holds station on, the fetch and the trials' warm-up. A change to any of them
    makes the calibration record stale. Left out: the IMUs and attitude filters, which a locked Nest never reads."""
    fields = (config.vessel, config.grid, config.control_dt, config.low_level, config.damping, config.wind,
              config.payload, config.pressure_decay, config.sensors.gps)
    text = repr((fields, FETCH_M, WARMUP_S))
    return hashlib.sha256(text.encode()).hexdigest()


def _per_sea(winds: np.ndarray, deck: np.ndarray) -> dict[str, float]:
    return {SEA_NAMES[w]: round(float(deck[winds == w].mean()), 4) for w in PAPER_MEANS}


def scaled_config(scale: float) -> SimConfig:
    """The default simulator with the vessel Froude-scaled by `scale` (the Nest unchanged)."""
    hull, vessel, damping, grid = HullParams(), VesselConfig(), DampingParams(), WaveGrid()
    lengths = ("length", "beam_overall", "hull_beam", "depth", "bow_rocker", "kg", "radius_roll", "radius_pitch", "radius_yaw")
    hull = dataclasses.replace(hull, mass=hull.mass * scale**3, **{n: getattr(hull, n) * scale for n in lengths})
    vessel = dataclasses.replace(
        vessel, hull=hull, thrust_max=vessel.thrust_max * scale**3,
        thruster_arm_x=vessel.thruster_arm_x * scale, thruster_arm_y=vessel.thruster_arm_y * scale,
    )
    linear = (2.5, 2.5, 2.5, 4.5, 4.5, 4.5)
    quadratic = (2.0, 2.0, 2.0, 5.0, 5.0, 5.0)
    damping = DampingParams(
        linear=tuple(c * scale**e for c, e in zip(damping.linear, linear)),
        quadratic=tuple(c * scale**e for c, e in zip(damping.quadratic, quadratic)),
    )
    grid = dataclasses.replace(grid, body_length_m=hull.length, min_tile_m=4.0 * hull.length)
    return SimConfig(vessel=vessel, grid=grid, damping=damping)


def sweep(scale: float, seeds: int, warmup: float, duration: float, pressure_decay: bool = True,
          fully_developed: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(winds, mean deck tilt in deg) of every trial of one Froude-scaled vessel; the what-ifs of the choices:
    `pressure_decay` False (hydrostatic under the local surface), `fully_developed` seas (Omega_c 0.84)."""
    winds = np.repeat([2.0, 4.0, 6.0], 5 * seeds)
    directions = np.tile(np.repeat([0.0, 22.5, 45.0, 67.5, 90.0], seeds), 3)
    sim = Simulator(dataclasses.replace(scaled_config(scale), pressure_decay=pressure_decay))
    stabiliser, params, memory = baseline("locked", sim)
    dt = sim.config.control_dt
    sea = sea_states(winds, directions, np.arange(winds.size))
    if fully_developed:
        sea = sea._replace(omega_c=np.full(winds.size, OMEGA_C_FULLY_DEVELOPED, np.float32))
    out = rollout_metrics_jit(sim, stabiliser, params, memory, sea, round(warmup / dt), round(duration / dt))
    return winds, np.degrees(np.asarray(out["mean_deck_tilt"]))


def commit_hash() -> str | None:
    """The checked-out commit (the record's provenance), None outside a git work tree."""
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None


def write_record(path: str) -> None:
    """Run the paper's trials (eval.py's protocol) and the RECORD_SCALES sweep; write them with their provenance."""
    start = time.perf_counter()
    plan = paper_plan(0)
    out = run_trials("locked", plan.wind_speed, plan.wind_direction_deg, plan.seeds, warmup_s=WARMUP_S, scored_s=60.0)
    deck = out["mean_deck_tilt_deg"]
    paper = {SEA_NAMES[w]: p for w, p in PAPER_MEANS.items()}
    ours = _per_sea(plan.wind_speed, deck)
    record = {
        "what": "locked-platform mean deck tilt (deg) per sea state, mean of the five directions",
        "machine": "CPU",
        "commit": commit_hash(),
        "config_fingerprint": config_fingerprint(),
        "paper": paper,
        "paper_trials": {
            "command": "python eval.py --controller locked --trials paper --mission off",
            "seeds": [int(s) for s in plan.seeds], "warmup_s": WARMUP_S, "scored_s": 60.0,
            "deck_tilt_deg": ours,
            "relative_to_paper_pct": {k: round(100.0 * (ours[k] / paper[k] - 1.0), 1) for k in paper},
            "per_trial_deck_tilt_deg": [round(float(d), 4) for d in deck],
        },
        "scale_sweep": {
            "command": "python bench/calibrate_deck.py --scale " + " ".join(f"{s:g}" for s in RECORD_SCALES)
            + f" --seeds {SWEEP['seeds']} --warmup {SWEEP['warmup']:g} --duration {SWEEP['duration']:g}",
            "hull_length_m": {f"{s:g}": round(HullParams().length * s, 3) for s in RECORD_SCALES},
            "deck_tilt_deg": {f"{s:g}": _per_sea(*sweep(s, **SWEEP)) for s in RECORD_SCALES},
            "what_ifs_deck_tilt_deg": {name: _per_sea(*sweep(s, **SWEEP, **kw)) for name, (s, kw) in RECORD_WHAT_IFS.items()},
        },
    }
    record["wall_s"] = round(time.perf_counter() - start, 1)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        json.dump(record, f, indent=1)
        f.write("\n")
    print(json.dumps(record["paper_trials"]["deck_tilt_deg"]), json.dumps(record["scale_sweep"]["deck_tilt_deg"]))
    print(f"wrote {path} [{record['wall_s']:.0f} s]")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, nargs="+", default=[1.0])
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--warmup", type=float, default=10.0)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--record", metavar="PATH", help="write the README's calibration record (ignores the rest)")
    args = parser.parse_args()
    if args.record:
        write_record(args.record)
        return
    for scale in args.scale:
        start = time.perf_counter()
        winds, deck = sweep(scale, args.seeds, args.warmup, args.duration)
        cells = [f"U={w:.0f}: {deck[winds == w].mean():5.2f} deg (paper {p:.2f})" for w, p in PAPER_MEANS.items()]
        print(f"scale {scale:4.2f}  " + "  ".join(cells) + f"  [{time.perf_counter() - start:.0f} s]", flush=True)


if __name__ == "__main__":
    main()
