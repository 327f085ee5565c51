"""Extreme and odd seas: each stabiliser run long in each, for no crash and no NaN, and what the sea costs it.

    python bench/extreme_seas.py [--seconds 3600] [--controllers pid feedforward pid_ff sac] [--json FILE]

The conditions (`CONDITIONS`): no wind; a 15 m/s gale (fetch-limited, as every trial); the rough
wind (6 m/s) with the inverse wave age at both ends of ECKV's range (Omega_c 0.84, fully
developed; 5, very young) instead of the fetch's; and the rough sea travelling toward each of
eight directions around the circle. Each condition is one trial (seed `--seed`, the same seas
for every controller), every controller in one batched `run_trials` (`stabilisers.side_by_side`):
the 40 s warm-up from sensor power-on, then `--seconds` scored, ground truth. Per condition and
controller: mean deck and Nest tilt, efficacy, the share below 1 deg, the legs' stop hits per minute and the leg
speed at the hits (mean, max; `nest_mjx.evaluation.trials.STOP_MARGIN_M`), and whether the physics went non-finite.

Rows outside the model's validity are marked, not dropped (`validity`): with no wind there is no
deck tilt to compensate (efficacy is noise over nothing); where the significant crest (Hs / 2 of
the sea the tile resolves) stands above the deck's freeboard (keel-to-deck depth less the
draft), waves reach a deck whose immersion the hull model does not take (its mesh is a closed
hull, its buoyancy the submerged part of it only).

The issue's run is one simulated hour per condition and controller (`--seconds 3600`: 2 h 35 min on the 2-core
CPU box, niced beside other jobs); README's table says which length it shows and where it ran.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import NamedTuple

import jax
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from eval import git_commit, policy_stabiliser  # noqa: E402
from nest_mjx.control.stabilisers import baseline, side_by_side  # noqa: E402
from nest_mjx.evaluation import trials  # noqa: E402
from nest_mjx.evaluation.metrics import efficacy_pct  # noqa: E402
from nest_mjx.sensors.settling import WARMUP_S  # noqa: E402
from nest_mjx.vessel.hull import HullParams, hull_mesh, hydrostatic_properties  # noqa: E402
from waves import WaveGrid, make_sea_states  # noqa: E402
from waves.field import directional_variance  # noqa: E402
from waves.sea_state import FETCH_M  # noqa: E402
from waves.spectra import OMEGA_C_RANGE, eckv_omega_c_from_fetch  # noqa: E402

ROUGH_WIND = 6.0  # m/s, the paper's rough sea state


class Condition(NamedTuple):
    name: str
    wind_speed: float  # m/s U10
    direction_deg: float  # toward which the waves travel, counter-clockwise from the bow
    omega_c: float | None  # None: the fetch-limited sea of the wind


CONDITIONS: tuple[Condition, ...] = (
    Condition("no wind", 0.0, 0.0, None),
    Condition("gale 15 m/s", 15.0, 0.0, None),
    Condition("rough, Omega_c 0.84", ROUGH_WIND, 0.0, OMEGA_C_RANGE[0]),
    Condition("rough, Omega_c 5", ROUGH_WIND, 0.0, OMEGA_C_RANGE[1]),
    *(Condition(f"rough, toward {d} deg", ROUGH_WIND, float(d), None) for d in range(0, 360, 45)),
)
#: Below this mean deck tilt there is nothing to compensate: it is under the tilt the Nest keeps from its sensors'
#: errors alone (0.5 deg in flat water, this script's no-wind row; pid at the paper's calm 0.23 deg). Chosen, not tuned.
NO_DECK_TILT_DEG = 0.2


def sea_facts(conditions: tuple[Condition, ...], grid: WaveGrid = WaveGrid()) -> list[dict[str, float]]:
    """Per condition: its Omega_c (the fetch-limited one where the condition names none) and the Hs its FFT tile
    resolves (m)."""
    wind = np.array([c.wind_speed for c in conditions], np.float32)
    omega_c = np.array([float(eckv_omega_c_from_fetch(u, FETCH_M)) if c.omega_c is None else c.omega_c
                        for u, c in zip(wind, conditions)], np.float32)
    sea = make_sea_states(wind, np.array([c.direction_deg for c in conditions]), jax.random.PRNGKey(0), omega_c)
    variance, _ = directional_variance(grid, sea)
    hs = 4.0 * np.sqrt(np.asarray(variance, np.float64).reshape(len(conditions), -1).sum(axis=1))
    return [{"omega_c": float(o), "hs_m": float(h)} for o, h in zip(omega_c, hs)]


def freeboard_m(params: HullParams = HullParams()) -> float:
    """Keel-to-deck depth less the flat-water draft of the default hull, m."""
    vertices, faces = hull_mesh(params)
    return params.depth - hydrostatic_properties(params, vertices, faces).draft


def validity(deck_tilt_deg: float, hs_m: float, freeboard: float) -> str:
    """'' inside the model's validity, else why not."""
    if deck_tilt_deg < NO_DECK_TILT_DEG:
        return "no deck tilt to compensate"
    if hs_m / 2.0 > freeboard:
        return "waves over the deck (immersion not modelled)"
    return ""


def run(controllers: list[str], seconds: float, seed: int, weights: str) -> dict:
    """Every controller in every condition, side by side in one batched run: the JSON record."""
    from agents.inference import Policy

    commit, dirty = git_commit()  # the code as it is when the run starts
    facts, freeboard = sea_facts(CONDITIONS), freeboard_m()
    named = [policy_stabiliser(Policy.load(weights)) if c == "sac" else baseline(c, trials.default_simulator())
             for c in controllers]
    act, memory = side_by_side(named)
    which = np.repeat(np.arange(len(controllers)), len(CONDITIONS))
    tiled = lambda values: np.tile(np.asarray(values), len(controllers))  # noqa: E731
    start = time.perf_counter()
    out = trials.run_trials("side_by_side", tiled([c.wind_speed for c in CONDITIONS]),
                            tiled([c.direction_deg for c in CONDITIONS]), np.full(which.size, seed), warmup_s=WARMUP_S,
                            scored_s=seconds, omega_c=tiled([f["omega_c"] for f in facts]),
                            stabiliser=(act, which, memory), per_env=True)
    wall = time.perf_counter() - start
    rows = []
    for i in range(which.size):
        condition, fact = CONDITIONS[i % len(CONDITIONS)], facts[i % len(CONDITIONS)]
        deck, nest = float(out["mean_deck_tilt_deg"][i]), float(out["mean_nest_tilt_deg"][i])
        rows.append({
            "condition": condition.name, "controller": controllers[which[i]], "wind_speed_mps": condition.wind_speed,
            "direction_deg": condition.direction_deg, **fact,
            "nonfinite": bool(out["nonfinite"][i]),
            "mean_deck_tilt_deg": deck, "mean_nest_tilt_deg": nest,
            "efficacy_pct": float(efficacy_pct(deck, nest)), "below_1deg_pct": float(out["below_1deg_pct"][i]),
            "stop_hits_per_min": float(out["stop_hits_per_min"][i]),
            "stop_hit_speed_mean_mps": float(out["stop_hit_speed_mean_mps"][i]),
            "stop_hit_speed_max_mps": float(out["stop_hit_speed_max_mps"][i]),
            "validity": validity(deck, fact["hs_m"], freeboard) if math.isfinite(deck) else "non-finite",
        })
    print(f"{len(controllers)} controllers x {len(CONDITIONS)} conditions in one run, {seconds:g} s scored each, "
          f"{wall:.0f} s wall", flush=True)
    return {"run": {"controllers": controllers, "seconds": seconds, "warmup_s": WARMUP_S, "seed": seed,
                    "weights": weights if "sac" in controllers else None, "freeboard_m": freeboard,
                    "device": jax.devices()[0].device_kind, "wall_s": wall, "commit": commit, "commit_dirty": dirty},
            "rows": rows}


def _cell(row: dict) -> str:
    """One controller in one condition: Nest tilt, efficacy, stop hits per minute (leg speed at a hit, mean / max)."""
    if row["nonfinite"]:
        return "n/f"
    speeds = ("" if not math.isfinite(row["stop_hit_speed_max_mps"]) else
              f" ({row['stop_hit_speed_mean_mps']:.3f} / {row['stop_hit_speed_max_mps']:.3f} m/s)")
    return (f"{row['mean_nest_tilt_deg']:.2f} deg, {row['efficacy_pct']:.0f} %, "
            f"{row['stop_hits_per_min']:.1f}/min{speeds}")


def format_table(record: dict) -> str:
    """The README's table (markdown): a row per condition, a column per controller."""
    controllers = record["run"]["controllers"]
    lines = [f"| condition | Hs (m) | deck (deg) | {' | '.join(controllers)} | validity |",
             "|---" * (len(controllers) + 4) + "|"]
    for condition in CONDITIONS:
        rows = {r["controller"]: r for r in record["rows"] if r["condition"] == condition.name}
        first = rows[controllers[0]]
        deck = np.nanmean([rows[c]["mean_deck_tilt_deg"] for c in controllers])
        validity = "; ".join(sorted({rows[c]["validity"] for c in controllers} - {""})) or "inside"
        lines.append(f"| {condition.name} | {first['hs_m']:.2f} | {deck:.2f} | "
                     f"{' | '.join(_cell(rows[c]) for c in controllers)} | {validity} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controllers", nargs="+", default=["pid", "feedforward", "pid_ff", "sac"],
                        choices=trials.CONTROLLERS)
    parser.add_argument("--seconds", type=float, default=3600.0, help="scored seconds per condition (default 3600)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--weights", default=str(ROOT / "weights" / "stabiliser.npz"))
    parser.add_argument("--json", metavar="FILE")
    args = parser.parse_args(argv)
    record = run(args.controllers, args.seconds, args.seed, args.weights)
    print(format_table(record))
    if args.json:
        Path(args.json).write_text(json.dumps(record, indent=1, allow_nan=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
