"""CPU MuJoCo peer of `bench/sim_bench.py`: the same MJCF stepped by the C engine on every core, hydrostatics in numba.

    python bench/cpu_mujoco_peer.py [--batches 1 16 64 256] [--threads N] [--seconds 5] [--repeats 3]
                                    [--loop compiled|python] [--fft numba|numpy] [--json FILE] [--ours SIM_BENCH.json]

The engine a user would reach for first: `Simulator(SimConfig()).model`, the very
MjModel MJX is built from (5 ms step, Newton, 4 iterations, 8 line-search, Euler), one
`mujoco.MjData` per vessel, stepped by libmujoco's `mj_step` in float64. Before every
physics step the hull wrench (mesh hydrostatics with the waterline clipping of 504
triangles, damping, wind: `bench/numba_hull.py`, a numba port of `HullForces.wrench`)
is recomputed from the current pose into `xfrc_applied`, as ours does. The waves are
the same spectra (ours' `make_spectrum`, the sea states `sim_bench.py` draws): the two
head channels (surface, keel depth) on the 64 x 64 grid once per control step, by an
inverse real FFT, sampled bilinearly at the hull vertices. The locked controller:
legs driven toward the level mid-stroke targets through the ported leg drivers, the
thrusters by the ported position hold on the true state.

Batching: N independent vessels split into one contiguous chunk per thread
(`concurrent.futures.ThreadPoolExecutor`); each thread runs its chunk through all the
control steps on its own (the vessels never meet, so no barrier). `--loop compiled`
(default): a thread's whole run is one numba call that holds no GIL (`run_chunk`: per
control step numba's spectra, numba's radix-2 port of numpy's irfft2, equal to 1e-12,
then `control_steps`, which calls `mj_step` by its C address 4 times per vessel).
`--fft numpy` takes numpy's own irfft2 instead, from Python once per control step; its
wrapper holds the GIL 10-25 us a call (measured on the 2-core box), which would
serialise 16 threads of one vessel each. `--loop python`: the loop a user writes first,
per physics step a numba `prepare_substep` and `mujoco.mj_step` from Python, both
releasing the GIL but with Python between them. `mujoco.rollout` is not used: it rolls
out open-loop controls (its threads never return to the caller between steps), and the
hull wrench must be recomputed from the state before every physics step.

Each row is the best of `--repeats` runs of `--seconds` simulated seconds from the
design pose at rest (numba's compile, or the load of its on-disk cache, timed apart),
with physics steps per second and the real-time factor: simulated seconds per wall
second of each vessel (all N advance together) and its sum over the vessels. With
`--ours` (a `sim_bench.py --json` record) the ratio ours / peer at each batch both ran,
and at each one's best batch.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import functools
import json
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("JAX_PLATFORMS", "cpu")  # JAX builds the model and draws the spectra only: keep it off any GPU

import jax  # noqa: E402
import llvmlite  # noqa: E402
import mujoco  # noqa: E402
import numba  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numba_hull as nh  # noqa: E402  (bench/ is on sys.path when run as a script)
from eval import git_commit  # noqa: E402
from nest_mjx.sim.simulator import Simulator  # noqa: E402
from waves import make_spectrum, sample_sea_states  # noqa: E402
from waves.field import _wavevectors, dispersion_cycles  # noqa: E402

#: the Gazebo world of the paper: one vessel at about real time (README: "ran one Gazebo world in real time").
GAZEBO_REAL_TIME_FACTOR = 1.0
WIND_RANGE = (5.5, 6.5)  # sim_bench.py's sea states: the rough band

UNEQUAL = (
    "precision: the peer steps MuJoCo in float64 (the C engine's) with the wrench and waves in float64; ours is "
    "float32 (MJX, JAX) throughout",
    "sensors: ours runs the IMUs, GPS, compass, attitude filters and encoder fusion every control step and its "
    "position hold reads them (noise, GPS rate); the peer runs no sensor and its position hold reads the true hull "
    "state",
    "low-level layers: ours runs the setpoint integrator, workspace projection and inverse kinematics of the locked "
    "command every control step; under the locked command they give the constant mid-stroke leg targets, which the "
    "peer takes as constants (its leg drivers and position hold are the ported ones, run every step)",
    "solver: the same MjModel and options (Newton, 4 iterations, 8 line-search, tolerance), but under vmap MJX's "
    "solver loop runs until the slowest env of the batch stops; C stops each vessel at its own tolerance",
    "waves: the same spectra and grid; ours inverse-FFTs the batch on the GPU in complex64, the peer each thread's "
    "chunk in complex128 (numba's radix-2 port of irfft2, or numpy's with --fft numpy)",
    "timing: ours is the best of 3 runs of a 25-control-step lax.scan (sim_bench.py --steps); the peer the best of "
    "--repeats runs of --seconds simulated seconds",
)


@functools.partial(jax.jit, static_argnums=(0, 1, 2))
def _seas(grid, batch: int, seed: int):
    """sim_bench.py's sea states (`sample_sea_states(PRNGKey(1), batch, (5.5, 6.5))`) and their spectra."""
    sea = sample_sea_states(jax.random.PRNGKey(seed), batch, WIND_RANGE)
    return sea, make_spectrum(grid, sea)


@functools.partial(jax.jit, static_argnums=0)
def _modes(grid, tile):
    """|k| of every half-plane mode (B, N, N//2+1) and its whole periods per repeat period, as ours computes them."""
    _, _, kmag, _ = _wavevectors(grid.n, tile, half=True)
    return kmag, dispersion_cycles(grid, kmag)


class Peer:
    """N vessels of the Simulator's model, each its own MjData, with the numba hull forces and waves."""

    def __init__(self, sim: Simulator, batch: int, seed: int = 1, sea: tuple | None = None) -> None:
        """`batch` vessels in sim_bench.py's sea states drawn from `seed`, or in `sea`: (a batched
        `waves.WaveSpectrum`, wind speeds (B,), wind directions (B,), rad), as `set_sea` takes them."""
        cfg = sim.config
        self.sim, self.batch, self.model = sim, batch, sim.model
        self.datas = [mujoco.MjData(self.model) for _ in range(batch)]
        self.addresses = nh.data_addresses(self.datas)
        self.views = [(d.qpos, d.qvel, d.ctrl, d.xfrc_applied) for d in self.datas]
        m = self.model
        self.sizes = np.array([m.nq, m.nv, m.nu, m.nbody], np.int64)
        self.hull_id = int(sim.layout.hull_id)
        if sim.layout.hull_qpos != 0 or sim.layout.hull_qvel != 0 or m.nu != 7:
            raise ValueError("the port reads the hull's free joint at qpos[0:7], qvel[0:6], writes 4 thrusts + 3 legs")
        self.vertices = np.asarray(sim.hull.vertices, np.float64)
        self.faces = np.ascontiguousarray(sim.hull.faces, np.int64)
        self.params, self.hp = nh.hull_params(sim), nh.hold_params(cfg)
        self.dt, self.control_dt, self.substeps = cfg.vessel.timestep, cfg.control_dt, cfg.substeps
        self.period = cfg.grid.repeat_period_s
        self.n = cfg.grid.n
        self.twiddle, self.rev = nh.fft_plan(self.n)
        # the locked command's leg targets: the level, mid-stroke setpoint through ours' inverse kinematics (constant)
        from nest_mjx.nest.kinematics import inverse_kinematics

        self.leg_target = np.asarray(inverse_kinematics(cfg.vessel.nest, 0.0, 0.0, 0.0)[0], np.float64)
        self.leg_mid = float(cfg.vessel.nest.leg_mid)
        if sea is None:
            drawn, spectrum = _seas(cfg.grid, batch, seed)
            sea = (spectrum, np.asarray(drawn.wind_speed), np.asarray(drawn.wind_direction))
        self.set_sea(*sea)
        self.mj_step = nh.mj_step_address()
        self.reset()

    def set_sea(self, spectrum, wind_speed: np.ndarray, wind_direction: np.ndarray) -> None:
        """The vessels' wave spectra (a `waves.WaveSpectrum`, batched) and winds (U10, direction), as float64 numpy."""
        cfg = self.sim.config
        kmag, cycles = _modes(cfg.grid, jax.numpy.asarray(spectrum.tile))
        self.h0 = np.asarray(spectrum.h0, np.complex128)
        self.h0_neg_conj = np.asarray(spectrum.h0_neg_conj, np.complex128)
        self.cycles = np.asarray(cycles, np.float64)
        kmag = np.asarray(kmag, np.float64)
        depths = (0.0, self.sim.hull.keel_depth) if cfg.pressure_decay else (0.0,)
        self.decay = np.stack([np.exp(-kmag * d) for d in depths], axis=1)
        self.tiles = np.asarray(spectrum.tile, np.float64)
        w = np.asarray(wind_speed, np.float64)
        self.wind_xy = np.stack([w * np.cos(wind_direction), w * np.sin(wind_direction)], axis=1)

    def reset(self) -> None:
        """Every vessel at the design pose (qpos0), at rest; drivers at mid-stroke, hold integrators empty, t = 0."""
        for d in self.datas:
            mujoco.mj_resetData(self.model, d)
        self.legs = np.full((self.batch, 3), self.leg_mid)
        self.integral = np.zeros((self.batch, 2))
        self.time = 0.0

    def heads(self, index: slice, t: float, fft: str = "numba", spectra: np.ndarray | None = None,
              out: np.ndarray | None = None) -> np.ndarray:
        """The vessels' wave heads (b, C, N, N) at time t (s): numba's spectra, then numba's or numpy's inverse FFT.

        spectra, out: the buffers to fill (allocated where None).
        """
        shape = self.decay[index].shape
        spectra = np.empty(shape, np.complex128) if spectra is None else spectra
        nh.wave_spectra(self.h0[index], self.h0_neg_conj[index], self.cycles[index], self.decay[index],
                        np.mod(t, self.period) / self.period, spectra)
        if fft == "numpy":
            return nh.heads_from_spectra(spectra, self.n)
        out = np.empty(shape[:-1] + (self.n,)) if out is None else out
        nh.heads_from_spectra_numba(spectra, self.twiddle, self.rev, out)
        return out

    def _chunk(self, index: slice, steps: int, loop: str, fft: str) -> None:
        """One thread's vessels through `steps` control steps."""
        addresses, legs, integral = self.addresses[index], self.legs[index], self.integral[index]
        tiles, wind = self.tiles[index], self.wind_xy[index]
        views = self.views[index]
        shape = self.decay[index].shape
        spectra, out = np.empty(shape, np.complex128), np.empty(shape[:-1] + (self.n,))
        if loop == "compiled" and fft == "numba":  # the whole run in one GIL-free call
            nh.run_chunk(steps, self.time, self.control_dt, self.period, self.h0[index], self.h0_neg_conj[index],
                         self.cycles[index], self.decay[index], self.twiddle, self.rev, spectra, out, self.mj_step,
                         self.model._address, addresses, self.sizes, self.hull_id, legs, integral, self.leg_target,
                         tiles, wind, self.vertices, self.faces, self.params, self.hp, self.dt, self.substeps)
            return
        for k in range(steps):
            t = np.mod(self.time + k * self.control_dt, self.period) + 0.5 * self.control_dt  # ours: mid-step
            heads = self.heads(index, t, fft, spectra, out)
            if loop == "compiled":
                nh.control_steps(self.mj_step, self.model._address, addresses, self.sizes, self.hull_id, legs, integral,
                                 self.leg_target, heads, tiles, wind, self.vertices, self.faces, self.params, self.hp,
                                 self.dt, self.substeps, self.control_dt)
                continue
            for b, (qpos, qvel, ctrl, xfrc) in enumerate(views):
                thrust = nh.position_hold(integral[b], qpos[0:3], qvel[0:3], qpos[3:7], qvel[3:6], self.control_dt,
                                          self.hp)
                for _ in range(self.substeps):
                    nh.prepare_substep(qpos, qvel, ctrl, xfrc, self.hull_id, legs[b], self.leg_target, thrust, heads[b],
                                       tiles[b], wind[b], self.vertices, self.faces, self.params, self.hp, self.dt)
                    mujoco.mj_step(self.model, self.datas[index.start + b])

    def run(self, steps: int, threads: int, loop: str = "compiled", fft: str = "numba") -> float:
        """Advance every vessel by `steps` control steps on `threads` threads; returns the wall seconds."""
        bounds = np.linspace(0, self.batch, min(threads, self.batch) + 1).round().astype(int)
        chunks = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
        with concurrent.futures.ThreadPoolExecutor(len(chunks)) as pool:
            start = time.perf_counter()
            for future in [pool.submit(self._chunk, c, steps, loop, fft) for c in chunks]:
                future.result()
            wall = time.perf_counter() - start
        self.time = float(np.mod(self.time + steps * self.control_dt, self.period))
        return wall

    def hull_qpos(self) -> np.ndarray:
        """(B, 7) hull position and quaternion."""
        return np.stack([d.qpos[:7].copy() for d in self.datas])


def compile_numba(peer: Peer) -> float:
    """Seconds to compile (or load from numba's on-disk cache) every numba function, on one vessel for one step."""
    start = time.perf_counter()
    one = slice(0, 1)
    peer._chunk(one, 0, "compiled", "numba")  # run_chunk and all it calls, for no step
    heads = peer.heads(one, 0.0, "numba")
    q, v, c, x = peer.views[0]
    thrust = nh.position_hold(np.zeros(2), q[0:3], v[0:3], q[3:7], v[3:6], peer.control_dt, peer.hp)
    nh.prepare_substep(q, v, c, x, peer.hull_id, peer.legs[0].copy(), peer.leg_target, thrust, heads[0], peer.tiles[0],
                       peer.wind_xy[0], peer.vertices, peer.faces, peer.params, peer.hp, peer.dt)
    nh.control_steps(peer.mj_step, peer.model._address, peer.addresses[one], peer.sizes, peer.hull_id,
                     peer.legs[one].copy(), peer.integral[one].copy(), peer.leg_target, heads, peer.tiles[one],
                     peer.wind_xy[one], peer.vertices, peer.faces, peer.params, peer.hp, peer.dt, 0, peer.control_dt)
    seconds = time.perf_counter() - start
    peer.reset()
    return seconds


def parts_us(peer: Peer, repeats: int = 200) -> dict:
    """Single-thread microseconds of the parts on one vessel: the waves per control step (numba's spectra + each
    inverse FFT), the wrench and `mj_step` per physics step (mj_step at the design pose at rest)."""
    one = slice(0, 1)
    heads = peer.heads(one, 0.0)
    q, v, c, x = peer.views[0]
    d = peer.datas[0]

    def best(fn) -> float:
        times = []
        for _ in range(5):
            start = time.perf_counter()
            for _ in range(repeats):
                fn()
            times.append((time.perf_counter() - start) / repeats)
        return 1e6 * min(times)

    spectra, out = np.empty(peer.decay[one].shape, np.complex128), np.empty(heads.shape)
    parts = {f"waves_{fft}_fft_per_control_step": best(lambda: peer.heads(one, 0.37, fft, spectra, out))  # noqa: B023
             for fft in ("numba", "numpy")}
    parts["wrench_per_physics_step"] = best(lambda: nh.hull_wrench(peer.vertices, peer.faces, heads[0], peer.tiles[0],
                                                                   peer.params, q[0:3], q[3:7], v[0:3], v[3:6],
                                                                   peer.wind_xy[0]))
    parts["mj_step_per_physics_step"] = best(lambda: mujoco.mj_step(peer.model, d))
    peer.reset()
    return parts


def bench(peer: Peer, seconds: float, threads: int, repeats: int, loop: str, fft: str) -> dict:
    """Best of `repeats` runs of `seconds` simulated seconds from the design pose."""
    steps = max(1, round(seconds / peer.control_dt))
    walls = []
    for _ in range(repeats):
        peer.reset()
        walls.append(peer.run(steps, threads, loop, fft))
    wall = min(walls)
    qpos = peer.hull_qpos()
    physics = peer.batch * steps * peer.substeps
    simulated = steps * peer.control_dt
    return {
        "batch": peer.batch,
        "threads": min(threads, peer.batch),
        "physics_steps_per_s": physics / wall,
        "control_step_ms": 1e3 * wall / steps,
        "real_time_factor": simulated / wall,  # per vessel: simulated s per wall s, all vessels advancing together
        "vessel_seconds_per_s": peer.batch * simulated / wall,  # the same, summed over the vessels
        "simulated_s": simulated,
        "wall_s": wall,
        "walls_s": walls,
        "finite": bool(np.all(np.isfinite(qpos))),
        "hull_z_range_m": [float(qpos[:, 2].min()), float(qpos[:, 2].max())],
    }


def compare(rows: list[dict], ours: dict | None, dt: float) -> dict:
    """The peer against Gazebo (one vessel at about real time) and, given a sim_bench.py record, against ours:
    ours / peer in physics steps per second at each batch both ran, and at each one's best batch."""
    peer_one = next((r for r in rows if r["batch"] == 1), None)
    best_peer = max(rows, key=lambda r: r["physics_steps_per_s"])
    gazebo = {
        "real_time_factor": GAZEBO_REAL_TIME_FACTOR,
        "peer_one_vessel_over_gazebo": (None if peer_one is None
                                        else peer_one["real_time_factor"] / GAZEBO_REAL_TIME_FACTOR),
        "peer_best_vessel_seconds_per_s_over_gazebo": best_peer["vessel_seconds_per_s"] / GAZEBO_REAL_TIME_FACTOR,
    }
    if ours is None:
        return {"gazebo": gazebo}
    ours_rows = [{"batch": r["batch"], "physics_steps_per_s": r["physics_steps_per_s"],
                  "real_time_factor": r["physics_steps_per_s"] * dt / r["batch"],
                  "vessel_seconds_per_s": r["physics_steps_per_s"] * dt} for r in ours["rows"]]
    by_batch = {r["batch"]: r for r in ours_rows}
    per_batch = [{
        "batch": row["batch"],
        "ours_physics_steps_per_s": by_batch[row["batch"]]["physics_steps_per_s"],
        "peer_physics_steps_per_s": row["physics_steps_per_s"],
        "ours_over_peer": by_batch[row["batch"]]["physics_steps_per_s"] / row["physics_steps_per_s"],
        "ours_real_time_factor": by_batch[row["batch"]]["real_time_factor"],
        "peer_real_time_factor": row["real_time_factor"],
    } for row in rows if row["batch"] in by_batch]
    best_ours = max(ours_rows, key=lambda r: r["physics_steps_per_s"])
    gazebo["ours_one_vessel_over_gazebo"] = (by_batch[1]["real_time_factor"] / GAZEBO_REAL_TIME_FACTOR
                                             if 1 in by_batch else None)
    gazebo["ours_best_vessel_seconds_per_s_over_gazebo"] = best_ours["vessel_seconds_per_s"] / GAZEBO_REAL_TIME_FACTOR
    return {
        "ours_device": ours.get("settings", {}).get("device"),
        "ours_rows": ours_rows,
        "per_batch": per_batch,
        "best": {
            "ours_batch": best_ours["batch"], "ours_physics_steps_per_s": best_ours["physics_steps_per_s"],
            "peer_batch": best_peer["batch"], "peer_physics_steps_per_s": best_peer["physics_steps_per_s"],
            "ours_over_peer": best_ours["physics_steps_per_s"] / best_peer["physics_steps_per_s"],
        },
        "gazebo": gazebo,
    }


def cores() -> int:
    """The cores this process may run on (the container's share where it has one), else os.cpu_count()."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 16, 64, 256])
    parser.add_argument("--threads", type=int, default=cores(), help="worker threads (default: the usable cores)")
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds a run")
    parser.add_argument("--repeats", type=int, default=3, help="runs a row, the best reported")
    parser.add_argument("--loop", choices=("compiled", "python"), default="compiled")
    parser.add_argument("--fft", choices=("numba", "numpy"), default="numba", help="the waves' inverse FFT")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--ours", type=Path, help="a bench/sim_bench.py --json record to compare against")
    args = parser.parse_args()
    ours = json.loads(args.ours.read_text()) if args.ours else None

    sim = Simulator()
    cfg, model = sim.config, sim.model
    commit, dirty = git_commit()
    probe = Peer(sim, 1)
    jit_s = compile_numba(probe)
    settings = {
        "device": "cpu",
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "usable_cores": cores(),
        "threads": args.threads,
        "loop": args.loop,
        "fft": args.fft,
        "engine": f"MuJoCo C {mujoco.__version__} (mj_step, float64)",
        "mujoco": mujoco.__version__, "numba": numba.__version__, "llvmlite": llvmlite.__version__,
        "numpy": np.__version__, "python": platform.python_version(),
        "commit": commit, "commit_dirty": dirty,
        "command": " ".join(["python", "bench/cpu_mujoco_peer.py", *sys.argv[1:]]),
        "timestep_s": model.opt.timestep,
        "substeps_per_control_step": cfg.substeps,
        "integrator": mujoco.mjtIntegrator(model.opt.integrator).name,
        "solver": f"{mujoco.mjtSolver(model.opt.solver).name}, {model.opt.iterations} iterations, "
                  f"{model.opt.ls_iterations} line-search",
        "hydrostatics": "every physics step (numba, float64)",
        "hull_triangles": int(sim.hull.faces.shape[0]),
        "wave_grid": f"{cfg.grid.n}x{cfg.grid.n}, {probe.decay.shape[1]} head channels once per control step "
                     f"({args.fft} inverse FFT, float64)",
        "nv": int(model.nv),
        "seconds": args.seconds,
        "repeats": args.repeats,
        "wind_range_m_s": WIND_RANGE,
        "numba_jit_s": jit_s,
        "parts_us": parts_us(probe),
        "unequal": UNEQUAL,
    }
    print({k: v for k, v in settings.items() if k != "unequal"})
    rows = []
    for batch in args.batches:
        row = bench(Peer(sim, batch), args.seconds, args.threads, args.repeats, args.loop, args.fft)
        rows.append(row)
        print(f"B={batch:5d}  threads {row['threads']:3d}  {row['physics_steps_per_s']:12.0f} physics steps/s  "
              f"control step {row['control_step_ms']:8.3f} ms  real-time factor {row['real_time_factor']:9.2f} "
              f"per vessel, "
              f"{row['vessel_seconds_per_s']:10.1f} vessel-s/s  {'finite' if row['finite'] else 'NON-FINITE'}")
    vs = compare(rows, ours, cfg.vessel.timestep)
    g = vs["gazebo"]
    if g["peer_one_vessel_over_gazebo"] is not None:
        print(f"Gazebo (one vessel, about real time): the peer runs one vessel at "
              f"{g['peer_one_vessel_over_gazebo']:.1f} x "
              f"real time; at its best {g['peer_best_vessel_seconds_per_s_over_gazebo']:.0f} vessel-s per s")
    if ours is not None:
        print(f"ours ({vs['ours_device']}) / peer:")
        for r in vs["per_batch"]:
            print(f"B={r['batch']:5d}  ours {r['ours_physics_steps_per_s']:12.0f}  "
                  f"peer {r['peer_physics_steps_per_s']:12.0f}"
                  f"  ours/peer {r['ours_over_peer']:8.3f}  real-time factor ours {r['ours_real_time_factor']:9.2f}, "
                  f"peer {r['peer_real_time_factor']:9.2f}")
        b = vs["best"]
        print(f"best: ours {b['ours_physics_steps_per_s']:.0f} (B={b['ours_batch']}) / peer "
              f"{b['peer_physics_steps_per_s']:.0f} (B={b['peer_batch']}) = {b['ours_over_peer']:.3f}")
        if g["ours_one_vessel_over_gazebo"] is not None:
            print(f"Gazebo: ours runs one vessel at {g['ours_one_vessel_over_gazebo']:.2f} x real time; at its best "
                  f"{g['ours_best_vessel_seconds_per_s_over_gazebo']:.0f} vessel-s per s")
    if args.json:
        args.json.write_text(json.dumps({"settings": settings, "rows": rows, "vs": vs}, indent=2))


if __name__ == "__main__":
    main()
