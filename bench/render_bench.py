"""Benchmark of the UAV's rendered sensors: renders per second against batch size, on whatever device JAX sees.

    python bench/render_bench.py [--batches 1 16 64 256] [--suite degraded] [--json FILE]

One render = all three modalities of one env (64 x 64 RGB, 32 x 32 thermal, 16 x 64
LiDAR: 6144 rays) with the episode's degradations applied, through
`jax.vmap(render_all)` over a batch of envs, each with its own sea state (the rough
preset's spectrum, own phases), time, UAV position (2-8 m from the pad, 6-12 m up, as
the landing task starts) and yaw. It also times the sea patch alone (the mode sum on
`RenderConfig.sea_nodes`^2 nodes, shared by the three sensors) and the ray casting
(`surfaces`: the patch plus every ray against it and the solids), so the split
between the sea, the casting and the shading + degradations is visible. Compile time is reported apart; runs are best of 3.
Default batches: 1-64 on a CPU, 1-16384 on an accelerator.
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from nest_mjx.rendering import RENDER_SUITES, RenderConfig, Sea, draw_degradation, render_all, surfaces
from nest_mjx.rendering.demo import design_scene
from nest_mjx.rendering.render import patch_under
from timing import timed  # bench/timing.py: the scripts run as python bench/<name>.py
from waves import PRESETS, make_sea_states, make_spectrum

CPU_BATCHES = (1, 4, 16, 64)
ACCELERATOR_BATCHES = (1, 256, 1024, 4096, 16384)


def inputs(config: RenderConfig, batch: int, key: jax.Array) -> tuple:
    """Batched scene, sea, UAV poses, degradation draws and frame keys for `batch` envs."""
    k_sea, k_pos, k_yaw, k_draw, k_frame = jax.random.split(key, 5)
    sea_states = make_sea_states(np.full(batch, PRESETS["rough"]), 30.0, k_sea)
    spectrum = make_spectrum(config.wave_grid, sea_states)
    sea = Sea(spectrum=spectrum, t=jnp.linspace(0.0, 60.0, batch), wind_speed=sea_states.wind_speed)
    scene = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch, *x.shape)), design_scene(config.geometry))
    radius = jax.random.uniform(k_pos, (batch,), minval=2.0, maxval=8.0)
    bearing = jax.random.uniform(jax.random.fold_in(k_pos, 1), (batch,), maxval=2 * jnp.pi)
    height = jax.random.uniform(jax.random.fold_in(k_pos, 2), (batch,), minval=6.0, maxval=12.0)
    pos = jnp.stack([radius * jnp.cos(bearing), radius * jnp.sin(bearing), height], axis=-1)
    yaw = jax.random.uniform(k_yaw, (batch,), maxval=2 * jnp.pi)
    draws = jax.vmap(lambda k: draw_degradation(config.suite, k))(jax.random.split(k_draw, batch))
    return scene, sea, pos, yaw, draws, jax.random.split(k_frame, batch)


def bench(config: RenderConfig, batch: int) -> dict:
    """Time full renders and the sea patch alone for one batch size."""
    scene, sea, pos, yaw, draws, keys = inputs(config, batch, jax.random.PRNGKey(0))
    render = jax.jit(jax.vmap(lambda *a: render_all(config, *a)))
    patch = jax.jit(jax.vmap(lambda s, p: patch_under(config, s, p).channels))
    cast = jax.jit(jax.vmap(lambda *a: surfaces(config, *a)))
    compile_s, run_s = timed(render, scene, sea, pos, yaw, draws, keys)
    _, patch_s = timed(patch, sea, pos)
    _, cast_s = timed(cast, scene, sea, pos, yaw)
    rays = config.rgb.size**2 + config.thermal.size**2 + config.lidar.rings * config.lidar.azimuths
    return {
        "batch": batch,
        "compile_s": round(compile_s, 3),
        "render_s": run_s,
        "renders_per_s": batch / run_s,
        "rays_per_s": batch * rays / run_s,
        "sea_patch_s": patch_s,
        "sea_patch_share": patch_s / run_s,
        "cast_s": cast_s,
        "cast_share": cast_s / run_s,
    }


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+")
    parser.add_argument("--suite", default="degraded", choices=sorted(RENDER_SUITES))
    parser.add_argument("--sea-nodes", type=int, default=RenderConfig().sea_nodes)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    device = jax.devices()[0]
    batches = args.batches or (CPU_BATCHES if device.platform == "cpu" else ACCELERATOR_BATCHES)
    config = RenderConfig(suite=RENDER_SUITES[args.suite], sea_nodes=args.sea_nodes)
    print(f"device: {device.device_kind} ({device.platform}), suite {args.suite}, sea patch {args.sea_nodes}^2, commit {_commit()}")
    print(f"{'batch':>7} {'compile s':>10} {'render ms':>10} {'renders/s':>11} {'Mrays/s':>9} {'sea patch':>10} {'casting':>8}")
    rows = []
    for batch in batches:
        row = bench(config, batch)
        rows.append(row)
        print(
            f"{batch:>7} {row['compile_s']:>10.2f} {1e3 * row['render_s']:>10.2f} {row['renders_per_s']:>11.1f} "
            f"{row['rays_per_s'] / 1e6:>9.2f} {100 * row['sea_patch_share']:>9.0f}% {100 * row['cast_share']:>7.0f}%"
        )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        record = {
            "device": device.device_kind,
            "platform": device.platform,
            "jax": jax.__version__,
            "commit": _commit(),
            "suite": args.suite,
            "sea_nodes": args.sea_nodes,
            "rows": rows,
        }
        args.json.write_text(json.dumps(record, indent=2) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
