"""The Tessendorf FFT wave field, batched over a leading sea-state axis.

Each sea state gets its own periodic N x N tile of side L = max(peak_wavelengths x
lambda_p, min_tile_m), so the seas are resolved alike (cells of lambda_p / 21 at the
default 64 x 3 above the minimum tile) instead of a calm sea falling between the nodes
of a grid sized for a rough one. With the directional spectrum Psi(k) = S(|k|) D(theta) / |k|:

    h0(k)   = sqrt(Psi(k) dk^2 / 2) (xi_r + i xi_i) / sqrt(2),   xi ~ N(0, 1)
    h(k, t) = h0(k) e^{-i w t} + conj(h0(-k)) e^{+i w t},        w = sqrt(g |k|)
    eta(x)  = sum_k h(k, t) e^{i k.x}

so that E[eta^2] = sum Psi dk^2 and a component travels toward +k (downwind). Slopes are
i k h, the horizontal displacement -i (k/|k|) h times the choppiness factor. The DC
term and the Nyquist row and column are left empty so that the half-spectrum handed to
the inverse real FFT is exactly Hermitian.

Time: w is rounded to a multiple of 2 pi / T (Tessendorf's repeat period, T =
`repeat_period_s`), so the field is exactly T-periodic and the phase is evaluated as
2 pi frac(m t / T) with t wrapped into [0, T): its float32 error stays ~1e-3 rad however
long an episode runs (use `wrap_time`). The rounding shifts w by at most pi / T.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from waves.sea_state import SeaState, validate_sea_state
from waves.spectra import GRAVITY, eckv, eckv_peak_wavenumber, jonswap, pierson_moskowitz
from waves.spreading import cos_2s, eckv_spreading

HEIGHT, SLOPE_X, SLOPE_Y, DISP_X, DISP_Y = range(5)
#: WaveGrid's annotations -> (the types each field accepts, what its error calls them).
_FIELD_KINDS = {"int": (numbers.Integral, "an int"), "float": (numbers.Real, "a real number"), "str": (str, "a str")}
SPECTRA = ("eckv", "pierson_moskowitz", "jonswap")
SPREADINGS = ("eckv", "cos_2s")


@dataclasses.dataclass(frozen=True)
class WaveGrid:
    """Static settings of the FFT tile and of the spectrum it is filled from.

    Defaults: 64 x 64 cells over 3 peak wavelengths, at least 4 lengths of the 5 m
    hull (the presets' fetch-limited seas, `python bench/sea_facts.py`: rough 69.7 m tile,
    1.09 m cells; moderate 37.6 m, 0.59 m; calm 20.0 m, 0.31 m), ECKV spectrum with ECKV
    spreading folded downwind, linear (non-choppy) waves.
    """

    n: int = 64
    peak_wavelengths: float = 3.0
    min_tile_m: float = 20.0
    body_length_m: float = 5.0  # the floating body the tile must comfortably hold
    repeat_period_s: float = 2048.0
    choppiness: float = 0.0
    spectrum: str = "eckv"
    spreading: str = "eckv"
    spreading_s: float = 5.0  # cos-2s exponent
    fetch_m: float = 50_000.0  # JONSWAP fetch

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value, (kind, called) = getattr(self, field.name), _FIELD_KINDS[field.type]
            if isinstance(value, bool) or not isinstance(value, kind):
                raise TypeError(f"{field.name} must be {called}, got {value!r}")
            if kind is numbers.Real and not math.isfinite(value):
                raise ValueError(f"{field.name} must be finite, got {value}")
        if self.n < 8 or self.n & (self.n - 1):
            raise ValueError(f"n must be a power of two >= 8, got {self.n}")
        if not self.peak_wavelengths >= 1.0:
            raise ValueError(f"peak_wavelengths must be >= 1, got {self.peak_wavelengths}")
        if not self.body_length_m > 0.0:
            raise ValueError(f"body_length_m must be > 0, got {self.body_length_m}")
        if not self.min_tile_m >= 4.0 * self.body_length_m:
            raise ValueError(
                f"min_tile_m={self.min_tile_m} is too small for a {self.body_length_m} m hull "
                "(the tile must be at least 4 hull lengths)"
            )
        if not self.repeat_period_s > 0.0:
            raise ValueError(f"repeat_period_s must be > 0, got {self.repeat_period_s}")
        if not 0.0 <= self.choppiness <= 2.0:
            raise ValueError(f"choppiness must lie in [0, 2], got {self.choppiness}")
        if self.spectrum not in SPECTRA:
            raise ValueError(f"spectrum must be one of {SPECTRA}, got {self.spectrum!r}")
        if self.spreading not in SPREADINGS:
            raise ValueError(f"spreading must be one of {SPREADINGS}, got {self.spreading!r}")
        if not self.spreading_s > 0.0:
            raise ValueError(f"spreading_s must be > 0, got {self.spreading_s}")
        if not self.fetch_m > 0.0:
            raise ValueError(f"fetch_m must be > 0, got {self.fetch_m}")

    @property
    def channels(self) -> int:
        """Field channels: height and slopes, plus displacements when choppy."""
        return 5 if self.choppiness > 0.0 else 3


class WaveSpectrum(NamedTuple):
    """Initial amplitudes of a batch of sea states (the slow-changing part)."""

    h0: jax.Array  # (B, N, N//2+1) complex64, h0(k) on the half plane kx >= 0
    h0_neg_conj: jax.Array  # (B, N, N//2+1) complex64, conj(h0(-k))
    tile: jax.Array  # (B,) tile side L, m


class WaveField(NamedTuple):
    """Real-space fields at one instant; channels in the order HEIGHT, SLOPE_X, ... ."""

    channels: jax.Array  # (B, C, N, N) float32, index [b, c, iy, ix]
    tile: jax.Array  # (B,) m


def tile_length(grid: WaveGrid, wind_speed: jax.Array, omega_c: jax.Array) -> jax.Array:
    """Tile side L per sea state: `peak_wavelengths` ECKV peak wavelengths, at least `min_tile_m`."""
    peak_wavelength = 2.0 * jnp.pi / eckv_peak_wavenumber(wind_speed, omega_c)
    return jnp.maximum(grid.peak_wavelengths * peak_wavelength, grid.min_tile_m)


def _lattice(n: int, half: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integer wavenumber indices (iy, ix) and the mask of modes the tile carries.

    `half` keeps the kx >= 0 half plane that the inverse real FFT takes. DC and the
    Nyquist row and column are masked out (their partner -k is themselves).
    """
    f = np.fft.fftfreq(n, 1.0 / n).astype(np.float32)
    fx = np.fft.rfftfreq(n, 1.0 / n).astype(np.float32) if half else f
    iy, ix = np.meshgrid(f, fx, indexing="ij")
    valid = (np.abs(iy) < n // 2) & (np.abs(ix) < n // 2) & ((ix != 0) | (iy != 0))
    return iy, ix, valid


def _wavevectors(n: int, tile: jax.Array, half: bool) -> tuple[jax.Array, jax.Array, jax.Array, np.ndarray]:
    """(kx, ky, |k|, valid) for each tile, shapes (B, N, N or N//2+1)."""
    iy, ix, valid = _lattice(n, half)
    dk = (2.0 * jnp.pi / tile)[:, None, None]
    kmag = jnp.asarray(np.sqrt(np.maximum(ix**2 + iy**2, 1e-12))) * dk  # no k = 0: finite gradients
    return ix * dk, iy * dk, kmag, valid


def _omnidirectional(grid: WaveGrid, k: jax.Array, sea: SeaState) -> jax.Array:
    u = sea.wind_speed[:, None, None]
    if grid.spectrum == "eckv":
        return eckv(k, u, sea.omega_c[:, None, None])
    if grid.spectrum == "pierson_moskowitz":
        return pierson_moskowitz(k, u)
    return jonswap(k, u, grid.fetch_m)


def _spreading(grid: WaveGrid, k: jax.Array, theta: jax.Array, sea: SeaState) -> jax.Array:
    if grid.spreading == "eckv":
        return eckv_spreading(k, theta, sea.wind_speed[:, None, None], sea.omega_c[:, None, None])
    return cos_2s(theta, grid.spreading_s)


def directional_variance(grid: WaveGrid, sea: SeaState) -> tuple[jax.Array, jax.Array]:
    """Psi(k) dk^2 on the full N x N lattice (B, N, N) and the tile L (B,).

    Its sum over the lattice is the surface variance the grid resolves.
    """
    tile = tile_length(grid, sea.wind_speed, sea.omega_c)
    _, _, kmag, valid = _wavevectors(grid.n, tile, half=False)
    iy, ix, _ = _lattice(grid.n, half=False)
    theta = np.arctan2(iy, ix) - sea.wind_direction[:, None, None]
    psi = _omnidirectional(grid, kmag, sea) * _spreading(grid, kmag, theta, sea) / kmag
    dk = 2.0 * jnp.pi / tile[:, None, None]
    return jnp.where(valid, psi * dk**2, 0.0), tile


def make_spectrum(grid: WaveGrid, sea: SeaState) -> WaveSpectrum:
    """Draw the random initial amplitudes h0 of every sea state; jit/vmap-safe.

    Validates concrete inputs (TypeError or ValueError naming the parameter); under jit it trusts their values.
    """
    if not isinstance(grid, WaveGrid):
        raise TypeError(f"grid must be a waves.WaveGrid, got {type(grid).__name__}")
    validate_sea_state(sea)
    variance, tile = directional_variance(grid, sea)
    n = grid.n

    def gaussian(key: jax.Array) -> jax.Array:
        xr, xi = jax.random.normal(key, (2, n, n), jnp.float32)
        return (xr + 1j * xi) / jnp.sqrt(2.0)

    amplitude = jnp.where(variance > 0.0, jnp.sqrt(jnp.maximum(variance, 1e-30) / 2.0), 0.0)
    h0 = amplitude * jax.vmap(gaussian)(sea.key)
    h0_neg = jnp.roll(jnp.flip(h0, axis=(1, 2)), shift=(1, 1), axis=(1, 2))  # h0(-k)
    half = n // 2 + 1
    return WaveSpectrum(
        h0=h0[..., :half].astype(jnp.complex64),
        h0_neg_conj=jnp.conj(h0_neg[..., :half]).astype(jnp.complex64),
        tile=tile,
    )


def wrap_time(t: jax.Array, grid: WaveGrid) -> jax.Array:
    """Time folded into [0, repeat_period_s), where the field repeats exactly."""
    return jnp.mod(t, grid.repeat_period_s)


def dispersion_cycles(grid: WaveGrid, kmag: jax.Array) -> jax.Array:
    """Whole periods per repeat period of each mode: w = sqrt(g k) rounded to m 2 pi / T."""
    return jnp.round(jnp.sqrt(GRAVITY * kmag) * grid.repeat_period_s / (2.0 * jnp.pi))


def field_at(grid: WaveGrid, spectrum: WaveSpectrum, t: jax.Array, slopes: bool = True) -> WaveField:
    """Heights, slopes (and displacements when choppy) of every sea state at time t (s).

    `t` is a scalar or (B,); it is wrapped into the repeat period first. `slopes=False`
    transforms the height channel alone (a third of the work): what hydrostatics needs.
    """
    kx, ky, kmag, valid = _wavevectors(grid.n, spectrum.tile, half=True)
    h = _amplitudes_at(grid, spectrum, kmag, t)
    spectra = [h, 1j * kx * h, 1j * ky * h] if slopes else [h]
    if slopes and grid.choppiness > 0.0:
        inv_k = jnp.where(valid, 1.0 / jnp.maximum(kmag, 1e-6), 0.0)
        spectra += [-1j * grid.choppiness * kx * inv_k * h, -1j * grid.choppiness * ky * inv_k * h]
    return _to_real_space(grid, spectra, spectrum.tile)


def pressure_heads_at(grid: WaveGrid, spectrum: WaveSpectrum, t: jax.Array, depths: tuple[float, ...]) -> WaveField:
    """The wave's pressure head at fixed depths below the mean surface, one channel per depth (m of water).

    Linear theory: under a mode of amplitude a, the dynamic pressure at depth d is
    rho g a exp(-k d) cos(...), so channel i is the height field with every mode damped by
    exp(-k depths[i]); depth 0 gives the surface height itself. Hydrostatics blends
    these so that the short waves, which die out within a fraction of their length,
    push on the keel less than on the waterline (the Smith effect). Linear waves only:
    the channels carry no horizontal displacement.
    """
    _, _, kmag, _ = _wavevectors(grid.n, spectrum.tile, half=True)
    h = _amplitudes_at(grid, spectrum, kmag, t)
    return _to_real_space(grid, [h * jnp.exp(-kmag * d) for d in depths], spectrum.tile)


def _amplitudes_at(grid: WaveGrid, spectrum: WaveSpectrum, kmag: jax.Array, t: jax.Array) -> jax.Array:
    """Complex height amplitudes h(k, t) = h0 e^{-i w t} + conj(h0(-k)) e^{i w t} on the half plane."""
    cycles = dispersion_cycles(grid, kmag)
    t = jnp.broadcast_to(wrap_time(jnp.asarray(t, jnp.float32), grid), spectrum.tile.shape)
    frac = jnp.mod(cycles * (t / grid.repeat_period_s)[:, None, None], 1.0)
    rotor = jnp.exp(-2j * jnp.pi * frac)
    return spectrum.h0 * rotor + spectrum.h0_neg_conj * jnp.conj(rotor)


def _to_real_space(grid: WaveGrid, spectra: list[jax.Array], tile: jax.Array) -> WaveField:
    """Inverse real FFT of half-plane spectra (each (B, N, N//2+1)) into a (B, C, N, N) field."""
    n = grid.n
    channels = jnp.fft.irfft2(jnp.stack(spectra, axis=1), s=(n, n), axes=(-2, -1)) * (n * n)
    return WaveField(channels=channels.astype(jnp.float32), tile=tile)


__all__ = [
    "DISP_X",
    "DISP_Y",
    "HEIGHT",
    "SLOPE_X",
    "SLOPE_Y",
    "WaveField",
    "WaveGrid",
    "WaveSpectrum",
    "directional_variance",
    "dispersion_cycles",
    "field_at",
    "make_spectrum",
    "pressure_heads_at",
    "tile_length",
    "wrap_time",
]
