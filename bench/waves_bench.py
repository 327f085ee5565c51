"""Benchmark of the FFT ocean: wave fields per second and point samples per second.

    python bench/waves_bench.py [--batches 1 256 1024 4096 16384] [--points 300] [--json FILE]

For each batch size it times (a) one field step, heights + slopes from the inverse real
FFT, and (b) a field step plus sampling `--points` points per sea state, both inside a
`lax.scan` of `--steps` steps so that dispatch is amortised (compile excluded, reported
apart). Bandwidth is the minimum traffic of a field step (read h0 and conj(h0(-k)),
write the three real fields) over its time: a lower bound of what the memory moved.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from waves import WaveGrid, field_at, make_spectrum, sample_sea_states, sample_surface
from timing import timed  # bench/timing.py: the scripts run as python bench/<name>.py


def bench(grid: WaveGrid, batch: int, points: int, steps: int, dt: float = 0.02) -> dict:
    """Time field steps and field steps + sampling for one batch size."""
    key = jax.random.PRNGKey(0)
    spectrum = jax.jit(lambda s: make_spectrum(grid, s))(sample_sea_states(key, batch))
    xy = jax.random.uniform(key, (batch, points, 2), jnp.float32, -1.5, 1.5)

    @jax.jit
    def fields(spec):
        def body(acc, i):
            ch = field_at(grid, spec, i * dt).channels
            return acc + ch[:, :, 0, 0], None

        return jax.lax.scan(body, jnp.zeros((batch, grid.channels)), jnp.arange(steps))[0]

    @jax.jit
    def fields_and_samples(spec, pts):
        def body(acc, i):
            height, normal = sample_surface(field_at(grid, spec, i * dt), pts)
            return acc + height.sum(-1) + normal[..., 0].sum(-1), None

        return jax.lax.scan(body, jnp.zeros(batch), jnp.arange(steps))[0]

    compile_f, t_f = timed(fields, spectrum, repeats=5)
    compile_s, t_s = timed(fields_and_samples, spectrum, xy, repeats=5)
    n = grid.n
    bytes_min = batch * (2 * n * (n // 2 + 1) * 8 + 3 * n * n * 4)
    step_f, step_s = t_f / steps, t_s / steps
    return {
        "batch": batch,
        "grid": n,
        "points_per_sea": points,
        "field_step_ms": 1e3 * step_f,
        "fields_per_s": batch / step_f,
        "min_traffic_GBps": bytes_min / step_f / 1e9,
        "field_and_sample_step_ms": 1e3 * step_s,
        "samples_per_s": batch * points / step_s,
        "compile_s": compile_f + compile_s - t_f - t_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 256, 1024, 4096, 16384])
    parser.add_argument("--points", type=int, default=300)
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    jax.config.update("jax_compilation_cache_dir", str(Path.home() / ".cache" / "nest_mjx_jax"))
    device = jax.devices()[0]
    print(f"device: {device.platform} {device.device_kind}")
    grid = WaveGrid()
    rows = []
    for batch in args.batches:
        row = bench(grid, batch, args.points, args.steps)
        rows.append(row)
        print(
            f"B={batch:6d}  field {row['field_step_ms']:8.3f} ms  {row['fields_per_s']:11.0f} fields/s  "
            f"{row['min_traffic_GBps']:8.1f} GB/s  | field+{args.points} pts {row['field_and_sample_step_ms']:8.3f} ms  "
            f"{row['samples_per_s']:13.0f} samples/s  (compile {row['compile_s']:.1f} s)"
        )
    if args.json:
        args.json.write_text(json.dumps({"device": device.device_kind, "rows": rows}, indent=2))


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
