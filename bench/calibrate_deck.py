"""Deck-tilt calibration sweep: the locked-platform deck tilt of vessel variants vs the paper's table.

    python bench/calibrate_deck.py --scale 0.4 0.8 1.0 1.2 [--seeds 4] [--warmup 10] [--duration 30]

Each variant Froude-scales the default 5 m catamaran by `scale`: lengths x scale, masses
x scale^3 (so the draft scales too), damping coefficients as the force and velocity
scales demand (linear: translation x scale^2.5, rotation x scale^4.5; quadratic: x
scale^2 and x scale^5, so every damping ratio is kept), thrust x scale^3 and the wave
tile's minimum with the hull; the Nest is unchanged. It runs the paper's 15 conditions
(fetch-limited seas, `waves.sea_state.FETCH_M`) with `--seeds` wave seeds each, platform
locked, printing the mean deck tilt per sea state next to the paper's (0.62 / 2.11 /
2.97 deg). Measured on the 2-core CPU with `--seeds 2 --warmup 8 --duration 20`: scale
0.8 (a 4 m hull) 0.71 / 2.53 / 3.58 deg, scale 1.0 (5 m) 0.50 / 2.19 / 3.31 deg.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from nest_mjx.vessel.hull import HullParams
from nest_mjx.vessel.hydrostatics import DampingParams
from nest_mjx.sim.simulator import SimConfig, Simulator
from nest_mjx.control.stabilisers import baseline
from nest_mjx.evaluation.trials import rollout_metrics_jit, sea_states
from nest_mjx.vessel.mjcf import VesselConfig
from waves import WaveGrid

PAPER_MEANS = {2.0: 0.62, 4.0: 2.11, 6.0: 2.97}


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
        sim = Simulator(scaled_config(scale))
        stabiliser, params, memory = baseline("locked", sim)
        dt = sim.config.control_dt
        out = rollout_metrics_jit(sim, stabiliser, params, memory, sea_states(winds, directions, seeds), round(args.warmup / dt), round(args.duration / dt))
        deck = np.degrees(np.asarray(out["mean_deck_tilt"]))
        cells = [f"U={w:.0f}: {deck[winds == w].mean():5.2f} deg (paper {p:.2f})" for w, p in PAPER_MEANS.items()]
        print(f"scale {scale:4.2f}  " + "  ".join(cells) + f"  [{time.perf_counter() - start:.0f} s]", flush=True)


if __name__ == "__main__":
    main()
