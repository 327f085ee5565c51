"""The README's picture of a rough-sea trial (docs/rough_trial.png), all from one run of one paper trial.

    python bench/rough_trial_picture.py [--controller sac] [--trial 15] [--out docs/rough_trial.png]

Runs paper trial K alone (the same sea, seed and sensors as in `eval.py --trials paper`:
trials do not depend on their batch), then draws an offscreen MuJoCo render of the scored
window's most tilted deck instant on that instant's sea (`nest_mjx.visualisation.picture`,
EGL, no display needed) above the deck and Nest tilt of the whole trial. ~2-4 minutes on a
2-core CPU.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: offscreen, headless

import jax  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from eval import policy_stabiliser, simulator  # noqa: E402
from nest_mjx.evaluation import report, trials  # noqa: E402
from nest_mjx.sensors.settling import WARMUP_S  # noqa: E402
from nest_mjx.visualisation.picture import render_instant  # noqa: E402
from nest_mjx.visualisation.sea_mesh import SeaPatch, sea_frames  # noqa: E402

PATCH = SeaPatch(extent_m=40.0, cells=80)  # finer and wider than the recordings': one frame only


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="sac", choices=trials.CONTROLLERS)
    parser.add_argument("--weights", default=str(ROOT / "weights" / "stabiliser.npz"))
    parser.add_argument("--trial", type=int, default=15, choices=range(1, 16), metavar="K", help="paper trial (1..15)")
    parser.add_argument("--out", default=str(ROOT / "docs" / "rough_trial.png"))
    parser.add_argument("--azimuth", type=float, help="camera azimuth, deg (default: the waves' direction - 65)")
    args = parser.parse_args()

    plan, i = report.paper_plan(0), args.trial - 1
    learned = {}
    if args.controller == "sac":
        from agents.inference import Policy

        learned = {"stabiliser": policy_stabiliser(Policy.load(args.weights))}
    sim = simulator("as-built")
    pick = slice(i, i + 1)
    results = trials.run_trials(args.controller, plan.wind_speed[pick], plan.wind_direction_deg[pick], plan.seeds[pick],
                                sim=sim, trajectory_of=0, **learned)
    trajectory, dt = results["trajectory"], sim.config.control_dt
    deck, nest = np.degrees(trajectory.frames.deck_tilt), np.degrees(trajectory.frames.nest_tilt)
    warmup = round(WARMUP_S / dt)
    step = warmup + int(np.argmax(deck[warmup:]))
    instant = trajectory._replace(frames=jax.tree.map(lambda x: x[step : step + 1], trajectory.frames))
    # Looking nearly across the waves' travel, where the deck's tilt shows.
    azimuth = plan.wind_direction_deg[i] - 65.0 if args.azimuth is None else args.azimuth
    image = render_instant(sim, instant, sea_frames(sim.config.grid, sim.layout, instant, PATCH), 0, azimuth=azimuth,
                           elevation=-14.0)

    deck_mean, nest_mean = results["mean_deck_tilt_deg"][0], results["mean_nest_tilt_deg"][0]
    time_s = (np.arange(deck.size) + 1) * dt
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(12.8, 10.4), height_ratios=[7.2, 3.2])
    top.imshow(image)
    top.set_axis_off()
    top.set_title(f"paper trial {args.trial}: U10 {plan.wind_speed[i]:g} m/s, waves toward {plan.wind_direction_deg[i]:g} deg, "
                  f"{args.controller}; t = {time_s[step]:.2f} s, deck tilt {deck[step]:.1f} deg, Nest {nest[step]:.2f} deg")
    bottom.plot(time_s, deck, lw=0.8, color="0.45", label=f"deck (scored mean {deck_mean:.2f} deg)")
    bottom.plot(time_s, nest, lw=0.8, color="tab:green", label=f"Nest (scored mean {nest_mean:.2f} deg)")
    bottom.axvspan(0.0, WARMUP_S, color="0.9", label="warm-up from sensor power-on (not scored)")
    bottom.axvline(time_s[step], color="tab:red", lw=0.8)
    bottom.set(xlabel="simulated time (s)", ylabel="tilt (deg)", xlim=(0.0, time_s[-1]), ylim=(0.0, None))
    bottom.legend(loc="upper right", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}: trial {args.trial} ({args.controller}), deck {deck_mean:.3f} deg, Nest {nest_mean:.3f} deg, "
          f"rendered at t = {time_s[step]:.2f} s")


if __name__ == "__main__":
    main()
