"""The FFT ocean: spectra, normalisation, dispersion and direction, sampling, validation."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import waves
from waves import spectra
from waves.field import (
    DISP_X,
    DISP_Y,
    HEIGHT,
    SLOPE_X,
    SLOPE_Y,
    WaveGrid,
    WaveSpectrum,
    directional_variance,
    dispersion_cycles,
    field_at,
    make_spectrum,
)
from waves.sampling import sample_surface
from waves.sea_state import make_sea_states, preset
from waves.spreading import cos_2s, eckv_spreading

GRID = WaveGrid()
K_FINE = np.logspace(-4, 3, 200_000).astype(np.float32)


@jax.jit
def _heights(spectrum: WaveSpectrum, t: jax.Array) -> jax.Array:
    return field_at(GRID, spectrum, t).channels


def _spectrum(name: str, seeds: int, direction_deg: float = 0.0) -> tuple[waves.SeaState, WaveSpectrum]:
    sea = preset(name, np.full(seeds, direction_deg), jax.random.PRNGKey(7))
    return sea, make_spectrum(GRID, sea)


def test_no_wind_is_a_flat_sea_and_a_gale_a_finite_one() -> None:
    # Issue 17's extreme seas: at 0 m/s ECKV holds no energy (a flat, finite field); at 15 m/s, young or fully
    # developed, a finite one whose height grows with the wave age (the fully developed sea is the higher).
    sea = make_sea_states(np.array([0.0, 15.0, 15.0]), 0.0, jax.random.PRNGKey(3), np.array([0.84, 5.0, 0.84]))
    channels = np.asarray(_heights(make_spectrum(GRID, sea), jnp.float32(3.0)))
    assert np.isfinite(channels).all() and not channels[0].any()
    hs = 4.0 * channels[1:, HEIGHT].std(axis=(-2, -1))
    assert 0.0 < hs[0] < hs[1], hs


@pytest.mark.parametrize("name", ["calm", "moderate", "rough"])
def test_realised_hs_matches_resolved_band(name: str) -> None:
    sea, spec = _spectrum(name, seeds=64)
    variance, _ = directional_variance(GRID, sea)
    expected_hs = 4.0 * np.sqrt(float(jnp.sum(variance[0])))
    eta = _heights(spec, jnp.float32(3.0))[:, HEIGHT]
    realised_hs = 4.0 * np.sqrt(float(jnp.mean(eta**2)))
    assert realised_hs == pytest.approx(expected_hs, rel=0.05)


@pytest.mark.parametrize("name", ["calm", "moderate", "rough"])
def test_grid_truncation_loses_little_hs(name: str) -> None:
    sea, _ = _spectrum(name, seeds=1)
    variance, _ = directional_variance(GRID, sea)
    grid_hs = 4.0 * np.sqrt(float(jnp.sum(variance)))
    full_hs = float(spectra.significant_wave_height(spectra.eckv(K_FINE, waves.PRESETS[name], sea.omega_c[0]), K_FINE))
    assert 0.97 * full_hs < grid_hs <= full_hs * 1.001


@pytest.mark.parametrize("wind", [2.0, 4.0, 6.0])
def test_pierson_moskowitz_hs(wind: float) -> None:
    hs = float(spectra.significant_wave_height(spectra.pierson_moskowitz(K_FINE, wind), K_FINE))
    assert hs == pytest.approx(0.21 * wind**2 / spectra.GRAVITY, rel=0.03)


def test_eckv_runs_about_twenty_percent_above_pm() -> None:
    for wind in (4.0, 6.0):
        ratio = float(
            spectra.significant_wave_height(spectra.eckv(K_FINE, wind), K_FINE)
            / spectra.significant_wave_height(spectra.pierson_moskowitz(K_FINE, wind), K_FINE)
        )
        assert 1.1 < ratio < 1.3


def test_spectra_non_negative_everywhere() -> None:
    k = jnp.logspace(-4, 4, 4000)[None, :]
    winds = jnp.array([0.5, 1.0, 2.0, 2.5, 2.7, 4.0, 6.0, 15.0])[:, None]
    for omega_c in (0.84, 2.0, 5.0):
        s = spectra.eckv(k, winds, omega_c)
        assert bool(jnp.all(jnp.isfinite(s))) and bool(jnp.all(s >= 0.0))
    assert bool(jnp.all(spectra.pierson_moskowitz(k, winds) >= 0.0))
    assert bool(jnp.all(spectra.jonswap(k, winds, 20_000.0) >= 0.0))
    # The clamp matters: the calm preset's alpha_m is negative before clamping.
    ustar = float(spectra.eckv_friction_velocity(2.0, 0.84))
    assert 1.0 + np.log(ustar / spectra.ECKV_CM) < 0.0


def test_spreading_functions_integrate_to_one() -> None:
    theta = jnp.linspace(-jnp.pi, jnp.pi, 20001)
    for s in (1.0, 5.0, 20.0):
        assert float(jnp.trapezoid(cos_2s(theta, s), theta)) == pytest.approx(1.0, rel=1e-3)
    for k in (0.2, 2.0, 50.0):
        for folded in (True, False):
            d = eckv_spreading(k, theta, 6.0, folded=folded)
            assert float(jnp.trapezoid(d, theta)) == pytest.approx(1.0, rel=1e-3)
    upwind = eckv_spreading(0.3, jnp.array([jnp.pi, 0.75 * jnp.pi]), 6.0)
    assert float(jnp.max(upwind)) == 0.0


def test_field_is_real_with_zero_mean() -> None:
    _, spec = _spectrum("rough", seeds=2)
    fields = _heights(spec, jnp.float32(11.0))
    eta = fields[0, HEIGHT]
    assert abs(float(jnp.mean(eta))) < 1e-5 * float(jnp.std(eta))
    # The inverse real FFT keeps only the Hermitian part of what it is given: the real
    # field's spectrum must give back h(k, t) exactly, so no amplitude was dropped.
    full = jnp.fft.fft2(eta)
    n = GRID.n
    rotor_half = _half_plane_h(spec, 11.0)[0]
    assert np.allclose(np.asarray(full[:, : n // 2 + 1]) / n**2, np.asarray(rotor_half), atol=1e-6)


def _half_plane_h(spec: WaveSpectrum, t: float) -> jax.Array:
    """h(k, t) on the half plane, recomputed here from the definition."""
    n = GRID.n
    iy = np.fft.fftfreq(n, 1.0 / n)[:, None]
    ix = np.fft.rfftfreq(n, 1.0 / n)[None, :]
    dk = 2 * np.pi / np.asarray(spec.tile)[:, None, None]
    kmag = jnp.sqrt((ix * dk) ** 2 + (iy * dk) ** 2)
    omega = dispersion_cycles(GRID, kmag) * 2 * np.pi / GRID.repeat_period_s
    return spec.h0 * jnp.exp(-1j * omega * t) + spec.h0_neg_conj * jnp.exp(1j * omega * t)


def _dominant_mode_only(spec: WaveSpectrum) -> tuple[WaveSpectrum, tuple[int, int]]:
    """Keep only the strongest half-plane mode (the single spectral component)."""
    power = jnp.abs(spec.h0[0]) ** 2 + jnp.abs(spec.h0_neg_conj[0]) ** 2
    iy, ix = np.unravel_index(int(jnp.argmax(power)), power.shape)
    mask = jnp.zeros_like(power).at[iy, ix].set(1.0)
    return spec._replace(h0=spec.h0 * mask, h0_neg_conj=spec.h0_neg_conj * mask), (int(iy), int(ix))


@pytest.mark.parametrize("direction_deg", [0.0, 60.0, 150.0, 250.0])
def test_single_component_crest_moves_at_phase_speed(direction_deg: float) -> None:
    _, spec = _spectrum("moderate", seeds=1, direction_deg=direction_deg)
    single, (iy, ix) = _dominant_mode_only(spec)
    n, tile = GRID.n, float(spec.tile[0])
    ky = np.fft.fftfreq(n, 1.0 / n)[iy] * 2 * np.pi / tile
    kx = ix * 2 * np.pi / tile
    k = np.hypot(kx, ky)
    dt = 0.2  # well under a period, so the phase does not wrap
    # Track the crest: the phase of eta's Fourier coefficient at +k falls or rises with t.
    coeff = [jnp.fft.fft2(_heights(single, jnp.float32(t))[0, HEIGHT])[iy, ix] for t in (1.0, 1.0 + dt)]
    dphase = float(jnp.angle(coeff[1] / coeff[0]))
    # eta ~ cos(k.x - s w t): the crest moves along s k at speed w / k.
    velocity = -dphase / dt / k**2 * np.array([kx, ky])
    speed = np.linalg.norm(velocity)
    assert speed == pytest.approx(np.sqrt(spectra.GRAVITY / k), rel=0.01)
    # Which way it goes is the next test's: one lattice mode of a spread sea points anywhere within the spread.


def _mean_travel_direction_deg(fields_t0: np.ndarray, fields_t1: np.ndarray) -> float:
    """The realised field's mean direction of travel, from the heights alone at two close instants.

    Each Fourier mode of eta at +k advances its phase by -w dt when it travels toward +k and by +w dt toward -k;
    the power-weighted mean of those signed unit wavevectors over every mode and sea state is the mean direction.
    """
    n = fields_t0.shape[-1]
    c0, c1 = np.fft.fft2(fields_t0), np.fft.fft2(fields_t1)
    f = np.fft.fftfreq(n, 1.0 / n)
    ky, kx = np.meshgrid(f, f, indexing="ij")
    kmag = np.maximum(np.hypot(kx, ky), 1.0)
    weight = np.abs(c0) ** 2 * -np.sign(np.angle(c1 * np.conj(c0)))
    return float(np.rad2deg(np.arctan2(np.sum(weight * ky / kmag), np.sum(weight * kx / kmag))))


@pytest.mark.parametrize("name", ["calm", "rough"])
@pytest.mark.parametrize("direction_deg", [0.0, 37.0, 150.0, 250.0, 300.0])
def test_the_sea_travels_toward_its_wind_direction(name: str, direction_deg: float) -> None:
    # 64 sea states of the preset (ECKV spreading folded downwind): the estimator's scatter from the random
    # amplitudes and the square lattice is ~1-2 deg; waves travelling upwind, or x and y swapped, miss by 70-180.
    _, spec = _spectrum(name, seeds=64, direction_deg=direction_deg)
    dt = 0.1  # under a tenth of the shortest period that carries energy: no phase wraps
    heights = [np.asarray(_heights(spec, jnp.float32(t))[:, HEIGHT], np.float64) for t in (1.0, 1.0 + dt)]
    error = (_mean_travel_direction_deg(*heights) - direction_deg + 180.0) % 360.0 - 180.0
    assert abs(error) < 3.0


def test_slopes_are_the_derivatives_of_the_height() -> None:
    # Modes up to a sixteenth of the grid's wavenumbers only (the rough peak is the third), so a central
    # difference over one cell is within (k h)^2 / 6 < 3 % of the derivative; a slope channel with its sign
    # flipped or its axes swapped is off by its whole size.
    _, spec = _spectrum("rough", seeds=2, direction_deg=30.0)
    n = GRID.n
    iy = np.abs(np.fft.fftfreq(n, 1.0 / n))[:, None]
    ix = np.fft.rfftfreq(n, 1.0 / n)[None, :]
    keep = jnp.asarray((iy <= n // 16) & (ix <= n // 16))
    spec = spec._replace(h0=spec.h0 * keep, h0_neg_conj=spec.h0_neg_conj * keep)
    channels = np.asarray(_heights(spec, jnp.float32(5.0)), np.float64)  # [b, channel, iy, ix]
    cell = np.asarray(spec.tile, np.float64)[:, None, None] / n
    eta = channels[:, HEIGHT]
    for channel, axis in ((SLOPE_X, -1), (SLOPE_Y, -2)):
        difference = (np.roll(eta, -1, axis=axis) - np.roll(eta, 1, axis=axis)) / (2.0 * cell)
        assert np.abs(difference).max() > 0.01  # the field has slopes worth comparing
        np.testing.assert_allclose(channels[:, channel], difference, atol=0.04 * np.abs(difference).max())


def test_narrow_spread_slope_direction_follows_wind() -> None:
    grid = WaveGrid(spreading="cos_2s", spreading_s=40.0)
    for direction_deg in (20.0, 75.0):
        sea = preset("rough", np.full(8, direction_deg), jax.random.PRNGKey(3))
        f = field_at(grid, make_spectrum(grid, sea), 0.0)
        sx, sy = np.asarray(f.channels[:, SLOPE_X]).ravel(), np.asarray(f.channels[:, SLOPE_Y]).ravel()
        cov = np.cov(np.stack([sx, sy]))
        evals, evecs = np.linalg.eigh(cov)
        axis = evecs[:, -1]
        angle = np.rad2deg(np.arctan2(axis[1], axis[0])) % 180.0
        assert abs(angle - direction_deg) < 5.0
        assert evals[-1] > 5 * evals[0]


def test_batched_field_equals_per_sea_state() -> None:
    sea = make_sea_states([2.0, 3.3, 6.0], [10.0, 45.0, 80.0], jax.random.PRNGKey(1), omega_c=[0.84, 1.5, 0.9])
    batched = field_at(GRID, make_spectrum(GRID, sea), jnp.array([0.5, 7.0, 100.0])).channels
    for i, t in enumerate((0.5, 7.0, 100.0)):
        one = jax.tree.map(lambda x: x[i : i + 1], sea)
        single = field_at(GRID, make_spectrum(GRID, one), t).channels[0]
        assert np.allclose(batched[i], single, atol=1e-5 * float(jnp.max(jnp.abs(single))))


def test_sampling_at_nodes_returns_nodes_and_is_periodic() -> None:
    _, spec = _spectrum("moderate", seeds=2, direction_deg=30.0)
    f = field_at(GRID, spec, 4.0)
    n = GRID.n
    cell = np.asarray(f.tile) / n
    rng = np.random.default_rng(0)
    idx = rng.integers(0, n, size=(2, 50, 2))
    nodes = idx * cell[:, None, None]
    height, normal = sample_surface(f, jnp.asarray(nodes, jnp.float32))
    b = np.arange(2)[:, None]
    node_h = np.asarray(f.channels)[b, HEIGHT, idx[..., 1], idx[..., 0]]
    node_sx = np.asarray(f.channels)[b, SLOPE_X, idx[..., 1], idx[..., 0]]
    assert np.allclose(height, node_h, atol=1e-5)
    assert np.allclose(-normal[..., 0] / normal[..., 2], node_sx, atol=1e-5)
    assert np.allclose(np.linalg.norm(normal, axis=-1), 1.0, atol=1e-6)
    points = rng.uniform(-5.0, 5.0, size=(2, 50, 2)).astype(np.float32)
    shift = np.array([3.0, -2.0])[None, None, :] * np.asarray(f.tile)[:, None, None]
    h0, _ = sample_surface(f, jnp.asarray(points))
    h1, _ = sample_surface(f, jnp.asarray(points + shift, jnp.float32))
    assert np.allclose(h0, h1, atol=1e-4)


def test_field_repeats_exactly_after_repeat_period() -> None:
    _, spec = _spectrum("rough", seeds=1)
    a = _heights(spec, jnp.float32(0.25))
    b = _heights(spec, jnp.float32(0.25 + GRID.repeat_period_s))
    assert np.allclose(a, b, atol=1e-5)


def test_choppy_sampling_inverts_the_displacement() -> None:
    grid = WaveGrid(choppiness=1.0)
    sea = preset("rough", [30.0], jax.random.PRNGKey(5))
    f = field_at(grid, make_spectrum(grid, sea), 2.0)
    n, cell = grid.n, float(f.tile[0]) / grid.n
    idx = np.random.default_rng(1).integers(0, n, size=(40, 2))
    ch = np.asarray(f.channels[0])
    displaced = idx * cell + np.stack([ch[DISP_X, idx[:, 1], idx[:, 0]], ch[DISP_Y, idx[:, 1], idx[:, 0]]], -1)
    height, _ = sample_surface(f, jnp.asarray(displaced[None], jnp.float32))
    # x0 found by fixed-point iteration lands on the node whose displaced position was asked.
    assert np.allclose(height[0], ch[HEIGHT, idx[:, 1], idx[:, 0]], atol=0.02 * ch[HEIGHT].std())


def test_gradient_with_respect_to_wind_speed_is_finite() -> None:
    def sampled_variance(wind: jax.Array) -> jax.Array:
        sea = waves.SeaState(wind[None], jnp.zeros(1), jnp.full(1, 0.84), jax.random.split(jax.random.PRNGKey(0), 1))
        f = field_at(GRID, make_spectrum(GRID, sea), 1.0)
        h, _ = sample_surface(f, jnp.linspace(0.0, 20.0, 64).reshape(1, 32, 2))
        return jnp.mean(h**2)

    grad = jax.grad(sampled_variance)(jnp.float32(5.0))
    assert bool(jnp.isfinite(grad)) and float(grad) != 0.0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"wind_speed": -1.0}, "wind_speed"),
        ({"wind_speed": float("nan")}, "wind_speed"),
        ({"omega_c": 0.5}, "omega_c"),
        ({"omega_c": 7.0}, "omega_c"),
    ],
)
def test_bad_sea_state_raises(kwargs: dict, name: str) -> None:
    args = {"wind_speed": 4.0, "wind_direction_deg": 0.0, "omega_c": 0.84} | kwargs
    with pytest.raises(ValueError, match=name):
        make_sea_states(key=jax.random.PRNGKey(0), **args)


@pytest.mark.parametrize(
    "kwargs, name",
    [({"n": 48}, "n"), ({"n": 4}, "n"), ({"min_tile_m": 3.0}, "min_tile_m"), ({"spectrum": "foo"}, "spectrum")],
)
def test_bad_grid_raises(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        WaveGrid(**kwargs)


def test_unknown_preset_raises() -> None:
    with pytest.raises(ValueError, match="stormy"):
        preset("stormy", 0.0, jax.random.PRNGKey(0))


def test_jonswap_follows_the_fetch_growth_law() -> None:
    wind, fetch = 6.0, 5_000.0  # fetch-limited: g F / U^2 = 1.4e3
    hs = float(spectra.significant_wave_height(spectra.jonswap(K_FINE, wind, fetch), K_FINE))
    growth_law = 1.6e-3 * np.sqrt(spectra.GRAVITY * fetch / wind**2) * wind**2 / spectra.GRAVITY
    assert hs == pytest.approx(growth_law, rel=0.2)
    assert hs < float(spectra.significant_wave_height(spectra.jonswap(K_FINE, wind, 50_000.0), K_FINE))
