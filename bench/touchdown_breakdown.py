"""How the landings that failed at touchdown failed, per lander: too fast down, too fast across, or not settled.

    python bench/touchdown_breakdown.py A.json.gz [B.json.gz ...] [--sea rough]

Reads `eval.py --json` mission records and prints, per record, one markdown row for the sea state asked: the trials
judged crashed_touchdown, split by the first rule of the task that failed (`nest_mjx.uav.outcome`): first contact
faster than the task's limit along the pad's normal, or across it; else, at the settle check, no foot on the pad,
some feet on it, or every foot on it but tilted past the upright limit. Beside it, the landed trials' touchdown
speeds relative to the pad (median and 90th percentile, down and across). Why: the learned lander's rough-sea
failures are mostly touchdowns (BENCHMARKS.md, "Training the lander"), and which limit they break says what to
change.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from bench.paired_trials import read_record  # noqa: E402
from nest_mjx.evaluation.paper import SEA_STATES  # noqa: E402

HEADER = ("| lander (record) | crashed at touchdown | too fast down | too fast across | then off the pad (no foot on it) "
          "| then partly on it | then tipped over | landed: down m/s (median, p90) | landed: across m/s (median, p90) |\n"
          "|---|---|---|---|---|---|---|---|---|")


def breakdown(trials: list[dict], task: dict) -> dict:
    """The counts and the landed trials' touchdown speeds of one sea state's trials, under the record's task limits."""
    crashed = [t for t in trials if t["outcome"] == "crashed_touchdown"]
    down = np.array([t["touchdown_vertical_mps"] for t in crashed], float)
    across = np.array([t["touchdown_horizontal_mps"] for t in crashed], float)
    fast_down = down > task["touchdown_vertical"]
    fast_across = ~fast_down & (across > task["touchdown_horizontal"])
    settled = ~fast_down & ~fast_across
    feet = np.array([t["settle_feet_on_pad"] for t in crashed], float)
    landed = [t for t in trials if t["outcome"] == "landed"]
    speeds = {k: np.array([t[f"touchdown_{k}_mps"] for t in landed], float) for k in ("vertical", "horizontal")}
    return {"crashed_touchdown": len(crashed), "too_fast_down": int(fast_down.sum()),
            "too_fast_across": int(fast_across.sum()), "off_pad": int(np.sum(settled & (feet == 0))),
            "partly_on_pad": int(np.sum(settled & (feet > 0) & (feet < 4))), "tipped": int(np.sum(settled & (feet == 4))),
            "landed": len(landed),
            **{f"landed_{k}_mps": [float(np.median(v)), float(np.percentile(v, 90))] if v.size else [np.nan, np.nan]
               for k, v in speeds.items()}}


def row(name: str, counts: dict) -> str:
    """One markdown row of `breakdown`'s counts."""
    speed = lambda k: "{:.2f}, {:.2f}".format(*counts[f"landed_{k}_mps"])  # noqa: E731
    return (f"| {name} | {counts['crashed_touchdown']} | {counts['too_fast_down']} | {counts['too_fast_across']} | "
            f"{counts['off_pad']} | {counts['partly_on_pad']} | {counts['tipped']} | {speed('vertical')} | "
            f"{speed('horizontal')} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("records", nargs="+", type=Path)
    parser.add_argument("--sea", default="rough", choices=list(SEA_STATES))
    args = parser.parse_args(argv)
    missing = [str(path) for path in args.records if not path.is_file()]
    if missing:
        parser.exit(2, f"touchdown_breakdown.py: error: no record at {', '.join(missing)}\n")
    wind = SEA_STATES[args.sea]
    print(f"{args.sea} seas, trials judged crashed_touchdown by the first limit broken\n\n{HEADER}")
    for path in args.records:
        record = read_record(path)
        trials = [t for t in record["trials"] if t["wind_speed"] == wind]
        print(row(f"{record['run']['lander']} ({path.parent.name}/{path.name})", breakdown(trials, record["run"]["task"])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
