"""Benchmark of the fused Pallas wave-field kernel against `field_at` (XLA fusion + cuFFT).

    python bench/fft_fused_bench.py [--batches 1024 4096 16384] [--steps 50] [--json FILE]

First a sweep of kernel settings (precision, sea states per program, warps) at one batch
size, then `field_at` and the best setting of each precision at every batch size. Each
timing is a `lax.scan` of `--steps` field steps (heights + slopes), best of 5 runs,
compile excluded, as in bench/waves_bench.py. Bandwidth is the minimum traffic of a step
(read h0 and conj(h0(-k)), write the three real fields, as waves_bench counts it) over its
time, also as a share of the card's peak (`PEAK_GBPS`, by device kind); the error is the largest |fused - field_at|
of any sea state and channel relative to that field's peak, one step at t = 7.77 s.

The sweep compiles ~16 Triton kernels (expect 2-4 minutes on an H100 in all); `--no-sweep`
times only the default setting (fp16x3, block 4, 4 warps) next to `field_at` (~1 minute);
`--sweep small` tries four likely winners.

Any failure of the Pallas kernel (no Triton lowering on this jax, a launch that asks for
too much shared memory, ...) is printed and skipped; the script always exits 0. Without
a GPU it runs a small interpret-mode smoke check instead.
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from waves import WaveGrid, field_at, make_spectrum, sample_sea_states, sample_surface  # noqa: E402

try:
    from waves.field_pallas import field_at_fused, pack_spectrum  # noqa: E402
except Exception as _exc:  # noqa: BLE001 - e.g. a jax without Pallas: report, don't break the caller
    print(f"fft_fused_bench: cannot import waves.field_pallas ({type(_exc).__name__}: {_exc}); skipped")
    sys.exit(0)

from timing import timed  # noqa: E402  (bench/ is on sys.path when run as a script)


PEAK_GBPS = {"H100": 3350.0, "H200": 4800.0}  # SXM HBM3 / HBM3e datasheet peaks, by device-kind substring
ERROR_BUDGETS = (1e-5, 1e-3)  # float32-like; and 100x below bilinear sampling's own error (bench/sampling_error.py)
T_CHECK = 7.77
# (precision, block, num_warps, num_stages or None = default): the sweep at --sweep-batch.
SWEEP = [
    ("fp16x3", 1, 4, None),
    ("fp16x3", 4, 4, None),
    ("fp16x3", 16, 4, None),
    ("fp16x3", 4, 8, None),
    ("fp16x3", 16, 8, None),
    ("fp16", 1, 4, None),
    ("fp16", 4, 4, None),
    ("fp16", 16, 4, None),
    ("fp16", 16, 8, None),
    ("tf32x3", 4, 4, None),
    ("tf32x3", 4, 8, None),
    ("tf32", 4, 4, None),
]
#: `--sweep small`: the candidates most likely to win, for a device call that has other work too.
SMALL_SWEEP = [("fp16x3", 4, 4, None), ("fp16x3", 16, 4, None), ("fp16", 4, 4, None), ("fp16", 16, 4, None)]


def min_traffic_bytes(n: int, batch: int) -> int:
    return batch * (2 * n * (n // 2 + 1) * 8 + 3 * n * n * 4)


def _config_name(cfg: tuple) -> str:
    precision, block, warps, stages = cfg
    return f"{precision} block={block} warps={warps}" + ("" if stages is None else f" stages={stages}")


def _kwargs(cfg: tuple) -> dict:
    precision, block, warps, stages = cfg
    return {"precision": precision, "block": block, "num_warps": warps, "num_stages": stages}


def _scan_steps(step, batch: int, channels: int, steps: int, dt: float = 0.02):
    """jit(spec -> sum over `steps` of a corner of each field), so that nothing is dead code."""

    @jax.jit
    def run(spec):
        def body(acc, i):
            return acc + step(spec, i * dt)[:, :, 0, 0], None

        return jax.lax.scan(body, jnp.zeros((batch, channels)), jnp.arange(steps))[0]

    return run


@jax.jit
def _relative_error(fused: jax.Array, reference: jax.Array) -> jax.Array:
    peak = jnp.max(jnp.abs(reference), axis=(-2, -1))
    return jnp.max(jnp.max(jnp.abs(fused - reference), axis=(-2, -1)) / peak)


def peak_gbps(device_kind: str) -> float | None:
    """The card's datasheet memory bandwidth (GB/s), or None for a card this script doesn't know."""
    return next((gbps for name, gbps in PEAK_GBPS.items() if name in device_kind), None)


class Bench:
    def __init__(self, grid: WaveGrid, steps: int, peak: float | None):
        self.grid = grid
        self.peak = peak
        self.steps = steps
        self.cache: dict[int, tuple] = {}
        self.failed = False

    def data(self, batch: int):
        if batch not in self.cache:
            spec = jax.jit(lambda s: make_spectrum(self.grid, s))(sample_sea_states(jax.random.PRNGKey(0), batch))
            packed = jax.jit(lambda s: pack_spectrum(self.grid, s))(spec)
            reference = jax.jit(lambda s: field_at(self.grid, s, T_CHECK).channels)(spec)
            self.cache = {batch: (spec, packed, reference)}  # keep one batch size resident
        return self.cache[batch]

    def row(self, label: str, batch: int, seconds: float, compile_s: float, error: float | None) -> dict:
        step = seconds / self.steps
        gbps = min_traffic_bytes(self.grid.n, batch) / step / 1e9
        row = {
            "kernel": label,
            "batch": batch,
            "step_ms": 1e3 * step,
            "min_traffic_GBps": gbps,
            "pct_of_peak": None if self.peak is None else 100.0 * gbps / self.peak,
            "max_rel_error": error,
            "compile_s": compile_s,
        }
        self.echo(row)
        return row

    def echo(self, row: dict) -> None:
        error = row["max_rel_error"]
        err = "" if error is None else f"  max rel err {error:.2e}"
        share = "" if self.peak is None else f" ({row['pct_of_peak']:5.1f} % of {self.peak / 1e3:.2f} TB/s)"
        print(
            f"  B={row['batch']:6d}  {row['kernel']:42s} {row['step_ms']:8.3f} ms/step  "
            f"{row['min_traffic_GBps']:7.1f} GB/s{share}{err}  (compile {row['compile_s']:.1f} s)",
            flush=True,
        )

    def baseline(self, batch: int) -> dict:
        spec, _, _ = self.data(batch)
        run = _scan_steps(lambda s, t: field_at(self.grid, s, t).channels, batch, 3, self.steps)
        compile_s, best = timed(run, spec, repeats=5)
        return self.row("field_at (XLA + cuFFT)", batch, best, compile_s, 0.0)

    def loop_overhead(self, batch: int) -> dict:
        """The scan itself with a trivial body: what every step above carries besides the field."""
        _, packed, _ = self.data(batch)
        run = _scan_steps(lambda p, t: (p.planes[:, :3, :1, :1] * t), batch, 3, self.steps)
        compile_s, best = timed(run, packed, repeats=5)
        return self.row("empty scan body (loop overhead)", batch, best, compile_s, None)

    def fused(self, batch: int, cfg: tuple, packed_input: bool = True) -> dict | None:
        spec, packed, reference = self.data(batch)
        kwargs = _kwargs(cfg)
        label = _config_name(cfg) + ("" if packed_input else " +pack/step")
        try:
            one = jax.jit(lambda p: field_at_fused(self.grid, p, T_CHECK, **kwargs).channels)
            error = float(_relative_error(one(packed), reference))
            run = _scan_steps(lambda p, t: field_at_fused(self.grid, p, t, **kwargs).channels, batch, 3, self.steps)
            compile_s, best = timed(run, packed if packed_input else spec, repeats=5)
        except Exception as exc:  # noqa: BLE001 - a benchmark reports and goes on
            message = (str(exc) or repr(exc)).strip().splitlines() or [""]
            print(f"  B={batch:6d}  {label:42s} FAILED: {type(exc).__name__}: {message[0][:300]}", flush=True)
            if not self.failed:  # the whole story once
                self.failed = True
                print("    " + "\n    ".join(traceback.format_exc().strip().splitlines()[-25:]), flush=True)
            return None
        return self.row(label, batch, best, compile_s, error)

    def fused_and_sampled(self, batch: int, cfg: tuple, points: int = 300) -> dict:
        """The Ocean issue's target as one row: fused step + `points` surface samples per sea state."""
        _, packed, _ = self.data(batch)
        xy = jax.random.uniform(jax.random.PRNGKey(1), (batch, points, 2), jnp.float32, -1.5, 1.5)

        def step(p, t):
            height, normal = sample_surface(field_at_fused(self.grid, p, t, **_kwargs(cfg)), xy)
            return (height.sum(-1) + normal[..., 0].sum(-1))[:, None, None, None]

        run = _scan_steps(step, batch, 1, self.steps)
        compile_s, best = timed(run, packed, repeats=5)
        return self.row(f"{_config_name(cfg)} + {points}-point sampling", batch, best, compile_s, None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[1024, 4096, 16384])
    parser.add_argument("--sweep-batch", type=int, default=4096)
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--no-sweep", action="store_true", help="only the default settings and field_at")
    parser.add_argument("--sweep", choices=("full", "small"), default="full", help="which kernel settings to sweep")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    warnings.filterwarnings("ignore", category=DeprecationWarning)  # Pallas Triton backend, jax >= 0.11
    device = jax.devices()[0]
    print(f"device: {device.platform} {device.device_kind}  jax {jax.__version__}", flush=True)
    grid = WaveGrid()
    if device.platform != "gpu":
        print("no GPU: interpret-mode smoke check only (timings meaningless)")
        args.batches, args.sweep_batch, args.steps, args.no_sweep = [4], 4, 2, True
    n = grid.n
    moved = 4 * n * (n // 2) * 4 + n * (n // 2) * 2 + 3 * n * n * 4  # planes + int16 cycles + fields
    print(f"bytes per sea state and step: {min_traffic_bytes(n, 1)} counted (minimum), {moved} moved by the kernel")
    bench = Bench(grid, args.steps, peak_gbps(device.device_kind))
    rows: list[dict] = []
    default = ("fp16x3", 4, 4, None)

    print(f"\nsweep at B={args.sweep_batch} ({args.steps} steps per scan):", flush=True)
    rows.append(bench.baseline(args.sweep_batch))
    rows.append(bench.loop_overhead(args.sweep_batch))
    sweep = [default] if args.no_sweep else (SWEEP if args.sweep == "full" else SMALL_SWEEP)
    results = [(cfg, bench.fused(args.sweep_batch, cfg)) for cfg in sweep]
    rows += [r for _, r in results if r is not None]
    ok = [(cfg, r) for cfg, r in results if r is not None]
    if not ok:
        print("\nno fused configuration ran: Pallas Triton unavailable here? (see the errors above)")
        _write(args.json, device, rows)
        return

    best: dict[str, tuple] = {}
    for cfg, r in ok:
        if cfg[0] not in best or r["step_ms"] < best[cfg[0]][1]["step_ms"]:
            best[cfg[0]] = (cfg, r)
    print("\nbest setting per precision: " + "; ".join(_config_name(c) for c, _ in best.values()), flush=True)

    tops = {}
    for budget in ERROR_BUDGETS:
        within = [(cfg, r) for cfg, r in ok if r["max_rel_error"] < budget]
        if within:
            tops[budget] = min(within, key=lambda cr: cr[1]["step_ms"])
    for cfg in dict.fromkeys(cfg for cfg, _ in tops.values()):
        print(f"\nB={args.sweep_batch}, {_config_name(cfg)}, packing the WaveSpectrum inside every step:")
        if r := bench.fused(args.sweep_batch, cfg, packed_input=False):
            rows.append(r)
        print(f"\nB={args.sweep_batch}, {_config_name(cfg)}, then sampling 300 points per sea state:")
        rows.append(bench.fused_and_sampled(args.sweep_batch, cfg))

    for batch in args.batches:
        print(f"\nB={batch}:", flush=True)
        if batch == args.sweep_batch:
            for r in [rows[0]] + [r for _, r in best.values()]:
                bench.echo(r)
            continue
        rows.append(bench.baseline(batch))
        for cfg, _ in best.values():
            if r := bench.fused(batch, cfg):
                rows.append(r)
    for budget, (cfg, r) in tops.items():
        print(
            f"\nfastest within a {budget:.0e} error budget at B={args.sweep_batch}: {_config_name(cfg)}: "
            f"{r['step_ms']:.3f} ms/step, {r['min_traffic_GBps']:.0f} GB/s, max rel error {r['max_rel_error']:.1e}"
        )
    _write(args.json, device, rows)


def _write(path: Path | None, device, rows: list[dict]) -> None:
    if path:
        path.write_text(json.dumps({"device": device.device_kind, "jax": jax.__version__, "rows": rows}, indent=2))


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    try:
        main()
    except Exception:  # noqa: BLE001 - never break the caller's benchmark chain
        traceback.print_exc()
        print("fft_fused_bench: failed (see above); exiting 0")
    sys.exit(0)
