"""The residual's reach (`train.py --residual-scale`) over a grid: each reach's policy paired with its base on the
same 1000-trial plan, and the reach that leaves the Nest least tilted.

    python bench/residual_scale.py --base bench/results/h200-trials1000-tuned/trials1000_pid_ff.json.gz \\
        0.25=bench/results/h200-stabiliser-residual-3min/trials1000_sac.json.gz 0.1=A.json.gz 0.5=B.json.gz

Each `SCALE=RECORD` is an `eval.py --json` record of a policy trained with `--base pid_ff --residual-scale SCALE`
(`bash bench/gpu_session.sh OUT MINUTES residualgrid`, env RESIDUAL_SCALES). Per reach it prints the paired mean
Nest-tilt difference to the base per sea state with its 95 % CI (`bench/paired_trials.py`) and their mean over the
sea states; the best reach is the lowest mean, and the script says whether the grid brackets it (a neighbour on
either side) or it lies on an edge (then the grid must grow that way before the reach is called tuned).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from paired_trials import load, paired  # noqa: E402


def grid_rows(base: list[dict], grid: dict[float, list[dict]]) -> dict[float, dict]:
    """Per reach: `paired(policy, base)` per sea state and "mean_deg", the mean of the sea states' paired means."""
    rows = {}
    for scale in sorted(grid):
        seas = paired(grid[scale], base)
        rows[scale] = {"seas": seas, "mean_deg": sum(row["mean_deg"] for row in seas.values()) / len(seas)}
    return rows


def best_reach(rows: dict[float, dict]) -> tuple[float, bool]:
    """(the reach of the lowest mean difference, whether the grid holds a reach on each side of it)."""
    best = min(rows, key=lambda scale: rows[scale]["mean_deg"])
    return best, min(rows) < best < max(rows)


def _scale_record(text: str) -> tuple[float, Path]:
    scale, _, path = text.partition("=")
    try:
        value = float(scale)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected SCALE=RECORD, got {text!r}") from None
    if not (0.0 < value <= 1.0 and path):
        raise argparse.ArgumentTypeError(f"expected SCALE=RECORD with SCALE in (0, 1], got {text!r}")
    return value, Path(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", type=Path, required=True, help="the base controller's record on the same plan")
    parser.add_argument("grid", type=_scale_record, nargs="+", metavar="SCALE=RECORD")
    args = parser.parse_args()
    if len(args.grid) < 3:
        parser.error("a grid that can bracket a best reach needs at least three reaches")
    rows = grid_rows(load(args.base), {scale: load(path) for scale, path in args.grid})
    for scale, row in rows.items():
        seas = "  ".join(f"{name} {r['mean_deg']:+.4f} +- {r['ci95_deg']:.4f}" for name, r in row["seas"].items())
        print(f"reach {scale:g}: policy - base (deg)  {seas}  mean {row['mean_deg']:+.4f}")
    best, bracketed = best_reach(rows)
    where = "inside the grid" if bracketed else "on the grid's edge: extend the grid past it before calling it tuned"
    print(f"best reach {best:g} ({where})")


if __name__ == "__main__":
    main()
