"""Lander training runs side by side: the share of episodes landed in windows of epochs, from their metrics.csv.

    python bench/training_windows.py A/metrics.csv B/metrics.csv ... [--windows 61-80 81-100 101-112]

Per run and window, one markdown row: the episodes that ended in those epochs, the share of them landed, and the mean
centre distance of the landings (the epochs' own means, averaged). Training episodes fly the stochastic policy on the
run's seas, so this compares runs of one recipe epoch for epoch (same seed, envs and schedule), not landers: that is
what `eval.py`'s greedy trials are for. It can still read a run that stopped before its evaluation.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

HEADER = "| run (metrics) | epochs | episodes | landed (%) | centre distance (m) |\n|---|---|---|---|---|"


def window(text: str) -> tuple[int, int]:
    """'61-80' -> (61, 80), inclusive; argparse's type."""
    first, _, last = text.partition("-")
    try:
        lo, hi = int(first), int(last)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not FIRST-LAST, e.g. 61-80") from None
    if not 1 <= lo <= hi:
        raise argparse.ArgumentTypeError(f"{text!r}: need 1 <= FIRST <= LAST")
    return lo, hi


def rates(rows: list[dict[str, str]], lo: int, hi: int) -> dict[str, float]:
    """The episodes, landed share (%) and mean centre distance (m) of epochs lo-hi of one run's metrics rows."""
    chosen = [r for r in rows if lo <= int(r["epoch"]) <= hi]
    episodes = sum(float(r["episodes"]) for r in chosen)
    landed = sum(float(r["episodes"]) * float(r["landed_pct"]) / 100.0 for r in chosen if r["landed_pct"] != "nan")
    centres = [float(r["center_distance_m"]) for r in chosen if not math.isnan(float(r["center_distance_m"]))]
    return {"epochs": len(chosen), "episodes": episodes, "landed_pct": 100.0 * landed / episodes if episodes else math.nan,
            "center_m": sum(centres) / len(centres) if centres else math.nan}


def row(name: str, rows: list[dict[str, str]], lo: int, hi: int) -> str:
    """One run's window as a markdown row."""
    r = rates(rows, lo, hi)
    return f"| {name} | {lo}-{hi} | {r['episodes']:.0f} | {r['landed_pct']:.1f} | {r['center_m']:.3f} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("metrics", nargs="+", type=Path, help="runs' metrics.csv")
    parser.add_argument("--windows", nargs="+", type=window, default=[(61, 80), (81, 100), (101, 112)])
    args = parser.parse_args()
    runs = {f"{p.parent.name}/{p.name}": list(csv.DictReader(p.open())) for p in args.metrics}
    print(HEADER)
    for lo, hi in args.windows:
        for name, rows in runs.items():
            print(row(name, rows, lo, hi))


if __name__ == "__main__":
    main()
