"""Benchmark of the vessel + Nest + waves simulator: physics steps per second and where the time goes.

    python bench/sim_bench.py [--batches 1 1024 4096 16384] [--steps 25] [--backends jax warp] [--json FILE]

Each row times `--steps` control steps (each `substeps` physics steps) of the full
simulator under the locked controller inside one `lax.scan`, compile excluded and
reported apart, then times its parts alone at the same batch: the wave heights (once per
control step), the hull wrench (mesh hydrostatics + damping + wind, every physics step)
and `mjx.step` (the constraint solver and integrator, every physics step). `--backends` runs
the rows under each of MJX's implementations (`SimConfig.backend`), side by side.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp
from mujoco import mjx

from nest_mjx.sim.config import BACKENDS, SimConfig
from nest_mjx.sim.simulator import Simulator, locked_command
from waves import sample_sea_states
from timing import timed  # bench/timing.py: the scripts run as python bench/<name>.py


def bench(sim: Simulator, batch: int, steps: int) -> dict:
    """Time the full step and its parts at one batch size."""
    cfg = sim.config
    state = jax.jit(sim.reset)(jax.random.PRNGKey(0), sample_sea_states(jax.random.PRNGKey(1), batch, (5.5, 6.5)))
    command = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch,) + x.shape), locked_command())

    @jax.jit
    def rollout(state):
        return jax.lax.scan(lambda s, _: (sim.step(s, command), None), state, None, length=steps)[0].data.qpos

    @jax.jit
    def waves_only(spectrum):
        def body(acc, i):
            return acc + sim.hull.wave_heads(spectrum, i * cfg.control_dt).channels[:, 0, 0, 0], None

        return jax.lax.scan(body, jnp.zeros(batch), jnp.arange(steps))[0]

    heights = jax.jit(lambda spec: sim.hull.wave_heads(spec, 0.0))(state.spectrum)

    @jax.jit
    def wrench_only(state, heights):
        def one(data, channels, tile, sea):
            field = heights._replace(channels=channels[None], tile=tile[None])
            return sim.hull.wrench(sim.layout.hull_motion(data), field, sea)

        def body(acc, _):
            return acc + jax.vmap(one)(state.data, heights.channels, heights.tile, state.sea), None

        return jax.lax.scan(body, jnp.zeros((batch, 6)), None, length=steps * cfg.substeps)[0]

    @jax.jit
    def solver_only(data):
        step = jax.vmap(lambda d: mjx.step(sim.mjx_model, d))
        return jax.lax.scan(lambda d, _: (step(d), None), data, None, length=steps * cfg.substeps)[0].qpos

    compile_full, t_full = timed(rollout, state)
    _, t_waves = timed(waves_only, state.spectrum)
    _, t_wrench = timed(wrench_only, state, heights)
    _, t_solver = timed(solver_only, state.data)
    physics_steps = batch * steps * cfg.substeps
    return {
        "backend": sim.backend,
        "batch": batch,
        "physics_steps_per_s": physics_steps / t_full,
        "control_step_ms": 1e3 * t_full / steps,
        "waves_ms_per_control_step": 1e3 * t_waves / steps,
        "wrench_ms_per_control_step": 1e3 * t_wrench / steps,
        "mjx_step_ms_per_control_step": 1e3 * t_solver / steps,
        "compile_s": compile_full,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 1024, 4096, 16384])
    parser.add_argument("--steps", type=int, default=25)
    parser.add_argument("--backends", nargs="+", choices=BACKENDS, default=["jax"])
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    sims = {backend: Simulator(SimConfig(backend=backend)) for backend in args.backends}
    first = next(iter(sims.values()))  # the model and its settings are every backend's
    cfg, model = first.config, first.model
    settings = {
        "device": jax.devices()[0].device_kind,
        "timestep_s": cfg.vessel.timestep,
        "substeps_per_control_step": cfg.substeps,
        "hydrostatics": "every physics step",
        "hull_triangles": int(first.hull.faces.shape[0]),
        "wave_grid": f"{cfg.grid.n}x{cfg.grid.n}, heights once per control step",
        "solver": f"Newton, {model.opt.iterations} iterations, {model.opt.ls_iterations} line-search",
        "nv": int(model.nv),
    }
    print(settings)
    rows = []
    for backend, sim in sims.items():
        for batch in args.batches:
            row = bench(sim, batch, args.steps)
            rows.append(row)
            print(
                f"{backend:4s} B={batch:6d}  {row['physics_steps_per_s']:12.0f} physics steps/s  control step {row['control_step_ms']:8.2f} ms "
                f"(waves {row['waves_ms_per_control_step']:.2f}, wrench {row['wrench_ms_per_control_step']:.2f}, "
                f"mjx.step {row['mjx_step_ms_per_control_step']:.2f})  compile {row['compile_s']:.1f} s"
            )
    if args.json:
        args.json.write_text(json.dumps({"settings": settings, "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
