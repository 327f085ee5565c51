"""What-if: the scripted lander blind to the pad's motion, as a memoryless lander is, on the same rough trials.

    python bench/pad_motion_blind.py                    # CPU size: the first 32 rough trials, pid_ff deck (~8 min)
    python bench/pad_motion_blind.py --first 1000 --controller sac --json out.json   # GPU size

Both landers fly the guidance (`control.landers.guidance`) on the env's true offset to the pad. The scripted lander
also takes the true velocity relative to the pad and the pad's climb rate; the blind one takes, as its relative
velocity, the UAV's own velocity from its navigation estimate (heading frame), and no climb: what one observation
tells a lander without memory (the pad's sway, 0.3-0.5 m/s in rough seas, takes two frames to see). Printed: landed
of flown, and each one's failed touchdowns split as `bench/touchdown_breakdown.py` splits them. Why: the learned
lander, memoryless, fails its rough-sea touchdowns mostly too fast across the pad (BENCHMARKS.md, "How the rough-sea
touchdowns fail"); if a lander that knows where the pad is but not how it moves fails the same way, the missing
pad motion is the cause.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from typing import Any, Mapping

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from bench.guidance_grid import add_trial_arguments, deck_env  # noqa: E402
from bench.touchdown_breakdown import HEADER, breakdown, row  # noqa: E402
from eval import git_commit  # noqa: E402
from nest_mjx.control.landers import STAND_HEIGHT, guidance, world_to_heading  # noqa: E402
from nest_mjx.evaluation import mission, report  # noqa: E402
from nest_mjx.evaluation.paper import SEA_STATES  # noqa: E402
from nest_mjx.rotations import rpy_from_quat  # noqa: E402


def blind_action(truth: Mapping[str, jax.Array], nav: jax.Array) -> jax.Array:
    """One env's guidance on the true offset, with the UAV's own estimated velocity (heading frame) for the relative
    one and no pad climb: the pad's motion left out."""
    own = world_to_heading(rpy_from_quat(nav[6:10])[2]) @ nav[3:5]
    offset = truth["pad_offset"]
    return guidance(offset[:2], own, -offset[2] - STAND_HEIGHT, jnp.zeros(()))


@dataclasses.dataclass(frozen=True)
class PadMotionBlindLander:
    """`blind_action` as a mission lander (privileged: it reads the truth's offset)."""

    privileged = True

    def init(self, n: int) -> jax.Array:
        return jnp.zeros(n)

    def act(self, obs: Mapping[str, Any], memory: jax.Array) -> tuple[jax.Array, jax.Array]:
        return jax.vmap(blind_action)(obs["truth"], obs["nav"]), memory


def trials(result: dict[str, Any]) -> list[dict]:
    """`run_missions`' arrays as the per-trial dicts `touchdown_breakdown.breakdown` reads."""
    outcome = mission.outcome_names(result["outcome"], result["nonfinite"])
    return [{"outcome": o, "touchdown_vertical_mps": float(v), "touchdown_horizontal_mps": float(h),
             "settle_feet_on_pad": float(f)}
            for o, (v, h), f in zip(outcome, result["touchdown_mps"], result["settle"][:, 0], strict=True)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_trial_arguments(parser)  # the rough seas only
    args = parser.parse_args(argv)
    env = deck_env(parser, args)
    plan = report.random_plan(args.per_sea, args.seed)
    pick = list(SEA_STATES).index("rough") * args.per_sea + np.arange(args.first)
    task = env.task.record()
    flown = {}
    for name, lander in (("scripted", mission.ScriptedLander()), ("pad-motion-blind", PadMotionBlindLander())):
        result = mission.run_missions(env, lander, plan.wind_speed[pick], plan.wind_direction_deg[pick], plan.seeds[pick])
        flown[name] = trials(result)
        print(f"{name}: {sum(t['outcome'] == 'landed' for t in flown[name])}/{len(pick)} landed", flush=True)
    commit, dirty = git_commit()
    print(f"\nrough seas, the first {args.first} of eval.py --trials {args.per_sea} --seed {args.seed}, {args.controller} "
          f"deck; {jax.devices()[0].device_kind}; commit {commit}{' (dirty)' if dirty else ''}\n\n{HEADER}")
    for name, rows in flown.items():
        print(row(name, breakdown(rows, task)))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"command": " ".join(["python", *sys.argv]), "commit": commit, "dirty": dirty,
                       "controller": args.controller, "per_sea": args.per_sea, "first": args.first, "seed": args.seed,
                       "task": task, "trials": flown}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
