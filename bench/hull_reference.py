"""The hull's heave and roll against a reference that has added mass and radiation damping (docs/hull_reference.md).

    python bench/hull_reference.py [--out bench/results/hull-reference/cpu.json]
    python bench/hull_reference.py --tables bench/results/hull-reference/cpu.json   # docs/hull_reference.md's tables

Nothing here was fitted to the paper's deck tilts: it asks how far the simulator's hull,
which has no added mass and lumps radiation damping into linear coefficients, is from
what the same hull would do in a tank.

Reference (the default hull at its design draft, flat water, deep water):
  * added mass: strip theory with Lewis forms. Each demihull is cut into sections; each
    section's waterline beam B, draft T and area A give Lewis's conformal map
    (a1, a3 from B / 2T and A / BT), and its high-frequency heave added mass per unit
    length is a33 = rho pi / 2 M^2 ((1 + a1)^2 + 3 a3^2), M = B / (2 (1 + a1 + a3))
    (Lewis 1929; Journee & Massie, Offshore Hydromechanics, ch. 6). A catamaran rolls by
    heaving its demihulls in opposite phase, so its roll added inertia is the demihulls'
    heave added mass times (s / 2)^2, s the centreline spacing (each demihull's own roll
    added inertia, ~1e-3 of that, left out);
  * radiation damping: Haskind's relation in 3D, B_jj = w^3 / (4 pi rho g^3) integral over
    the wave heading of |X_j|^2 (Newman, Marine Hydrodynamics, 6.18), with the exciting
    force X_j of unit waves approximated by its Froude-Krylov part, integrated over the
    whole wetted mesh (refined 4 x 4, both demihulls, so the hulls' spacing is in it);
    diffraction is left out, which is good while k B << 1 (here k B / 2 ~ 0.9 at the heave
    frequency: an estimate, not a tank test);
  * natural period T = 2 pi sqrt((m + a) / c), with c = rho g A_wp (heave) and m g GM_T
    (roll), and damping ratio zeta = B / (2 sqrt((m + a) c)) at that frequency.
Simulator: free decay in flat water (wave amplitudes zeroed, no wind, position hold off,
Nest locked), released from rest 3 cm high and heeled 2 deg, 12 s at 200 Hz; the period is
the mean spacing of the zero crossings, the damping ratio from the logarithmic decrement of
successive peaks; once as built and once with the hull damping removed.
A few minutes on a 2-core CPU (two MJX compiles; the record keeps its wall time);
tests/test_document_numbers.py recomputes the reference half, checks the record's settings fingerprint
against the code and the docs against the record.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import sys
import time

import jax.numpy as jnp
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from nest_mjx.vessel.hull import (  # noqa: E402
    HullParams, _clip_flat, _half_width, _keel_height, _unit_section, hull_mesh, hydrostatic_properties,
)
from nest_mjx.vessel.hydrostatics import GRAVITY, RHO_WATER, DampingParams  # noqa: E402

HEAVE_OFFSET_M = 0.03
ROLL_OFFSET_DEG = 2.0
DECAY_S = 12.0
MESH_REFINE = 4  # for the Froude-Krylov integral: triangles short against the 2 m waves at the heave frequency


# ----------------------------------------------------------------------------- Lewis-form strip theory

def lewis_coefficients(half_beam_to_draft: float, area_coefficient: float) -> tuple[float, float]:
    """Lewis's (a1, a3) of a section with H0 = B / 2T and sigma = A / (B T); a circle has (0, 0)."""
    h0, sigma = half_beam_to_draft, area_coefficient
    ratio = (h0 - 1.0) / (h0 + 1.0)
    c1 = (3.0 + 4.0 * sigma / math.pi) + (1.0 - 4.0 * sigma / math.pi) * ratio**2
    a3 = (-c1 + 3.0 + math.sqrt(9.0 - 2.0 * c1)) / c1
    return ratio * (1.0 + a3), a3


def lewis_heave_added_mass(beam: float, draft: float, area: float, rho: float = RHO_WATER) -> float:
    """High-frequency 2D heave added mass (kg/m) of a Lewis form with the section's beam, draft and area."""
    a1, a3 = lewis_coefficients(beam / (2.0 * draft), area / (beam * draft))
    scale = beam / (2.0 * (1.0 + a1 + a3))
    return rho * math.pi / 2.0 * scale**2 * ((1.0 + a1) ** 2 + 3.0 * a3**2)


def _section_below(y: np.ndarray, z: np.ndarray, level: float) -> tuple[float, float, float]:
    """(waterline beam, draft below `level`, area below `level`) of the closed section polygon (y, z)."""
    pts = []
    n = len(y)
    for i in range(n):  # Sutherland-Hodgman against the half plane z <= level
        p, q = (y[i], z[i]), (y[(i + 1) % n], z[(i + 1) % n])
        p_in, q_in = p[1] <= level, q[1] <= level
        if p_in:
            pts.append(p)
        if p_in != q_in:
            t = (level - p[1]) / (q[1] - p[1])
            pts.append((p[0] + t * (q[0] - p[0]), level))
    if len(pts) < 3:
        return 0.0, 0.0, 0.0
    py, pz = np.array(pts).T
    area = 0.5 * abs(np.sum(py * np.roll(pz, -1) - np.roll(py, -1) * pz))
    at_level = py[np.isclose(pz, level)]
    beam = float(at_level.max() - at_level.min()) if at_level.size >= 2 else 0.0
    return beam, float(level - pz.min()), float(area)


def strip_added_mass(params: HullParams = HullParams(), stations: int = 400) -> dict[str, float]:
    """Both demihulls' heave added mass (kg) by Lewis strips at the design draft, and its roll share (kg m^2)."""
    vertices, faces = hull_mesh(params)
    level = hydrostatic_properties(params, vertices, faces).draft  # keel frame: z = 0 at the midship keel
    cy, s = _unit_section(params, 1)
    xi = -np.cos(np.pi * (np.arange(stations) + 0.5) / stations)
    per_length = []
    for x in xi:
        b, zk = float(_half_width(params, np.array(x))), float(_keel_height(params, np.array(x)))
        beam, draft, area = _section_below(b * cy, zk + (params.depth - zk) * s, level) if b > 0 else (0.0, 0.0, 0.0)
        per_length.append(lewis_heave_added_mass(beam, draft, area) if beam > 1e-4 and draft > 1e-4 else 0.0)
    # int dx over the cosine-spaced stations: dx = (L / 2) sin(theta) dtheta
    theta = np.pi * (np.arange(stations) + 0.5) / stations
    demihull = float(np.sum(np.array(per_length) * 0.5 * params.length * np.sin(theta) * np.pi / stations))
    heave = 2.0 * demihull
    return {"heave_kg": heave, "roll_kg_m2": heave * (0.5 * params.hull_spacing) ** 2}


# ----------------------------------------------------------------------------- Haskind + Froude-Krylov

@functools.lru_cache(maxsize=4)
def _wetted_mesh(params: HullParams) -> tuple[np.ndarray, np.ndarray, float]:
    """Centroids (n, 3) and area vectors (n, 3) of the wetted sub-triangles (still water z = 0, the CoM above it
    at -waterline_z), and waterline_z."""
    vertices, faces = hull_mesh(params, refine=MESH_REFINE)
    props = hydrostatic_properties(params, vertices, faces)
    tri = np.asarray(vertices, np.float64)[faces] - np.array([0.0, 0.0, props.waterline_z])
    sub, _ = _clip_flat(jnp.asarray(tri, jnp.float32), jnp.float32(0.0))  # jitted, as hull_mesh compiled it
    sub = np.asarray(sub, np.float64).reshape(-1, 3, 3)
    area = 0.5 * np.cross(sub[:, 1] - sub[:, 0], sub[:, 2] - sub[:, 0])
    keep = np.linalg.norm(area, axis=1) > 1e-12
    return sub[keep].mean(axis=1), area[keep], props.waterline_z


def froude_krylov(params: HullParams, omega: float, headings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Froude-Krylov heave force (N) and roll moment about the CoM (N m) of unit-amplitude waves, per heading (rad)."""
    centroid, area, waterline_z = _wetted_mesh(params)
    k = omega**2 / GRAVITY
    lever = centroid + np.array([0.0, 0.0, waterline_z])  # from the CoM
    heave, roll = [], []
    for th in headings:
        p = RHO_WATER * GRAVITY * np.exp(k * centroid[:, 2] + 1j * k * (centroid[:, 0] * np.cos(th) + centroid[:, 1] * np.sin(th)))
        force = -(p[:, None] * area)  # outward area vectors: the pressure pushes inward
        heave.append(force[:, 2].sum())
        roll.append((lever[:, 1] * force[:, 2] - lever[:, 2] * force[:, 1]).sum())
    return np.array(heave), np.array(roll)


def haskind_damping(params: HullParams, omega: float, headings: int = 72) -> dict[str, float]:
    """Radiation damping (heave N s/m, roll N m s) at `omega` from the Froude-Krylov exciting force of unit waves."""
    heave, roll = froude_krylov(params, omega, 2.0 * np.pi * np.arange(headings) / headings)
    factor = omega**3 / (4.0 * np.pi * RHO_WATER * GRAVITY**3) * (2.0 * np.pi / headings)
    return {"heave_n_s_m": float(factor * np.sum(np.abs(heave) ** 2)),
            "roll_n_m_s": float(factor * np.sum(np.abs(roll) ** 2))}


def beam_sea_raos(params: HullParams, periods_s: dict[str, float], ref: dict[str, dict[str, float]],
                  sim_damping: tuple[float, float]) -> dict[str, dict[str, float]]:
    """One-degree-of-freedom beam-sea RAOs at the given wave periods, the reference's against the simulator's model.

    Both take the same Froude-Krylov excitation (the simulator's own wave force); the reference adds its added
    mass and radiation damping (at each frequency), the simulator has its dry inertia and its linear damping
    coefficients. Heave in m per m of wave amplitude, roll in rad per rad of wave slope (k zeta)."""
    out = {}
    for name, period in periods_s.items():
        omega = 2.0 * math.pi / period
        k = omega**2 / GRAVITY
        heave_x, roll_x = (float(np.abs(v[0])) for v in froude_krylov(params, omega, np.array([0.5 * np.pi])))
        damping = haskind_damping(params, omega)
        row = {"wave_period_s": period}
        for mode, force, b_ref, b_sim, per in (("heave", heave_x, damping["heave_n_s_m"], sim_damping[0], 1.0),
                                               ("roll", roll_x, damping["roll_n_m_s"], sim_damping[1], k)):
            r = ref[mode]
            reference_rao = force / abs(r["stiffness"] - (r["inertia"] + r["added_inertia"]) * omega**2 + 1j * b_ref * omega)
            model_rao = force / abs(r["stiffness"] - r["inertia"] * omega**2 + 1j * b_sim * omega)
            row[f"{mode}_reference"] = reference_rao / per
            row[f"{mode}_simulator_model"] = model_rao / per
            row[f"{mode}_ratio"] = model_rao / reference_rao
        out[name] = row
    return out


def reference(params: HullParams = HullParams()) -> dict[str, dict[str, float]]:
    """Natural periods and radiation damping ratios of heave and roll with added mass and radiation damping."""
    vertices, faces = hull_mesh(params)
    props = hydrostatic_properties(params, vertices, faces)
    added = strip_added_mass(params)
    out = {}
    for mode, inertia, added_inertia, stiffness in (
        ("heave", params.mass, added["heave_kg"], RHO_WATER * GRAVITY * props.waterplane_area),
        ("roll", params.mass * params.radius_roll**2, added["roll_kg_m2"], params.mass * GRAVITY * props.gm_t),
    ):
        omega = math.sqrt(stiffness / (inertia + added_inertia))
        damping = haskind_damping(params, omega)["heave_n_s_m" if mode == "heave" else "roll_n_m_s"]
        out[mode] = {
            "inertia": inertia,
            "added_inertia": added_inertia,
            "added_ratio": added_inertia / inertia,
            "stiffness": stiffness,
            "dry_period_s": 2.0 * math.pi * math.sqrt(inertia / stiffness),
            "period_s": 2.0 * math.pi / omega,
            "period_s_half_added": 2.0 * math.pi * math.sqrt((inertia + 0.5 * added_inertia) / stiffness),
            "radiation_damping": damping,
            "damping_ratio": damping / (2.0 * math.sqrt((inertia + added_inertia) * stiffness)),
            "k_beam_half": omega**2 / GRAVITY * params.hull_beam / 2.0,
        }
    return out


# ----------------------------------------------------------------------------- the simulator's free decay

def decay_stats(signal: np.ndarray, dt: float) -> dict[str, float]:
    """Period (mean zero-crossing spacing x 2) and damping ratio (log decrement of successive peaks) of a decay."""
    s = np.asarray(signal, np.float64)
    crossings = np.nonzero(np.sign(s[1:]) != np.sign(s[:-1]))[0]
    times = (crossings + s[crossings] / (s[crossings] - s[crossings + 1])) * dt
    peaks = [np.abs(s[a:b]).max() for a, b in zip(crossings[:-1], crossings[1:])]
    half_periods = np.diff(times)
    used = min(len(peaks), 6)  # the first few half cycles, before noise takes over
    decrement = np.log(np.array(peaks[: used - 1]) / np.array(peaks[1:used])).mean()  # per half cycle
    delta = 2.0 * decrement
    return {
        "period_s": float(2.0 * half_periods[: used].mean()),
        "damping_ratio": float(delta / math.sqrt(4.0 * math.pi**2 + delta**2)),
        "half_cycles_used": int(used),
    }


def simulate_decay(damped: bool = True) -> dict[str, dict[str, float]]:
    """Free heave and roll decay of the simulator's vessel in flat water."""
    import jax
    import jax.numpy as jnp

    from nest_mjx.evaluation.trials import sea_states
    from nest_mjx.rotations import quat_from_rpy, rpy_from_quat
    from nest_mjx.sim.low_level import LowLevelParams
    from nest_mjx.sim.simulator import SimConfig, Simulator, locked_command
    from nest_mjx.vessel.hydrostatics import DampingParams

    hold_off = LowLevelParams(pos_gain=0.0, vel_gain=0.0, vel_integral_gain=0.0, heading_gain=0.0, yaw_rate_gain=0.0)
    damping = DampingParams() if damped else DampingParams(linear=(0.0,) * 6, quadratic=(0.0,) * 6)
    sim = Simulator(SimConfig(low_level=hold_off, damping=damping))
    state = sim.reset(jax.random.PRNGKey(0), sea_states(np.full(2, 1e-3), np.zeros(2), np.arange(2)))
    state = state._replace(spectrum=jax.tree.map(jnp.zeros_like, state.spectrum)._replace(tile=state.spectrum.tile))
    rest = sim.layout.design_hull_pos
    poses = [(rest + jnp.array([0.0, 0.0, HEAVE_OFFSET_M]), quat_from_rpy(0.0, 0.0, 0.0)),
             (rest, quat_from_rpy(jnp.deg2rad(ROLL_OFFSET_DEG), 0.0, 0.0))]
    envs = [sim.place_hull(jax.tree.map(lambda x: x[i], state), p, q) for i, (p, q) in enumerate(poses)]
    state = jax.tree.map(lambda *xs: jnp.stack(xs), *envs)
    command = jax.tree.map(lambda x: jnp.broadcast_to(x, (2,) + x.shape), locked_command())
    # One control step per sample, 50 Hz (the physics runs at 200 Hz inside it).
    steps = round(DECAY_S / sim.config.control_dt)

    def body(s, _):
        s = sim.step(s, command)
        return s, s.data.qpos[:, :7]

    _, trace = jax.jit(lambda s: jax.lax.scan(body, s, None, length=steps))(state)
    trace = np.asarray(trace)
    heave = trace[:, 0, 2] - float(rest[2])
    roll = np.asarray(jax.vmap(rpy_from_quat)(jnp.asarray(trace[:, 1, 3:7]))[:, 0])
    dt = sim.config.control_dt
    # Sample 0 is after the first step: prepend the release so the first half cycle is whole.
    return {"heave": decay_stats(np.concatenate([[HEAVE_OFFSET_M], heave]), dt),
            "roll": decay_stats(np.concatenate([[math.radians(ROLL_OFFSET_DEG)], roll]), dt)}


def format_tables(record: dict) -> str:
    """The two tables of docs/hull_reference.md (markdown) from a record."""
    ref, sim, gap = record["reference"], record["simulator"], record["gap"]
    lines = ["| mode | dry period, analytic (s) | simulator, undamped (s) | simulator as built: period (s), damping | "
             "reference: added / dry inertia | reference period (s) | with half the added mass (s) | "
             "reference radiation damping | period gap |", "|---|---|---|---|---|---|---|---|---|"]
    for mode in ("heave", "roll"):
        r, s, u = ref[mode], sim["as_built"][mode], sim["undamped"][mode]
        lines.append(f"| {mode} | {r['dry_period_s']:.3f} | {u['period_s']:.3f} | {s['period_s']:.3f}, "
                     f"{100 * s['damping_ratio']:.1f} % | {r['added_ratio']:.2f} | {r['period_s']:.3f} | "
                     f"{r['period_s_half_added']:.3f} | {100 * r['damping_ratio']:.1f} % | {gap[mode]['period_pct']:.1f} % |")
    lines += ["", "| sea (beam waves at its peak period) | Tp (s) | heave RAO, reference (m/m) | heave RAO, simulator's "
              "model | roll RAO, reference (per wave slope) | roll RAO, simulator's model |", "|---|---|---|---|---|---|"]
    for name, row in record["beam_sea_rao"].items():
        lines.append(f"| {name} | {row['wave_period_s']:.2f} | {row['heave_reference']:.3f} | "
                     f"{row['heave_simulator_model']:.3f} | {row['roll_reference']:.3f} | {row['roll_simulator_model']:.3f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.path.join("bench", "results", "hull-reference", "cpu.json"))
    parser.add_argument("--tables", metavar="RECORD", help="only print the tables of an existing record")
    args = parser.parse_args()
    if args.tables:
        with open(args.tables, encoding="utf-8") as f:
            print(format_tables(json.load(f)))
        return
    start = time.perf_counter()
    ref = reference()
    sim = {"as_built": simulate_decay(True), "undamped": simulate_decay(False)}
    from calibrate_deck import commit_hash, config_fingerprint  # beside this script in bench/
    from sea_facts import sea_facts

    peaks = {name: row["peak_period_s"] for name, row in sea_facts()["fetch_limited"].items()}
    damping = DampingParams()
    raos = beam_sea_raos(HullParams(), peaks, ref, (damping.linear[2], damping.linear[3]))
    gaps = {mode: {"period_pct": 100.0 * (sim["as_built"][mode]["period_s"] / ref[mode]["period_s"] - 1.0),
                   "damping_ratio_x": sim["as_built"][mode]["damping_ratio"] / ref[mode]["damping_ratio"]}
            for mode in ("heave", "roll")}
    record = {
        "machine": "CPU", "commit": commit_hash(), "config_fingerprint": config_fingerprint(), "command": "python bench/hull_reference.py",
        "release": {"heave_m": HEAVE_OFFSET_M, "roll_deg": ROLL_OFFSET_DEG, "seconds": DECAY_S},
        "reference": ref, "simulator": sim, "gap": gaps, "beam_sea_rao": raos,
        "wall_s": round(time.perf_counter() - start, 1),
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(record, f, indent=1)
        f.write("\n")
    print(format_tables(record))
    print(f"wrote {args.out} [{record['wall_s']:.0f} s]")


if __name__ == "__main__":
    main()
