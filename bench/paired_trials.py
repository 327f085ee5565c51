"""Two controllers on the same trials, paired per seed: the mean Nest-tilt difference per sea state and its 95 % CI.

    python bench/paired_trials.py A.json[.gz] B.json[.gz]

Reads two `eval.py --json` records of the same plan (the same seeds, winds and directions: checked) and prints,
per sea state, mean(A - B) of each trial's mean Nest tilt with its Student-t 95 % CI half width
(`nest_mjx.evaluation.metrics.summarise`), and the share of trials where A is lower. Pairing removes the seas'
spread that separate CIs carry (BENCHMARKS.md, "Stabiliser II"). For mission records (two landers, or two decks, on
the same seeds) it also counts the trials landed by both, by A only, by B only and by neither, with McNemar's exact
two-sided p-value on the discordant ones (how likely so lopsided a split is if A and B land equally often).
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import os
import sys
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from nest_mjx.evaluation.metrics import summarise  # noqa: E402
from nest_mjx.evaluation.paper import SEA_STATES  # noqa: E402


def read_record(path: Path) -> dict:
    """An `eval.py --json` record (gzipped where the name ends in .gz)."""
    data = path.read_bytes()
    return json.loads(gzip.decompress(data) if path.suffix == ".gz" else data)


def load(path: Path) -> list[dict]:
    """The trials of an `eval.py --json` record."""
    return read_record(path)["trials"]


def _check_same_trials(a: list[dict], b: list[dict]) -> None:
    """Refuse two records of different plans (seeds in the same order: the same winds and directions)."""
    key = lambda t: (t["wind_speed"], t["wind_direction_deg"])  # noqa: E731
    if [key(t) for t in a] != [key(t) for t in b]:
        raise ValueError("the two records are not of the same trials")


def paired(a: list[dict], b: list[dict]) -> dict[str, dict[str, float]]:
    """Per sea state: mean and CI half width of A - B (mean Nest tilt, deg), and the share of trials where A < B."""
    _check_same_trials(a, b)
    rows = {}
    for name, wind in SEA_STATES.items():
        diff = np.array([x["mean_nest_tilt_deg"] - y["mean_nest_tilt_deg"] for x, y in zip(a, b) if x["wind_speed"] == wind])
        mean, half = summarise(diff)
        rows[name] = {"mean_deg": mean, "ci95_deg": half, "a_lower_pct": 100.0 * float(np.mean(diff < 0)), "trials": diff.size}
    return rows


def paired_landings(a: list[dict], b: list[dict]) -> dict[str, dict[str, float]]:
    """Per sea state: trials landed by both, A only, B only, neither, and McNemar's exact two-sided p on the split."""
    _check_same_trials(a, b)
    rows = {}
    for name, wind in SEA_STATES.items():
        pairs = [(bool(x["landed"]), bool(y["landed"])) for x, y in zip(a, b) if x["wind_speed"] == wind]
        a_only, b_only = pairs.count((True, False)), pairs.count((False, True))
        discordant = a_only + b_only
        tail = sum(math.comb(discordant, k) for k in range(min(a_only, b_only) + 1)) / 2.0 ** discordant if discordant else 1.0
        rows[name] = {"both": pairs.count((True, True)), "a_only": a_only, "b_only": b_only,
                      "neither": pairs.count((False, False)), "p_value": min(1.0, 2.0 * tail)}
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path)
    parser.add_argument("b", type=Path)
    args = parser.parse_args()
    a, b = load(args.a), load(args.b)
    for name, row in paired(a, b).items():
        print(f"{name:8s}  A - B {row['mean_deg']:+.4f} +- {row['ci95_deg']:.4f} deg  A lower in {row['a_lower_pct']:.1f} % "
              f"of {row['trials']} trials")
    if all(t.get("landed") is not None for t in a + b):  # missions (a stabiliser-only record holds landed: None)
        for name, row in paired_landings(a, b).items():
            print(f"{name:8s}  landed by both {row['both']}, A only {row['a_only']}, B only {row['b_only']}, "
                  f"neither {row['neither']}  (McNemar exact p = {row['p_value']:.2g})")


if __name__ == "__main__":
    main()
