"""Property-based tests (issue 17): the Nest's kinematics, the wave field and the replay buffer, over inputs that
hypothesis draws. Derandomized (the same examples every run, so CI cannot flake) and few examples per property,
every jitted function compiled once, to stay within CI's budget."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.sac.replay import Transition, insert, replay_init, sample
from nest_mjx.nest.kinematics import (
    TILT_SEARCH_LIMIT,
    NestGeometry,
    forward_kinematics,
    inverse_kinematics,
    project_to_workspace,
)
from waves.field import HEIGHT, SLOPE_X, WaveGrid, dispersion_cycles, field_at, make_spectrum
from waves.sea_state import OMEGA_C_RANGE, make_sea_states

FEW = settings(max_examples=25, deadline=None, derandomize=True, database=None)  # no .hypothesis folder

# ---------------------------------------------------------------- kinematics

GEOM = NestGeometry()


@jax.jit
def _round_trip(roll: jax.Array, pitch: jax.Array, heave: jax.Array):
    """The request projected into the workspace, its leg lengths (IK), and the pose FK recovers from them."""
    pose = project_to_workspace(GEOM, roll, pitch, heave)
    lengths, _ = inverse_kinematics(GEOM, *pose)
    return jnp.stack(pose), lengths, jnp.stack(forward_kinematics(GEOM, lengths))


tilt = st.floats(-TILT_SEARCH_LIMIT, TILT_SEARCH_LIMIT)


@FEW
@given(roll=tilt, pitch=tilt, heave=st.floats(-2.0 * GEOM.stroke, 2.0 * GEOM.stroke))
def test_inverse_then_forward_kinematics_returns_the_pose_over_the_whole_workspace(roll, pitch, heave) -> None:
    # Requests past the reach land on the workspace's boundary: the round trip covers its edges too.
    pose, lengths, recovered = _round_trip(roll, pitch, heave)
    assert np.all(lengths >= GEOM.leg_min - 1e-6) and np.all(lengths <= GEOM.leg_max + 1e-6), lengths
    np.testing.assert_allclose(recovered, pose, atol=1e-5)


# ---------------------------------------------------------------- wave field

GRID = WaveGrid(n=8)  # small enough to sum the modes directly
N, HALF = GRID.n, GRID.n // 2 + 1
spectrum_of = jax.jit(lambda sea: make_spectrum(GRID, sea))
field_of = jax.jit(lambda spectrum, t: field_at(GRID, spectrum, t))
seas = st.builds(
    lambda u, direction, oc, seed: make_sea_states(u, direction, jax.random.PRNGKey(seed), oc),
    st.floats(1.0, 20.0), st.floats(-180.0, 180.0), st.floats(*OMEGA_C_RANGE), st.integers(0, 2**31 - 1),
)  # fmt: skip
times = st.floats(0.0, GRID.repeat_period_s, exclude_max=True)
PHASE_TOL = 1e-3  # rad


def _full_plane(spectrum) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """h0(k) and h0(-k) on the full N x N lattice (float64 complex), from the half-plane arrays, and the
    integer wavenumbers (iy, ix): for kx < 0, h0(k) = conj(h0_neg_conj(-k)), -k lying in the half plane."""
    h0, neg_conj = np.asarray(spectrum.h0[0], np.complex128), np.asarray(spectrum.h0_neg_conj[0], np.complex128)
    iy, ix = np.meshgrid(np.fft.fftfreq(N, 1.0 / N), np.fft.fftfreq(N, 1.0 / N), indexing="ij")
    iy, ix = iy.astype(int), ix.astype(int)
    full = np.zeros((N, N), np.complex128)
    half = (ix >= 0) & (ix < HALF)
    full[half] = h0[iy[half] % N, ix[half]]
    full[~half] = np.conj(neg_conj[-iy[~half] % N, -ix[~half]])
    return full, full[-iy % N, -ix % N], np.stack([iy, ix])


def _modes_at(spectrum, t: float) -> tuple[np.ndarray, np.ndarray]:
    """H(k, t) = h0(k) e^{-i w t} + conj(h0(-k)) e^{i w t} on the full lattice, and the wavenumbers (iy, ix)."""
    h0, h0_neg, (iy, ix) = _full_plane(spectrum)
    dk = 2.0 * np.pi / float(spectrum.tile[0])
    cycles = np.asarray(dispersion_cycles(GRID, jnp.asarray(np.hypot(iy, ix) * dk, jnp.float32)), np.float64)
    rotor = np.exp(-2j * np.pi * np.mod(cycles * t / GRID.repeat_period_s, 1.0))
    return h0 * rotor + np.conj(h0_neg) * np.conj(rotor), np.stack([iy, ix])


@FEW
@given(sea=seas, t=times)
def test_the_spectrum_is_hermitian_so_the_field_is_real(sea, t: float) -> None:
    # The half plane's kx = 0 column holds k and -k both: the inverse real FFT needs H(-k) = conj(H(k)) there,
    # and the full plane's mode sum is real only with it everywhere.
    spectrum = spectrum_of(sea)
    h, (iy, ix) = _modes_at(spectrum, t)
    np.testing.assert_allclose(h[-iy % N, -ix % N], np.conj(h), atol=1e-7 * np.abs(h).max())
    half = np.asarray(spectrum.h0[0])
    np.testing.assert_array_equal(np.asarray(spectrum.h0_neg_conj[0])[:, 0], np.conj(half[-np.arange(N) % N, 0]))


@FEW
@given(sea=seas, t=times)
def test_the_inverse_real_fft_is_the_complex_mode_sum(sea, t: float) -> None:
    spectrum = spectrum_of(sea)
    h, (iy, ix) = _modes_at(spectrum, t)
    tile = float(spectrum.tile[0])
    cells = np.arange(N) * tile / N
    kx, ky = ix * 2.0 * np.pi / tile, iy * 2.0 * np.pi / tile
    phase = np.exp(1j * (kx[None, None] * cells[None, :, None, None] + ky[None, None] * cells[:, None, None, None]))
    height = np.sum(h * phase, axis=(-2, -1))  # [iy, ix] of the cell, summed over modes
    slope_x = np.sum(1j * kx * h * phase, axis=(-2, -1))
    field = np.asarray(field_of(spectrum, t).channels[0])
    # The field's float32 phase 2 pi frac(m t / T) is good to ~1e-3 rad (waves/field.py), this sum's float64 exact.
    atol = PHASE_TOL * np.abs(h).sum()
    assert np.abs(height.imag).max() <= 1e-6 * atol
    np.testing.assert_allclose(field[HEIGHT], height.real, atol=atol)
    np.testing.assert_allclose(field[SLOPE_X], slope_x.real, atol=atol * np.abs(kx).max())


@FEW
@given(sea=seas, t=st.lists(times, min_size=2, max_size=4))
def test_with_no_opposing_pair_the_field_variance_is_constant_in_time(sea, t: list[float]) -> None:
    # |H(k, t)|^2 = |h0(k)|^2 + |h0(-k)|^2 + 2 Re(h0(k) h0(-k) e^{-2iwt}): constant where no h0(k), h0(-k) pair
    # is nonzero together, as the downwind-folded spreading guarantees. Parseval then fixes the tile's variance.
    spectrum = spectrum_of(sea)
    h0, h0_neg, _ = _full_plane(spectrum)
    assert not np.any((np.abs(h0) > 0) & (np.abs(h0_neg) > 0))
    variances = [float(np.var(np.asarray(field_of(spectrum, s).channels[0, HEIGHT], np.float64))) for s in t]
    np.testing.assert_allclose(variances, variances[0], rtol=1e-4)
    np.testing.assert_allclose(variances[0], 2 * np.sum(np.abs(h0) ** 2), rtol=1e-4)


# ---------------------------------------------------------------- replay buffer

CAPACITY = 8
_insert = jax.jit(insert)


def _batch(first_id: int, n: int) -> Transition:
    """n transitions whose every field holds its id (1, 2, ...; an unwritten slot holds 0). One batch size for
    every insert (its mask picks how many rows are written, 0 to all), so that insert compiles once."""
    ids = jnp.arange(first_id, first_id + n, dtype=jnp.float32)
    return Transition(obs=ids[:, None], action=ids[:, None], reward=ids, next_obs=ids[:, None], terminated=ids)


@FEW
@given(masks=st.lists(st.lists(st.booleans(), min_size=CAPACITY, max_size=CAPACITY), min_size=1, max_size=6),
       seed=st.integers(0, 2**31 - 1))  # fmt: skip
def test_the_buffer_keeps_exactly_the_newest_transitions_and_samples_only_written_ones(masks, seed: int) -> None:
    example = Transition(obs=jnp.zeros(1), action=jnp.zeros(1), reward=jnp.zeros(()), next_obs=jnp.zeros(1),
                         terminated=jnp.zeros(()))  # fmt: skip
    buffer, written, next_id = replay_init(example, CAPACITY), [], 1
    for mask in masks:
        buffer = _insert(buffer, _batch(next_id, len(mask)), jnp.asarray(mask))
        written += [next_id + i for i, valid in enumerate(mask) if valid]
        next_id += len(mask)
        newest = written[-CAPACITY:]
        held = np.asarray(buffer.data.reward[: int(buffer.size)])
        assert int(buffer.size) == len(newest) and sorted(held.tolist()) == newest
        assert np.all(np.asarray(buffer.data.reward[int(buffer.size):CAPACITY]) == 0)  # the rest never written
        if newest:
            drawn = sample(buffer, jax.random.PRNGKey(seed), 64)
            assert set(np.asarray(drawn.reward).tolist()) <= set(newest)
            for leaf in (drawn.obs[:, 0], drawn.action[:, 0], drawn.next_obs[:, 0], drawn.terminated):
                np.testing.assert_array_equal(leaf, drawn.reward)  # whole transitions, never mixed rows
