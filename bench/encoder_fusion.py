"""The Nest attitude estimate through the hull: the blend weight, chosen from a grid, and what it buys each controller.

    python bench/encoder_fusion.py [--seas 12] [--seconds 100] [--controllers pid feedforward pid_ff sac] [--json FILE]

Part 1 (the weight, `SensorSuite.encoder_weight`): every controller rides tuning seas
(calm / moderate / rough x directions over the full circle; seeds never used by the
evaluation or the other tuners) with the platform filter alone (weight 0), and every
control step after the warm-up records the true plate roll/pitch, the platform filter's
and the one through the hull (vessel filter (x) leg encoders, `nest_mjx.sim.nest_attitude`).
Each weight of the grid is scored by the rms roll/pitch error of the blend over all of
them; the winner is the weight the simulator ships. 0 and 1 are the physical bounds of
the grid (one estimate alone).

Part 2 (what it buys): every controller again on the same seas, closed loop with the
winning weight, against weight 0: mean Nest tilt from ground truth.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from eval import policy_stabiliser  # noqa: E402
from nest_mjx.control.stabilisers import baseline, closed_loop  # noqa: E402
from nest_mjx.sensors.settling import WARMUP_S  # noqa: E402
from nest_mjx.evaluation.trials import run_trials, sea_states, trial_start  # noqa: E402
from nest_mjx.rotations import rpy_from_quat  # noqa: E402
from nest_mjx.sensors.suite import SensorSuite  # noqa: E402
from nest_mjx.sim.nest_attitude import platform_rp_through_hull  # noqa: E402
from nest_mjx.sim.simulator import SimConfig, Simulator  # noqa: E402

TUNING_SEED = 3_000_000  # apart from the evaluation's (0 .. 3N), the baselines' (10**6) and the cold start's (2 * 10**6)
GRID = tuple(np.round(np.arange(0.0, 1.0001, 0.1), 2))


def tuning_seas(count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`count` seas as (wind speed, direction deg, seed): calm / moderate / rough x directions over the full circle
    (offset from the cold start's)."""
    per = max(1, count // 3)
    wind = np.repeat([2.0, 4.0, 6.0], per)
    direction = np.tile(np.arange(per) * 360.0 / per, 3) + 33.75
    return wind, direction, TUNING_SEED + np.arange(wind.size)


def estimates_along(sim: Simulator, stabiliser, seas, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """One run of every sea from power-on (the trials' sensor seeds); per scored step the Nest tilt (T, B) deg
    and the plate roll/pitch estimates (T, B, 3, 2) rad: true, the platform filter's, through the hull."""
    dt, geom = sim.config.control_dt, sim.config.vessel.nest

    def estimates(state):
        truth = rpy_from_quat(sim.layout.plate_motion(state.data).quat)[:2]
        own = rpy_from_quat(state.sensors.platform_attitude.quat)[:2]
        return jnp.stack([truth, own, platform_rp_through_hull(state.sensors, state.readings.encoder_rph, geom)])

    def run(sea):
        state = trial_start(sim, sea)
        record = lambda s: (jax.vmap(sim.tilts)(s)[1], jax.vmap(estimates)(s))  # noqa: E731
        return closed_loop(sim, stabiliser, state, round(seconds / dt), record)

    nest, est = jax.jit(run)(sea_states(*seas))
    skip = round(WARMUP_S / dt)
    return np.degrees(np.asarray(nest)[skip:]), np.asarray(est)[skip:]


def mean_nest_tilt(sim: Simulator, name: str, stabiliser, seas, seconds: float) -> float:
    """Mean Nest tilt (deg) over the seas' trials (`run_trials`: the same sensor seeds and scored window)."""
    return float(np.mean(run_trials(name, *seas, scored_s=seconds - WARMUP_S, stabiliser=stabiliser, sim=sim)["mean_nest_tilt_deg"]))


def blend_errors(est: np.ndarray) -> dict[float, float]:
    """rms roll/pitch error (deg) of the blend (1 - w) own + w through-hull, per grid weight; est (T, B, 3, 2)."""
    truth, own, hull = est[..., 0, :], est[..., 1, :], est[..., 2, :]
    return {float(w): float(np.degrees(np.sqrt(np.mean(((1 - w) * own + w * hull - truth) ** 2)))) for w in GRID}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seas", type=int, default=12, help="tuning seas (a multiple of 3)")
    parser.add_argument("--seconds", type=float, default=100.0, help="run per sea from power-on, s (scored after WARMUP_S)")
    parser.add_argument("--controllers", nargs="+", default=["pid", "feedforward", "pid_ff", "sac"])
    parser.add_argument("--weights", default=str(ROOT / "weights" / "stabiliser.npz"), help="the SAC policy")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    from agents.inference import Policy

    start = time.perf_counter()
    seas = tuning_seas(args.seas)
    base = Simulator(SimConfig(sensors=dataclasses.replace(SensorSuite(), encoder_weight=0.0)))

    def stabiliser(name: str, sim: Simulator):
        return policy_stabiliser(Policy.load(args.weights)) if name == "sac" else baseline(name, sim)

    record = {"device": jax.devices()[0].device_kind, "seas": int(seas[0].size), "seconds": args.seconds,
              "warmup_s": WARMUP_S, "per_controller": {}}
    errors, nest_at_zero = {}, {}
    for name in args.controllers:
        nest, est = estimates_along(base, stabiliser(name, base), seas, args.seconds)
        errors[name], nest_at_zero[name] = blend_errors(est), float(nest.mean())
        print(f"{name:12s} rms estimate error (deg) by weight: "
              + " ".join(f"{w:.1f}:{e:.3f}" for w, e in errors[name].items()), flush=True)
    pooled = {w: float(np.sqrt(np.mean([errors[n][w] ** 2 for n in errors]))) for w in map(float, GRID)}
    winner = min(pooled, key=pooled.get)
    edge = "none" if GRID[0] < winner < GRID[-1] else f"{winner} (a physical bound: one estimate alone)"
    print(f"pooled rms error by weight: {' '.join(f'{w:.1f}:{e:.3f}' for w, e in pooled.items())}")
    print(f"winner encoder_weight {winner}; on a grid edge: {edge}; shipped {SensorSuite().encoder_weight}")
    fused = Simulator(SimConfig(sensors=dataclasses.replace(SensorSuite(), encoder_weight=winner)))
    for name in args.controllers:
        nest = mean_nest_tilt(fused, name, stabiliser(name, fused), seas, args.seconds)
        record["per_controller"][name] = {"blend_error_deg": errors[name], "nest_tilt_deg_weight0": nest_at_zero[name],
                                          "nest_tilt_deg_winner": nest}
        print(f"{name:12s} mean Nest tilt (deg): weight 0 {nest_at_zero[name]:.3f}, weight {winner} {nest:.3f}", flush=True)
    record.update(pooled_error_deg=pooled, winner=winner, edge=edge, wall_s=time.perf_counter() - start)
    print(f"({record['wall_s']:.0f} s)")
    if args.json:
        args.json.write_text(json.dumps(record, indent=2))


if __name__ == "__main__":
    main()
