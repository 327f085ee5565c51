"""How far bilinear sampling of the FFT grid is from the exact (trigonometric) surface.

    python bench/sampling_error.py [--refine 4] [--seas 8]

The field's spectrum, zero-padded to a grid `--refine` times finer, gives the exact sum
of the same modes at the fine nodes; `sample_surface`'s bilinear interpolation of the
coarse nodes is compared with it there, per channel, as the largest error relative to
that field's peak (the measure `bench/fft_fused_bench.py` uses for the kernels' rounding)
and as an rms ratio. It sets the accuracy a faster, coarser field step can afford.
Runs on any device (a CPU is fine).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from waves import PRESETS, WaveGrid, WaveSpectrum, field_at, make_spectrum, make_sea_states, sample_channels  # noqa: E402

CHANNELS = ("height", "slope x", "slope y")


def refined_spectrum(spectrum: WaveSpectrum, refine: int) -> WaveSpectrum:
    """The same modes on a grid `refine` times finer (zero padding in fftfreq order)."""
    b, n, half = spectrum.h0.shape
    big = refine * n

    def pad(a: jax.Array) -> jax.Array:
        out = jnp.zeros((b, big, big // 2 + 1), a.dtype)
        out = out.at[:, : n // 2, :half].set(a[:, : n // 2])
        return out.at[:, big - n // 2 :, :half].set(a[:, n // 2 :])

    return WaveSpectrum(h0=pad(spectrum.h0), h0_neg_conj=pad(spectrum.h0_neg_conj), tile=spectrum.tile)


def sampling_errors(grid: WaveGrid, preset: str, seas: int, refine: int, t: float = 7.77) -> np.ndarray:
    """(3, 2): per channel, max |bilinear - exact| / peak and rms error / rms field."""
    sea = make_sea_states(np.full(seas, PRESETS[preset]), np.linspace(0, 330, seas), jax.random.PRNGKey(3))
    spectrum = make_spectrum(grid, sea)
    coarse = field_at(grid, spectrum, t)
    fine = field_at(dataclasses.replace(grid, n=refine * grid.n), refined_spectrum(spectrum, refine), t).channels
    big = fine.shape[-1]
    iy, ix = np.meshgrid(np.arange(big), np.arange(big), indexing="ij")
    nodes = np.stack([ix.ravel(), iy.ravel()], -1).astype(np.float32)  # (P, 2) in fine cells
    xy = jnp.asarray(nodes)[None] * (spectrum.tile / big)[:, None, None]
    sampled = sample_channels(coarse, xy)  # (B, P, 3), bilinear as in sample_surface
    exact = fine.reshape(seas, 3, -1).transpose(0, 2, 1)
    err = jnp.abs(sampled - exact)
    peak = jnp.max(jnp.abs(exact), axis=1)
    worst = jnp.max(jnp.max(err, axis=1) / peak, axis=0)
    rms = jnp.sqrt(jnp.mean(err**2, axis=(0, 1)) / jnp.mean(exact**2, axis=(0, 1)))
    return np.stack([np.asarray(worst), np.asarray(rms)], -1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--refine", type=int, default=4)
    parser.add_argument("--seas", type=int, default=8)
    args = parser.parse_args()
    grid = WaveGrid()
    print(f"grid {grid.n} x {grid.n}; exact modes evaluated on a {args.refine}x finer grid; {args.seas} sea states each")
    print(f"{'preset':10s} {'channel':8s} {'max err / peak':>15s} {'rms err / rms':>14s}")
    for preset in ("calm", "moderate", "rough"):
        for name, (worst, rms) in zip(CHANNELS, sampling_errors(grid, preset, args.seas, args.refine)):
            print(f"{preset:10s} {name:8s} {worst:15.2e} {rms:14.2e}")


if __name__ == "__main__":
    main()
