"""Sea states: the batched wind/wave parameters, the paper's presets and a random sampler.

Convention: `wind_direction` (radians) is the direction the wind blows and the waves
travel *toward*, counter-clockwise from the world +x axis. The vessel holds its bow on
+x, so it is also the direction relative to the bow: 0 = following sea, 90 deg = beam
sea from starboard. `wind_speed` is U10 (m/s at 10 m).

Wave age: the presets, the paper's trials and the sampler's default are fetch-limited
seas, Omega_c from ECKV's fetch law over `FETCH_M` = 100 km of open water (a coastal
sea: calm 0.85, moderate 0.90, rough 1.0), not the fully developed 0.84 that a 6 m/s
wind needs ~350 km and half a day to build. This is the sea-side half of the deck-tilt
calibration (README, "Calibration"; a fit to the paper's deck tilts, not a validation): with
fully developed seas the locked deck of the 5 m hull tilts 3.60 deg in rough seas against the
paper's 2.97 (bench/results/calibration/deck.json, by `bench/calibrate_deck.py --record`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from waves.spectra import OMEGA_C_RANGE, eckv_omega_c_from_fetch

# Preset name -> U10 (m/s), as in the paper's table; `BANDS` are the ranges the
# domain-randomising sampler draws from for that preset.
PRESETS: dict[str, float] = {"calm": 2.0, "moderate": 4.0, "rough": 6.0}
BANDS: dict[str, tuple[float, float]] = {
    "calm": (1.5, 2.5),
    "moderate": (3.5, 4.5),
    "rough": (5.5, 6.5),
    "mixed": (1.5, 6.5),
}
PAPER_DIRECTIONS_DEG: tuple[float, ...] = (0.0, 22.5, 45.0, 67.5, 90.0)
FETCH_M = 100_000.0  # open water upwind of the trials, m


class SeaState(NamedTuple):
    """A batch of sea states; every field has a leading batch axis B."""

    wind_speed: jax.Array  # (B,) U10, m/s
    wind_direction: jax.Array  # (B,) rad, direction of travel, CCW from +x
    omega_c: jax.Array  # (B,) inverse wave age, 0.84 = fully developed
    key: jax.Array  # (B, 2) uint32 PRNG keys for the random phases


def _is_concrete(x: object) -> bool:
    return not isinstance(x, jax.core.Tracer)


def validate_sea_state(sea: SeaState) -> None:
    """Raise ValueError naming the offending parameter; a no-op under jit (tracers)."""
    if not all(_is_concrete(x) for x in sea):
        return
    u = np.asarray(sea.wind_speed)
    if not np.all(np.isfinite(u)) or np.any(u <= 0.0):
        raise ValueError(f"wind_speed must be finite and > 0 m/s, got {u.min() if u.size else u}")
    if not np.all(np.isfinite(np.asarray(sea.wind_direction))):
        raise ValueError("wind_direction must be finite")
    oc = np.asarray(sea.omega_c)
    lo, hi = OMEGA_C_RANGE
    if not np.all(np.isfinite(oc)) or np.any(oc < lo - 1e-6) or np.any(oc > hi + 1e-6):
        raise ValueError(f"omega_c must lie in [{lo}, {hi}] (inverse wave age), got {oc.min()}..{oc.max()}")
    shapes = {np.shape(sea.wind_speed), np.shape(sea.wind_direction), np.shape(sea.omega_c)}
    if len(shapes) != 1 or len(next(iter(shapes))) != 1 or np.shape(sea.key)[:1] != next(iter(shapes)):
        raise ValueError("wind_speed, wind_direction, omega_c and key must share one batch axis")


def make_sea_states(
    wind_speed: np.ndarray | float,
    wind_direction_deg: np.ndarray | float,
    key: jax.Array,
    omega_c: np.ndarray | float | None = None,
) -> SeaState:
    """Sea states from explicit winds (broadcast to one batch), one PRNG key each.

    omega_c None: the fetch-limited sea of `FETCH_M` for each wind.
    """
    u, d = np.broadcast_arrays(
        np.atleast_1d(np.asarray(wind_speed, np.float32)), np.atleast_1d(np.asarray(wind_direction_deg, np.float32))
    )
    if omega_c is None:  # a bad wind gives a bad omega_c too: validate_sea_state names the wind first
        omega_c = np.asarray(eckv_omega_c_from_fetch(u, FETCH_M))
    u, d, oc = np.broadcast_arrays(u, d, np.atleast_1d(np.asarray(omega_c, np.float32)))
    sea = SeaState(
        wind_speed=jnp.asarray(u),
        wind_direction=jnp.asarray(np.deg2rad(d), jnp.float32),
        omega_c=jnp.asarray(oc),
        key=jax.random.split(key, u.shape[0]),
    )
    validate_sea_state(sea)
    return sea


def preset(name: str, wind_direction_deg: np.ndarray | float, key: jax.Array) -> SeaState:
    """The paper's named sea state (`calm`, `moderate`, `rough`) at the given direction(s)."""
    if name not in PRESETS:
        raise ValueError(f"unknown sea state {name!r}; choose one of {sorted(PRESETS)}")
    return make_sea_states(PRESETS[name], wind_direction_deg, key)


def sample_sea_states(
    key: jax.Array,
    batch: int,
    wind_range: tuple[float, float] = BANDS["mixed"],
    direction_range_deg: tuple[float, float] = (0.0, 360.0),
    fetch_range_m: tuple[float, float] = (FETCH_M, FETCH_M),
) -> SeaState:
    """Uniformly random sea states over ranges (domain randomisation; directions over the full circle by default); jit-safe.

    Wave age follows the wind and a fetch drawn log-uniformly from `fetch_range_m`.
    """
    for name, (lo, hi) in (("wind_range", wind_range), ("fetch_range_m", fetch_range_m)):
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
            raise ValueError(f"{name} must be finite with 0 < low <= high, got {(lo, hi)}")
    k_u, k_d, k_f, k_s = jax.random.split(key, 4)
    uniform = lambda k, lo, hi: jax.random.uniform(k, (batch,), jnp.float32, lo, hi)  # noqa: E731
    wind = uniform(k_u, *wind_range)
    fetch = jnp.exp(uniform(k_f, math.log(fetch_range_m[0]), math.log(fetch_range_m[1])))
    return SeaState(
        wind_speed=wind,
        wind_direction=jnp.deg2rad(uniform(k_d, *direction_range_deg)),
        omega_c=eckv_omega_c_from_fetch(wind, fetch),
        key=jax.random.split(k_s, batch),
    )


__all__ = [
    "BANDS",
    "FETCH_M",
    "PAPER_DIRECTIONS_DEG",
    "PRESETS",
    "SeaState",
    "make_sea_states",
    "preset",
    "sample_sea_states",
    "validate_sea_state",
]
