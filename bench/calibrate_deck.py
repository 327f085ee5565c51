"""Deck-tilt calibration sweep: the locked-platform deck tilt of hull variants vs the paper's table.

    python bench/calibrate_deck.py --scale 1.0 1.5 2.0 [--seeds 4] [--warmup 10] [--duration 30]

Each variant scales the default catamaran's dimensions by `scale` (mass by scale^3, so
the draft scales with it; the Nest is unchanged) and runs the paper's 15 conditions with
`--seeds` wave seeds each, platform locked, printing the mean deck tilt per sea state next
to the paper's (0.62 / 2.11 / 2.97 deg).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from nest_mjx.hull import HullParams
from nest_mjx.simulator import SimConfig, Simulator
from nest_mjx.stabilisers import baseline
from nest_mjx.trials import rollout_metrics_jit, sea_states
from nest_mjx.vessel_mjcf import VesselConfig

PAPER_MEANS = {2.0: 0.62, 4.0: 2.11, 6.0: 2.97}


def scaled_hull(scale: float) -> HullParams:
    """The default hull with every length times `scale` and the mass times scale^3."""
    base = HullParams()
    lengths = ("length", "beam_overall", "hull_beam", "depth", "bow_rocker", "kg", "radius_roll", "radius_pitch", "radius_yaw")
    changes = {name: getattr(base, name) * scale for name in lengths}
    return dataclasses.replace(base, mass=base.mass * scale**3, **changes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, nargs="+", default=[1.0])
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--warmup", type=float, default=10.0)
    parser.add_argument("--duration", type=float, default=30.0)
    args = parser.parse_args()
    winds = np.repeat([2.0, 4.0, 6.0], 5 * args.seeds)
    directions = np.tile(np.repeat([0.0, 22.5, 45.0, 67.5, 90.0], args.seeds), 3)
    seeds = np.arange(winds.size)
    for scale in args.scale:
        start = time.perf_counter()
        sim = Simulator(SimConfig(vessel=VesselConfig(hull=scaled_hull(scale))))
        stabiliser, params, memory = baseline("locked", sim)
        dt = sim.config.control_dt
        out = rollout_metrics_jit(sim, stabiliser, params, memory, sea_states(winds, directions, seeds), round(args.warmup / dt), round(args.duration / dt))
        deck = np.degrees(np.asarray(out["mean_deck_tilt"]))
        cells = [f"U={w:.0f}: {deck[winds == w].mean():5.2f} deg (paper {p:.2f})" for w, p in PAPER_MEANS.items()]
        print(f"scale {scale:4.2f}  " + "  ".join(cells) + f"  [{time.perf_counter() - start:.0f} s]", flush=True)


if __name__ == "__main__":
    main()
