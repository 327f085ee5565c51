"""The Tessendorf wave field as one fused Pallas (Triton) kernel: spectrum update + inverse DFT.

`field_at` spends most of its time moving data: an XLA fusion writes the three complex
spectra h, i kx h, i ky h to HBM and cuFFT reads them back for the C2R transform.
`field_at_fused` does the whole step per sea state in one kernel: it reads the packed
half-plane spectrum, evaluates the rotor exp(-2 pi i frac(m t / T)) in registers, forms
the spectra and applies the N x N inverse real 2-D DFT as dense matrix products with
precomputed cos/sin tables, writing only the real (C, N, N) fields:

    Y   = F_y H            along ky, complex:  Yr = Cy Hr - Sy Hi,  Yi = Sy Hr + Cy Hi
    out = Yr A - Yi B      along kx, to real:  A = w cos, B = w sin, w = 1 at kx = 0, else 2

with H of shape (N, N/2) (ky in fftfreq order, kx = 0 .. N/2 - 1). The slopes reuse that
structure: i kx h is a column scaling of Y (no second ky transform) and i ky h a row
scaling of H before it. Per sea state: 8 + 6 real (N x N x N/2) products.

Kernel: a 1-D grid over blocks of `block` sea states; the DFT tables are loaded once per
program and kept (in shared memory) across a loop over the block's sea states, whose
inputs Triton prefetches one state ahead when `num_stages` = 2 (the default for block > 1).

Static resources at N = 64 (Pallas -> TTIR here, compiled by Triton 3.6 + ptxas for sm_90a;
XLA's own Triton may differ a little): fp16x3 block 1: 237 registers, no spills, 64 KB
shared memory; block 4 (loop, prefetch): 255 registers, ~350 B spills, 100 KB, so two
programs of 4 warps per SM either way; tf32x3 needs 128-164 KB (one program per SM).

Layout: `pack_spectrum` turns a `WaveSpectrum` into the arrays the kernel reads (Triton
has no complex dtype): float32 planes of P = h0 + conj(h0(-k)) and Q = h0 - conj(h0(-k))
(so h = P cos(phi) - i Q sin(phi)), the whole periods m of each mode as computed by
`dispersion_cycles` (bit-identical to `field_at`; int16 when the grid bounds them below
2^15, which holds for every tile >= `min_tile_m`), and the tile. Pack once per spectrum
draw; giving `field_at_fused` a `WaveSpectrum` packs it on every call (an extra XLA pass).

The Nyquist column kx = N/2 is dropped: `make_spectrum` always leaves it empty (module
doc of waves.field), so the output equals `field_at` for every spectrum it draws; a
hand-made spectrum with energy there would lose that column.

Precision (`precision=`; max error over a batch relative to each channel's peak, vs
`field_at` = jnp.fft.irfft2, measured in interpret mode; float32 irfft2 itself is ~3e-7):

- "fp16x3" (default): each operand split x = hi + lo into two float16 values after a
  power-of-two scaling per operand tile (peak in [2^14, 2^15): float16 has TF32's 11-bit
  significand but a short exponent), three fp16 tensor-core products hi*hi + hi*lo + lo*hi
  accumulated in float32. ~4e-7, half the tensor-core work and table memory of tf32x3.
- "tf32x3": the same with TF32 halves (bit rounding), no scaling needed. ~4e-7.
- "fp16": one fp16 product per term after the same scaling (~5e-4; twice TF32's
  tensor-core rate, half its table memory). Coarse next to float32, yet far below the
  error of sampling the grid bilinearly (see BENCHMARKS.md).
- "tf32": one TF32 product (~4e-4, too coarse for a 1e-5 budget).
- "ieee": float32 FMA products (Triton's IEEE dot, no tensor cores; ~3e-7, slow).
- "tf32x3_triton": Triton's own 3xTF32 (`DotAlgorithmPreset.TF32_TF32_F32_X3`); GPU
  only: interpret mode runs it as float32 (XLA on CPU has no such algorithm).

The split modes do the rounding themselves, so interpret mode on a CPU reproduces the
GPU's products exactly (only the order of the float32 sums differs): the errors the tests
measure are the GPU's. The rotor uses an own sincos of 2 pi frac (Cephes polynomials on
[-pi/4, pi/4] after an exact quarter-turn reduction), not libdevice's sinf/cosf.

On a GPU the kernel lowers through the Pallas Triton backend (deprecated in jax >= 0.11
with a DeprecationWarning, still the one that takes `plt.CompilerParams`); elsewhere it
runs in Pallas' interpreter (`interpret=None` picks that when the default device is not
a GPU). Requirements: choppiness = 0 (three channels at most) and N >= 32 (Triton's dot
tiles need every side >= 16), N <= 64 on the GPU (shared memory); B need not be a
multiple of `block`. No autodiff rule: differentiate through `field_at`.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax
from jax.experimental import pallas as pl

from waves.field import WaveField, WaveGrid, WaveSpectrum, _wavevectors, dispersion_cycles, wrap_time
from waves.spectra import GRAVITY

PRECISIONS = ("fp16x3", "tf32x3", "fp16", "tf32", "ieee", "tf32x3_triton")
_PARTS = {"tf32x3": 2, "fp16x3": 2, "fp16": 1, "tf32": 1, "ieee": 1, "tf32x3_triton": 1}


class FusedSpectrum(NamedTuple):
    """A `WaveSpectrum` repacked for `field_at_fused` (float32 planes, kx < N/2)."""

    planes: jax.Array  # (B, 4, N, N//2) float32: Re P, Im P, Re Q, Im Q; P = h0 + h0nc, Q = h0 - h0nc
    cycles: jax.Array  # (B, N, N//2) int16 (or float32 for extreme grids): whole periods m
    tile: jax.Array  # (B,) m


def _check_grid(grid: WaveGrid) -> None:
    if grid.choppiness > 0.0:
        raise ValueError(
            f"field_at_fused supports linear waves only (choppiness = 0), got choppiness={grid.choppiness}; "
            "use waves.field.field_at for choppy fields"
        )
    if grid.n < 32:
        raise ValueError(f"field_at_fused needs n >= 32 (Triton dot tiles of at least 16), got n={grid.n}")


def _cycles_dtype(grid: WaveGrid) -> jnp.dtype:
    """int16 when every tile >= min_tile_m keeps m below 2^15 (default grid: m <= ~6100)."""
    k_max = math.sqrt(2.0) * (grid.n // 2) * 2.0 * math.pi / grid.min_tile_m
    m_max = math.sqrt(GRAVITY * k_max) * grid.repeat_period_s / (2.0 * math.pi)
    return jnp.int16 if m_max < 30_000 else jnp.float32


def pack_spectrum(grid: WaveGrid, spectrum: WaveSpectrum) -> FusedSpectrum:
    """Repack a spectrum for the fused kernel; jit/vmap-safe. Do it once per spectrum draw."""
    _check_grid(grid)
    n, half = grid.n, grid.n // 2
    if spectrum.h0.shape[-2:] != (n, half + 1):
        raise ValueError(f"spectrum of shape {spectrum.h0.shape} does not match grid n={n}")
    h0, hnc = spectrum.h0[..., :half], spectrum.h0_neg_conj[..., :half]
    p, q = h0 + hnc, h0 - hnc
    planes = jnp.stack([jnp.real(p), jnp.imag(p), jnp.real(q), jnp.imag(q)], axis=1).astype(jnp.float32)
    _, _, kmag, _ = _wavevectors(n, spectrum.tile, half=True)
    cycles = dispersion_cycles(grid, kmag)[..., :half].astype(_cycles_dtype(grid))
    return FusedSpectrum(planes=planes, cycles=cycles, tile=spectrum.tile)


# ----------------------------------------------------------------------------- numerics


def _round_tf32(x: jax.Array) -> jax.Array:
    """Round float32 to the nearest TF32 value (10 stored mantissa bits), ties away."""
    bits = lax.bitcast_convert_type(x, jnp.int32)
    return lax.bitcast_convert_type((bits + 0x1000) & -8192, jnp.float32)


def _round_tf32_np(x: np.ndarray) -> np.ndarray:
    bits = np.asarray(x, np.float32).view(np.int32)
    return ((bits + np.int32(0x1000)) & np.int32(-8192)).view(np.float32)


def _split_np(x: np.ndarray, precision: str) -> list[np.ndarray]:
    """Host-side split of a constant matrix into the parts its products use."""
    x = np.asarray(x, np.float32)
    if precision in ("tf32x3", "tf32"):
        hi = _round_tf32_np(x)
        return [hi, _round_tf32_np(x - hi)] if precision == "tf32x3" else [hi]
    if precision in ("fp16x3", "fp16"):  # |entries| <= 2: no scaling needed; tiny lo parts are subnormal
        hi = x.astype(np.float16)
        return [hi, (x - hi.astype(np.float32)).astype(np.float16)] if precision == "fp16x3" else [hi]
    return [x]


@functools.lru_cache(maxsize=None)
def _dft_tables(n: int, precision: str) -> tuple[np.ndarray, np.ndarray]:
    """(2, parts, N, N) [Cy, Sy] and (2, parts, N/2, N) [A, -B], split for `precision`."""
    half = n // 2
    idx = np.arange(n)
    ang_y = 2.0 * np.pi * np.outer(idx, idx) / n  # [y, ky index]: fftfreq order is periodic-equal
    kx = np.arange(half)
    weight = np.where(kx == 0, 1.0, 2.0)[:, None]
    ang_x = 2.0 * np.pi * np.outer(kx, idx) / n  # [kx, x]
    fy = np.stack([np.stack(_split_np(m, precision)) for m in (np.cos(ang_y), np.sin(ang_y))])
    fx = np.stack([np.stack(_split_np(m, precision)) for m in (weight * np.cos(ang_x), -weight * np.sin(ang_x))])
    return fy, fx


# Cephes sinf / cosf minimax polynomials on [-pi/4, pi/4].
_SIN = (-1.6666654611e-1, 8.3321608736e-3, -1.9515295891e-4)
_COS = (4.166664568298827e-2, -1.388731625493765e-3, 2.443315711809948e-5)


def _sincos_turns(x: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(cos 2 pi x, sin 2 pi x) for float32 x of any size: exact reduction to 1/8 turn.

    x - round(x) and the quarter-turn remainder are exact in float32, so the only rounding
    is that of the 1/8-turn polynomial (~1e-7); cheaper than libdevice sinf + cosf.
    """
    r = x - jnp.floor(x + 0.5)  # in [-1/2, 1/2]
    q = jnp.floor(4.0 * r + 0.5)  # quarter turns, -2 .. 2
    u = (r - 0.25 * q) * np.float32(2.0 * np.pi)  # in [-pi/4, pi/4]
    u2 = u * u
    sin_u = u + u * u2 * (_SIN[0] + u2 * (_SIN[1] + u2 * _SIN[2]))
    cos_u = 1.0 - 0.5 * u2 + u2 * u2 * (_COS[0] + u2 * (_COS[1] + u2 * _COS[2]))
    quadrant = q - 4.0 * jnp.floor(0.25 * q)  # 0, 1, 2, 3
    swap = (quadrant == 1.0) | (quadrant == 3.0)
    cos_x = jnp.where(swap, sin_u, cos_u)
    sin_x = jnp.where(swap, cos_u, sin_u)
    cos_x = jnp.where((quadrant == 1.0) | (quadrant == 2.0), -cos_x, cos_x)
    sin_x = jnp.where(quadrant >= 2.0, -sin_x, sin_x)
    return cos_x, sin_x


_FP16_PEAK_LOG2 = 14  # scaled peaks in [2^14, 2^15): below fp16's 65504, far above its subnormals


def _pow2_scale(re: jax.Array, im: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(s, 1/s), s a power of two with max(|re|, |im|) * s in [2^14, 2^15).

    float16 keeps 11 significant bits only between 6e-5 and 65504; with the peak near the
    top, the low parts of the split stay exact for entries down to ~2^-28 of the peak.
    """
    peak = jnp.maximum(
        jnp.max(jnp.max(jnp.abs(re), axis=1), axis=0), jnp.max(jnp.max(jnp.abs(im), axis=1), axis=0)
    )
    biased = (lax.bitcast_convert_type(peak, jnp.int32) >> 23) & 0xFF  # peak in [2^(e-127), 2^(e-126))
    biased = jnp.minimum(jnp.maximum(biased, _FP16_PEAK_LOG2 + 1), 253)
    scale = lax.bitcast_convert_type((254 + _FP16_PEAK_LOG2 - biased) << 23, jnp.float32)
    inverse = lax.bitcast_convert_type((biased - _FP16_PEAK_LOG2) << 23, jnp.float32)
    return scale, inverse


class _Ops:
    """The in-kernel split / product rules of one precision mode."""

    def __init__(self, precision: str, interpret: bool):
        self.mode = precision
        self.interpret = interpret
        self.scaled = precision in ("fp16x3", "fp16")

    def split(self, x: jax.Array) -> tuple[jax.Array, ...]:
        if self.mode == "tf32x3":
            hi = _round_tf32(x)
            return hi, _round_tf32(x - hi)
        if self.mode == "tf32":
            return (_round_tf32(x),)
        if self.mode in ("fp16x3", "fp16"):
            hi = x.astype(jnp.float16)
            return (hi, (x - hi.astype(jnp.float32)).astype(jnp.float16)) if self.mode == "fp16x3" else (hi,)
        return (x,)

    def dot(self, a: jax.Array, b: jax.Array) -> jax.Array:
        if self.mode == "ieee" or (self.mode == "tf32x3_triton" and self.interpret):
            precision = lax.Precision.HIGHEST
        elif self.mode == "tf32x3_triton":
            precision = lax.DotAlgorithmPreset.TF32_TF32_F32_X3
        else:
            precision = None  # TF32 on the GPU for float32 operands (they are TF32-exact here)
        if self.interpret and a.dtype == jnp.float16:
            # XLA's CPU f16 dot does not keep exact products; tensor cores do (f32 accumulate).
            a, b = a.astype(jnp.float32), b.astype(jnp.float32)
        return jnp.dot(a, b, precision=precision, preferred_element_type=jnp.float32)

    def product(self, a: tuple[jax.Array, ...], b: tuple[jax.Array, ...], acc: jax.Array | None = None) -> jax.Array:
        """acc + a @ b from the operands' parts: lo*hi + hi*lo + hi*hi (small terms first).

        Written as a chain of `acc + dot`, which Triton folds into one accumulator.
        """
        pairs = [(0, 0)] if len(a) == 1 else [(1, 0), (0, 1), (0, 0)]
        for i, k in pairs:
            term = self.dot(a[i], b[k])
            acc = term if acc is None else acc + term
        return acc


# ----------------------------------------------------------------------------- the kernel


def _field_kernel(planes_ref, cycles_ref, phase_ref, dk_ref, fy_ref, fx_ref, out_ref, *, n, block, slopes, ops):
    half = n // 2
    parts = _PARTS[ops.mode]
    # Loaded once per program, kept across the loop over the block's sea states.
    cy, sy = (tuple(fy_ref[w, p] for p in range(parts)) for w in range(2))
    ax, bx_neg = (tuple(fx_ref[w, p] for p in range(parts)) for w in range(2))

    def scale_of(re, im):
        return _pow2_scale(re, im) if ops.scaled else (None, None)

    def scaled(x, s):
        return x if s is None else x * s

    def stage1(re, im):
        """F_y (re + i im) -> (Yr, Yi), operands already scaled."""
        hr, hi = ops.split(re), ops.split(im)
        yr = ops.product(cy, hr, -ops.product(sy, hi))
        yi = ops.product(cy, hi, ops.product(sy, hr))
        return yr, yi

    def stage2(re, im):
        """sum_kx w Re[(re + i im) e^{i kx x}] -> (N, N) real, operands already scaled."""
        return ops.product(ops.split(re), ax, ops.product(ops.split(im), bx_neg))

    def unscale(x, *factors):
        """x times the product of the scalar factors (None: skipped), one pass over the tile."""
        total = None
        for f in factors:
            if f is not None:
                total = f if total is None else total * f
        return x if total is None else x * total

    def one(j):
        # m t / T turns, rounded once as in field_at; the max (a no-op, both factors are >= 0)
        # keeps Triton from fusing this product into an FMA with the sincos reduction.
        turns = jnp.maximum(cycles_ref[j].astype(jnp.float32) * phase_ref[j], 0.0)
        cos_phi, sin_phi = _sincos_turns(turns)
        pr, pi_, qr, qi = planes_ref[j, 0], planes_ref[j, 1], planes_ref[j, 2], planes_ref[j, 3]
        hr = pr * cos_phi + qi * sin_phi  # h = P cos(phi) - i Q sin(phi)
        hi = pi_ * cos_phi - qr * sin_phi
        s_h, inv_h = scale_of(hr, hi)
        hr, hi = scaled(hr, s_h), scaled(hi, s_h)
        yr, yi = stage1(hr, hi)
        s_y, inv_y = scale_of(yr, yi)
        yr, yi = scaled(yr, s_y), scaled(yi, s_y)
        out_ref[j, 0] = unscale(stage2(yr, yi), inv_y, inv_h)
        if slopes:
            dk = dk_ref[j]
            row = lax.broadcasted_iota(jnp.int32, (n, half), 0)  # built here, not held across the loop
            iy = jnp.where(row < half, row, row - n).astype(jnp.float32)  # fftfreq ky index, |iy| <= N/2
            ix = lax.broadcasted_iota(jnp.int32, (n, half), 1).astype(jnp.float32)  # kx index < N/2
            # i kx h: Y's columns times i kx (|kx index| < N/2: divide by N/2 to stay in range).
            wide = None if s_y is None else np.float32(half)
            narrow = None if s_y is None else np.float32(1.0 / half)
            yxr, yxi = scaled(-ix * yi, narrow), scaled(ix * yr, narrow)
            out_ref[j, 1] = unscale(stage2(yxr, yxi), wide, inv_y, inv_h, dk)
            # i ky h: H's rows times i ky, a second ky transform.
            y2r, y2i = stage1(scaled(-iy * hi, narrow), scaled(iy * hr, narrow))
            s_2, inv_2 = scale_of(y2r, y2i)
            out_ref[j, 2] = unscale(stage2(scaled(y2r, s_2), scaled(y2i, s_2)), inv_2, wide, inv_h, dk)

    if block == 1:
        one(0)
    else:

        def body(j, carry):
            one(j)
            return carry

        lax.fori_loop(0, block, body, 0)


def _divisor_block(batch: int, block: int) -> int:
    """Largest divisor of `batch` not above `block` (Pallas Triton does not mask ragged blocks)."""
    block = max(1, min(block, batch))
    while batch % block:
        block -= 1
    return block


def field_at_fused(
    grid: WaveGrid,
    spectrum: WaveSpectrum | FusedSpectrum,
    t: jax.Array,
    slopes: bool = True,
    block: int = 4,
    precision: str = "fp16x3",
    num_warps: int = 4,
    num_stages: int | None = None,
    interpret: bool | None = None,
) -> WaveField:
    """`field_at` (heights and slopes, linear waves) as one fused kernel; same output.

    `spectrum` is a `WaveSpectrum` (packed on every call) or, better, `pack_spectrum`'s
    result. `block` sea states per program (lowered to the largest divisor of B not above
    it); `precision` as in the module doc; `num_warps` and `num_stages` go to Triton
    (`num_stages=None`: 2 when the block loops, prefetching the next sea state, else 1).
    `interpret=None` runs Pallas' interpreter unless the default device is a GPU.
    """
    _check_grid(grid)
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    if interpret is None:
        interpret = jax.devices()[0].platform != "gpu"
    if not interpret and grid.n > 64:
        raise ValueError(f"field_at_fused on a GPU needs n <= 64 (n=128 asks 256 KB of shared memory), got n={grid.n}")
    packed = spectrum if isinstance(spectrum, FusedSpectrum) else pack_spectrum(grid, spectrum)
    n, half = grid.n, grid.n // 2
    batch = packed.tile.shape[0]
    if packed.planes.shape != (batch, 4, n, half):
        raise ValueError(f"packed planes of shape {packed.planes.shape} do not match grid n={n}")
    t = jnp.broadcast_to(wrap_time(jnp.asarray(t, jnp.float32), grid), (batch,))
    phase = t / grid.repeat_period_s  # as field_at: m * (t / T) turns
    dk = (2.0 * jnp.pi / packed.tile).astype(jnp.float32)
    fy, fx = (jnp.asarray(a) for a in _dft_tables(n, precision))
    channels = 3 if slopes else 1
    bb = _divisor_block(batch, block)
    kernel = functools.partial(_field_kernel, n=n, block=bb, slopes=slopes, ops=_Ops(precision, interpret))
    compiler_params = None
    if not interpret:
        from jax.experimental.pallas import triton as plt

        stages = (2 if bb > 1 else 1) if num_stages is None else num_stages
        compiler_params = plt.CompilerParams(num_warps=num_warps, num_stages=stages)
    out = pl.pallas_call(
        kernel,
        out_shape=jax.ShapeDtypeStruct((batch, channels, n, n), jnp.float32),
        grid=(batch // bb,),
        in_specs=[
            pl.BlockSpec((bb, 4, n, half), lambda i: (i, 0, 0, 0)),
            pl.BlockSpec((bb, n, half), lambda i: (i, 0, 0)),
            pl.BlockSpec((bb,), lambda i: (i,)),
            pl.BlockSpec((bb,), lambda i: (i,)),
            pl.BlockSpec(fy.shape, lambda i: (0, 0, 0, 0)),
            pl.BlockSpec(fx.shape, lambda i: (0, 0, 0, 0)),
        ],
        out_specs=pl.BlockSpec((bb, channels, n, n), lambda i: (i, 0, 0, 0)),
        compiler_params=compiler_params,
        interpret=interpret,
        name="wave_field_fused",
    )(packed.planes, packed.cycles, phase, dk, fy, fx)
    return WaveField(channels=out, tile=packed.tile)


__all__ = ["PRECISIONS", "FusedSpectrum", "field_at_fused", "pack_spectrum"]
