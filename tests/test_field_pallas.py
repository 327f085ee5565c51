"""The fused Pallas wave-field kernel (interpret mode on the CPU) against `field_at`."""

from __future__ import annotations

import re
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from waves.field import WaveGrid, WaveSpectrum, dispersion_cycles, field_at, make_spectrum, _wavevectors
from waves.field_pallas import FusedSpectrum, _sincos_turns, field_at_fused, pack_spectrum
from waves.sea_state import sample_sea_states

GRID = WaveGrid()
TOL = 1e-5  # max |fused - field_at| over each sea state and channel, relative to that field's peak


@pytest.fixture(scope="module")
def spectrum() -> WaveSpectrum:
    return jax.jit(lambda s: make_spectrum(GRID, s))(sample_sea_states(jax.random.PRNGKey(3), 6))


def _take(spectrum: WaveSpectrum, batch: int) -> WaveSpectrum:
    return jax.tree_util.tree_map(lambda x: x[:batch], spectrum)


def _relative_error(fused: jax.Array, reference: jax.Array) -> float:
    """Worst over sea states and channels of max |difference| / max |reference|."""
    fused, reference = np.asarray(fused), np.asarray(reference)
    peak = np.abs(reference).max(axis=(-2, -1))
    return float((np.abs(fused - reference).max(axis=(-2, -1)) / peak).max())


@pytest.mark.parametrize(
    ("batch", "block", "precision"),
    [(2, 1, "fp16x3"), (3, 2, "fp16x3"), (4, 4, "tf32x3"), (6, 4, "fp16x3"), (3, 4, "ieee")],
)
@pytest.mark.parametrize("slopes", [True, False])
def test_matches_field_at(spectrum: WaveSpectrum, batch: int, block: int, precision: str, slopes: bool) -> None:
    spec = _take(spectrum, batch)
    packed = pack_spectrum(GRID, spec)
    t = jnp.array([0.0, 12.345, 2047.9, 3000.0, 0.02, 777.7][:batch])  # per sea state, some past T
    fused = jax.jit(lambda p, t: field_at_fused(GRID, p, t, slopes, block=block, precision=precision).channels)
    reference = jax.jit(lambda s, t: field_at(GRID, s, t, slopes).channels)
    out, ref = fused(packed, t), reference(spec, t)
    assert out.shape == ref.shape == (batch, 3 if slopes else 1, GRID.n, GRID.n)
    assert out.dtype == jnp.float32
    assert _relative_error(out, ref) < TOL


@pytest.mark.parametrize("t", [0.0, 0.5, 1500.25, 1e5])
def test_scalar_times_and_unpacked_spectrum(spectrum: WaveSpectrum, t: float) -> None:
    spec = _take(spectrum, 2)
    out = field_at_fused(GRID, spec, t)  # packs on the fly, default precision and block
    ref = field_at(GRID, spec, t)
    assert _relative_error(out.channels, ref.channels) < TOL
    np.testing.assert_array_equal(np.asarray(out.tile), np.asarray(spec.tile))


@pytest.mark.parametrize("precision", ["tf32", "fp16"])
def test_single_products_are_coarse_but_close(spectrum: WaveSpectrum, precision: str) -> None:
    spec = _take(spectrum, 2)
    fused = field_at_fused(GRID, spec, 3.0, precision=precision).channels
    err = _relative_error(fused, field_at(GRID, spec, 3.0).channels)
    assert 1e-5 < err < 3e-3  # one 11-bit product per term: why the split modes exist


def test_smaller_grid_and_other_time_period() -> None:
    grid = WaveGrid(n=32, repeat_period_s=600.0)
    spec = make_spectrum(grid, sample_sea_states(jax.random.PRNGKey(5), 2))
    for t in (0.7, 655.0):
        out = field_at_fused(grid, spec, t, block=2, precision="tf32x3").channels
        assert _relative_error(out, field_at(grid, spec, t).channels) < TOL


def test_packing_keeps_field_at_dispersion(spectrum: WaveSpectrum) -> None:
    packed = pack_spectrum(GRID, spectrum)
    assert isinstance(packed, FusedSpectrum)
    n, half = GRID.n, GRID.n // 2
    assert packed.planes.shape == (6, 4, n, half) and packed.planes.dtype == jnp.float32
    assert packed.cycles.shape == (6, n, half) and packed.cycles.dtype == jnp.int16
    _, _, kmag, _ = _wavevectors(n, spectrum.tile, half=True)
    expected = np.asarray(dispersion_cycles(GRID, kmag))[..., :half]
    np.testing.assert_array_equal(np.asarray(packed.cycles, np.float32), expected)
    h0 = np.asarray(spectrum.h0)[..., :half]
    np.testing.assert_allclose(
        np.asarray(packed.planes[:, 0] + packed.planes[:, 2]) / 2, h0.real, rtol=1e-6, atol=1e-12
    )
    assert not np.any(np.asarray(spectrum.h0)[..., half]), "make_spectrum leaves the Nyquist column empty"


def test_sincos_turns_is_accurate() -> None:
    x = np.concatenate([np.linspace(-3.0, 3.0, 20001), np.linspace(0.0, 6100.0, 20001)]).astype(np.float32)
    c, s = (np.asarray(v, np.float64) for v in _sincos_turns(jnp.asarray(x)))
    turns = x.astype(np.float64)
    np.testing.assert_allclose(c, np.cos(2 * np.pi * turns), rtol=0, atol=3e-7)
    np.testing.assert_allclose(s, np.sin(2 * np.pi * turns), rtol=0, atol=3e-7)


@pytest.mark.parametrize(
    ("grid", "kwargs", "match"),
    [
        (WaveGrid(choppiness=0.5), {}, "choppiness"),
        (WaveGrid(n=16), {}, "n >= 32"),
        (GRID, {"precision": "bf16"}, "precision"),
    ],
)
def test_unsupported_settings_raise(spectrum: WaveSpectrum, grid: WaveGrid, kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        field_at_fused(grid, _take(spectrum, 2), 0.0, **kwargs)


#: The card the GPU sessions run on, as an abstract lowering target: from jax 0.11 the Triton lowering asks the
#: device (or the abstract mesh's device) which GPU it compiles for, and a CPU-only host has none.
ABSTRACT_H100 = dict(device_kind="NVIDIA H100 80GB HBM3", num_cores=None, platform="gpu")


@pytest.mark.parametrize("precision", ["fp16x3", "tf32x3", "fp16"])
def test_lowers_to_triton_for_cuda(spectrum: WaveSpectrum, precision: str) -> None:
    """The Pallas -> Triton IR lowering runs without a GPU, for an abstract H100 (jax 0.10 and 0.11 alike)."""
    packed = pack_spectrum(GRID, _take(spectrum, 4))
    step = jax.jit(lambda p: field_at_fused(GRID, p, 1.0, block=2, precision=precision, interpret=False).channels)
    target = jax.sharding.AbstractMesh((1,), ("x",), abstract_device=jax.sharding.AbstractDevice(**ABSTRACT_H100))
    with warnings.catch_warnings(), jax.sharding.use_abstract_mesh(target):
        warnings.simplefilter("ignore", DeprecationWarning)  # jax 0.11 deprecates the Pallas Triton backend
        text = step.trace(packed).lower(lowering_platforms=("cuda",)).as_text()
    calls = re.findall(r"stablehlo\.custom_call @__gpu\$xla\.gpu\.triton", text)
    assert len(calls) == 1, "one fused Triton kernel per field step"
