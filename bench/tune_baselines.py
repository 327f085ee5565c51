"""Honest tuning of the PID and feedforward baselines: a gain grid on seas the evaluation never sees.

    python bench/tune_baselines.py [--controller pid feedforward] [--duration 20]

Tuning seas: U10 = 2, 4, 6 m/s toward 10, 50 and 80 deg with seeds from 1000 on (the
evaluation uses the paper's directions and seeds 0..). Every gain set runs on every
tuning sea in one parallel rollout (gains ride along as per-env params). The score is
the mean over the three sea states of (mean Nest tilt / mean deck tilt), so calm counts
as much as rough; the best set is printed with its per-sea-state Nest tilt.
"""

from __future__ import annotations

import argparse
import itertools
import time

import jax.numpy as jnp
import numpy as np

from nest_mjx.control.stabilisers import FeedforwardGains, PidGains, baseline
from nest_mjx.evaluation.trials import default_simulator, rollout_metrics_jit, sea_states

GRIDS = {
    "pid": (PidGains, {"kp": [2.0, 4.0, 6.0, 9.0, 13.0], "ki": [0.0, 2.0, 6.0], "kd": [0.0, 0.05, 0.15]}),
    "feedforward": (
        FeedforwardGains,
        {"lead": [0.03, 0.065, 0.1, 0.14], "track": [0.3, 0.6, 0.9], "feedback": [0.0, 1.0, 3.0]},
    ),
}
WINDS = (2.0, 4.0, 6.0)
DIRECTIONS = (10.0, 50.0, 80.0)


def tune(controller: str, warmup_s: float, scored_s: float) -> None:
    """Evaluate the whole grid of one controller and print the ranking head."""
    sim = default_simulator()
    stabiliser, _, memory = baseline(controller, sim)
    gains_type, grid = GRIDS[controller]
    combos = list(itertools.product(*grid.values()))
    seas = list(itertools.product(WINDS, DIRECTIONS))
    wind = np.array([w for _ in combos for w, _ in seas])
    direction = np.array([d for _ in combos for _, d in seas])
    params = gains_type(*(jnp.asarray(np.repeat(np.array(combos)[:, i], len(seas)), jnp.float32) for i in range(len(grid))))
    dt = sim.config.control_dt
    start = time.perf_counter()
    out = rollout_metrics_jit(
        sim, stabiliser, params, memory, sea_states(wind, direction, 1000 + np.arange(wind.size) % len(seas)),
        round(warmup_s / dt), round(scored_s / dt), per_env_params=True,
    )
    nest = np.degrees(np.asarray(out["mean_nest_tilt"])).reshape(len(combos), len(WINDS), len(DIRECTIONS)).mean(-1)
    deck = np.degrees(np.asarray(out["mean_deck_tilt"])).reshape(len(combos), len(WINDS), len(DIRECTIONS)).mean(-1)
    score = (nest / deck).mean(-1)
    print(f"{controller}: {len(combos)} gain sets x {len(seas)} seas in {time.perf_counter() - start:.0f} s")
    for i in np.argsort(score)[:5]:
        named = ", ".join(f"{k}={v:g}" for k, v in zip(grid, combos[i]))
        cells = "  ".join(f"U={w:.0f}: {n:.3f}" for w, n in zip(WINDS, nest[i]))
        print(f"  score {score[i]:.3f}  {named}  Nest tilt (deg) {cells}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", nargs="+", default=list(GRIDS), choices=list(GRIDS))
    parser.add_argument("--warmup", type=float, default=10.0)
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()
    for controller in args.controller:
        tune(controller, args.warmup, args.duration)


if __name__ == "__main__":
    main()
