"""The numbers README.md, BENCHMARKS.md and the docstrings quote about the seas and the hull, computed from the code.

    python bench/sea_facts.py            # the tables, as the README prints them
    python bench/sea_facts.py --json     # the same as JSON

Seas: for each preset (the fetch-limited ECKV sea the trials, the presets and the training
sampler use, `waves.sea_state.FETCH_M`) and, for comparison, the fully developed sea of the
same wind (Omega_c = 0.84): Omega_c, the peak period Tp = 2 pi / sqrt(g k_p) of ECKV's
k_p = g Omega_c^2 / U10^2, the peak wavelength, the FFT tile and its cell
(`waves.field.tile_length` with the default `WaveGrid`), the spectrum's Hs (4 sqrt of the
integral of S(k) over 1e-4..1e3 rad/m) and the Hs the 64 x 64 tile resolves (the sum of its
directional variance), and the share of Hs the tile loses.

Hull: the default vessel's flat-water hydrostatics from its mesh (`hydrostatic_properties`)
and its undamped natural periods without added mass (`natural_periods`).

Cheap (a few seconds on a CPU): tests/test_document_numbers.py recomputes every number and
checks the text against it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import jax
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from nest_mjx.vessel.hull import HullParams, hull_mesh, hydrostatic_properties, natural_periods  # noqa: E402
from waves import GRAVITY, PRESETS, WaveGrid, make_sea_states  # noqa: E402
from waves.field import directional_variance  # noqa: E402
from waves.spectra import OMEGA_C_FULLY_DEVELOPED, eckv, significant_wave_height  # noqa: E402

K_FINE = np.logspace(-4, 3, 200_000).astype(np.float32)  # rad/m, where the spectrum's Hs is integrated
# Each compiled once for all six rows (eager, their dozens of primitives would compile one by one).
_spectrum_hs = jax.jit(lambda wind, omega_c: significant_wave_height(eckv(K_FINE, wind, omega_c), K_FINE))
_grid_variance = jax.jit(directional_variance, static_argnums=0)


def sea_row(name: str, omega_c: float | None = None, grid: WaveGrid = WaveGrid()) -> dict[str, float]:
    """One preset's wave facts; omega_c None: the preset's own fetch-limited sea."""
    wind = PRESETS[name]
    sea = make_sea_states(wind, 0.0, jax.random.PRNGKey(0), omega_c=omega_c)
    oc = float(sea.omega_c[0])
    variance, tile = _grid_variance(grid, sea)
    k_p = GRAVITY * oc**2 / wind**2
    hs = float(_spectrum_hs(np.float32(wind), np.float32(oc)))
    hs_grid = 4.0 * math.sqrt(float(np.sum(np.asarray(variance, np.float64))))
    return {
        "u10_m_s": wind,
        "omega_c": round(oc, 4),
        "peak_period_s": 2.0 * math.pi / math.sqrt(GRAVITY * k_p),
        "peak_wavelength_m": 2.0 * math.pi / k_p,
        "tile_m": float(tile[0]),
        "cell_m": float(tile[0]) / grid.n,
        "hs_spectrum_m": hs,
        "hs_grid_m": hs_grid,
        "lost_pct": 100.0 * (1.0 - hs_grid / hs),
    }


def sea_facts() -> dict[str, dict[str, dict[str, float]]]:
    """{"fetch_limited" | "fully_developed": {preset: row}}; the presets use the fetch-limited seas."""
    return {
        "fetch_limited": {name: sea_row(name) for name in PRESETS},
        "fully_developed": {name: sea_row(name, OMEGA_C_FULLY_DEVELOPED) for name in PRESETS},
    }


def hull_facts(params: HullParams = HullParams()) -> dict[str, float]:
    """The default hull's flat-water hydrostatics and dry-mass natural periods."""
    vertices, faces = hull_mesh(params)
    props = hydrostatic_properties(params, vertices, faces)
    periods = natural_periods(params, props)
    return {
        "mass_kg": params.mass,
        "triangles": int(len(faces)),
        "draft_m": props.draft,
        "waterplane_area_m2": props.waterplane_area,
        "gm_t_m": props.gm_t,
        "gm_l_m": props.gm_l,
        "heave_period_s": periods.heave,
        "roll_period_s": periods.roll,
        "pitch_period_s": periods.pitch,
    }


def format_tables(seas: dict, hull: dict) -> str:
    """The tables as README.md carries them (markdown)."""
    lines = ["| preset | U10 (m/s) | Omega_c | Hs (m) | peak period (s) | tile (m) | cell (m) | Hs on the grid (m) | lost |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, r in seas["fetch_limited"].items():
        lines.append(f"| {name} | {r['u10_m_s']:.0f} | {r['omega_c']:.2f} | {r['hs_spectrum_m']:.3f} | "
                     f"{r['peak_period_s']:.2f} | {r['tile_m']:.1f} | {r['cell_m']:.2f} | {r['hs_grid_m']:.3f} | "
                     f"{r['lost_pct']:.1f} % |")
    lines += ["", "fully developed (Omega_c = 0.84), for comparison:", "",
              "| preset | Hs (m) | peak period (s) | tile (m) |", "|---|---|---|---|"]
    for name, r in seas["fully_developed"].items():
        lines.append(f"| {name} | {r['hs_spectrum_m']:.3f} | {r['peak_period_s']:.2f} | {r['tile_m']:.1f} |")
    lines += ["", f"hull: {hull['mass_kg']:.0f} kg, {hull['triangles']} triangles, draft {hull['draft_m']:.2f} m, "
              f"A_wp {hull['waterplane_area_m2']:.2f} m^2, GM_T {hull['gm_t_m']:.1f} m, GM_L {hull['gm_l_m']:.1f} m; "
              f"natural periods without added mass: heave {hull['heave_period_s']:.2f} s, "
              f"roll {hull['roll_period_s']:.2f} s, pitch {hull['pitch_period_s']:.2f} s"]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON instead of the tables")
    args = parser.parse_args()
    seas, hull = sea_facts(), hull_facts()
    print(json.dumps({"seas": seas, "hull": hull}, indent=1) if args.json else format_tables(seas, hull))


if __name__ == "__main__":
    main()
