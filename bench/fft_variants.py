"""Where the time of a wave-field step goes: spectrum update vs inverse FFT, and FFT layouts.

    python bench/fft_variants.py [--batch 4096]

Times, at one batch size and the default grid: the whole field step; the elementwise
spectrum update alone; the inverse real FFT alone on a ready spectrum; the same FFT as
two 1-D passes; and the FFT with the channel axis leading.
"""

from __future__ import annotations

import argparse
import functools
import time

import numpy as np

import jax
import jax.numpy as jnp

from waves import WaveGrid, field_at, make_spectrum, sample_sea_states


def best_time(fn, *args, repeats: int = 20) -> float:
    """Best wall time of a jitted call, seconds (compile excluded)."""
    jax.block_until_ready(fn(*args))
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - start)
    return best


def dft_matmul(n: int, precision: jax.lax.Precision):
    """Inverse real 2-D DFT of a half-plane spectrum written as real matrix products."""
    iy = np.arange(n)
    ky = np.fft.fftfreq(n, 1.0 / n)
    kx = np.arange(n // 2 + 1)
    ang_y = 2 * np.pi * np.outer(iy, ky) / n
    weight = np.where((kx == 0) | (kx == n // 2), 1.0, 2.0)[:, None]
    ang_x = 2 * np.pi * np.outer(kx, iy) / n
    cy, sy = jnp.asarray(np.cos(ang_y), jnp.float32), jnp.asarray(np.sin(ang_y), jnp.float32)
    ax, bx = jnp.asarray(weight * np.cos(ang_x), jnp.float32), jnp.asarray(weight * np.sin(ang_x), jnp.float32)
    mm = functools.partial(jnp.matmul, precision=precision)

    def run(x: jax.Array) -> jax.Array:
        xr, xi = x.real, x.imag
        yr = mm(cy, xr) - mm(sy, xi)
        yi = mm(sy, xr) + mm(cy, xi)
        return (mm(yr, ax) - mm(yi, bx)) / (n * n)

    return jax.jit(run)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=4096)
    args = parser.parse_args()
    grid = WaveGrid()
    n, b = grid.n, args.batch
    spec = jax.jit(lambda s: make_spectrum(grid, s))(sample_sea_states(jax.random.PRNGKey(0), b))
    ready = jax.random.normal(jax.random.PRNGKey(1), (b, 3, n, n // 2 + 1), jnp.complex64)

    variants = {
        "field step (update + irfft2)": (jax.jit(lambda s: field_at(grid, s, 1.0).channels), spec),
        "irfft2 alone (B,3,N,N/2+1)": (jax.jit(lambda x: jnp.fft.irfft2(x, s=(n, n))), ready),
        "two 1-D passes": (jax.jit(lambda x: jnp.fft.irfft(jnp.fft.ifft(x, axis=-2), n=n, axis=-1)), ready),
        "irfft2, channel axis first": (
            jax.jit(lambda x: jnp.fft.irfft2(jnp.swapaxes(x, 0, 1), s=(n, n))),
            ready,
        ),
        "complex ifft2 of a full plane": (
            jax.jit(lambda x: jnp.fft.ifft2(jnp.concatenate([x, x[..., 1:-1]], -1)[:, :2])),
            ready,
        ),
    }
    for precision in ("DEFAULT", "HIGH", "HIGHEST"):
        variants[f"DFT as matmuls, {precision}"] = (dft_matmul(n, jax.lax.Precision[precision]), ready)
    reference = jnp.fft.irfft2(ready, s=(n, n))
    for precision in ("DEFAULT", "HIGH", "HIGHEST"):
        err = jnp.max(jnp.abs(dft_matmul(n, jax.lax.Precision[precision])(ready) - reference))
        print(f"DFT as matmuls, {precision}: max error vs irfft2 {float(err) / float(jnp.max(jnp.abs(reference))):.2e} (relative)")
    bytes_min = b * (2 * n * (n // 2 + 1) * 8 + 3 * n * n * 4)
    print(f"device: {jax.devices()[0].device_kind}, batch {b}, grid {n}")
    for name, (fn, arg) in variants.items():
        t = best_time(fn, arg)
        print(f"{name:34s} {1e3 * t:8.3f} ms   min-traffic {bytes_min / t / 1e9:7.1f} GB/s")


if __name__ == "__main__":
    main()
