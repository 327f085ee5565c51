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
import numbers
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


MAX_WIND_SPEED = 40.0  # m/s U10: hurricane force (32.7 m/s and up) with a margin, twice ECKV's fitted winds;
# far above it the tile runs to kilometres and float32 overflows (1e30 m/s: an infinite tile), so it is refused.
_SEA_FIELDS = ("wind_speed", "wind_direction", "omega_c")


def _is_concrete(x: object) -> bool:
    return not isinstance(x, jax.core.Tracer)


def validate_sea_state(sea: SeaState) -> None:
    """Raise TypeError (not a SeaState, not real numbers) or ValueError naming the offending parameter; under jit
    (tracers) only the type is checked."""
    if not isinstance(sea, SeaState):
        raise TypeError(f"expected a waves.SeaState, got {type(sea).__name__}")
    if not all(_is_concrete(x) for x in sea):
        return
    fields = {name: np.asarray(getattr(sea, name)) for name in _SEA_FIELDS}
    for name, x in fields.items():
        if x.dtype.kind not in "fiu":
            raise TypeError(f"{name} must be real numbers, got dtype {x.dtype}")
    shapes = {x.shape for x in fields.values()}
    if len(shapes) != 1 or len(next(iter(shapes))) != 1 or np.shape(sea.key)[:1] != next(iter(shapes)):
        raise ValueError("wind_speed, wind_direction, omega_c and key must share one batch axis, got shapes "
                         f"{[x.shape for x in fields.values()] + [np.shape(sea.key)]}")
    if not next(iter(shapes))[0]:
        raise ValueError("a sea-state batch needs at least one sea state, got an empty one")
    u, oc = fields["wind_speed"], fields["omega_c"]
    if not np.all(np.isfinite(u) & (u >= 0.0) & (u <= MAX_WIND_SPEED)):  # 0: no wind, a flat sea
        raise ValueError(f"wind_speed must be finite, >= 0 and <= {MAX_WIND_SPEED:g} m/s (U10), got {_worst(u, 0.0)}")
    if not np.all(np.isfinite(fields["wind_direction"])):
        raise ValueError("wind_direction must be finite")
    lo, hi = OMEGA_C_RANGE
    if not np.all(np.isfinite(oc)) or np.any(oc < lo - 1e-6) or np.any(oc > hi + 1e-6):
        raise ValueError(f"omega_c must lie in [{lo}, {hi}] (inverse wave age), got {oc.min()}..{oc.max()}")


def _worst(x: np.ndarray, low: float) -> float:
    """The first non-finite value of x, else its smallest where that is <= low, else its largest."""
    bad = x[~np.isfinite(x)]
    return float(bad[0]) if bad.size else float(x.min() if x.min() <= low else x.max())


def _real(name: str, value: object) -> np.ndarray:
    """value as a float32 array of at least one dimension, or TypeError naming the parameter."""
    array = np.asarray(value)
    if array.dtype.kind not in "fiu":
        raise TypeError(f"{name} must be a real number or an array of them, got {type(value).__name__} "
                        f"of dtype {array.dtype}")
    return np.atleast_1d(array.astype(np.float32))


def _one_batch(**arrays: np.ndarray) -> list[np.ndarray]:
    """The named arrays broadcast to one batch, or ValueError naming their shapes."""
    try:
        return np.broadcast_arrays(*arrays.values())
    except ValueError:
        shapes = ", ".join(f"{name} {a.shape}" for name, a in arrays.items())
        raise ValueError(f"{shapes} do not broadcast to one batch") from None


def _keys(key: jax.Array, count: int) -> jax.Array:
    """count PRNG keys split from key, or TypeError where key is not one PRNG key."""
    try:
        return jax.random.split(key, count)
    except (TypeError, ValueError):
        raise TypeError(f"key must be one PRNG key (jax.random.PRNGKey(seed)), got {type(key).__name__} of shape "
                        f"{np.shape(key)}") from None


def make_sea_states(
    wind_speed: np.ndarray | float,
    wind_direction_deg: np.ndarray | float,
    key: jax.Array,
    omega_c: np.ndarray | float | None = None,
) -> SeaState:
    """Sea states from explicit winds (broadcast to one batch), one PRNG key each.

    omega_c None: the fetch-limited sea of `FETCH_M` for each wind. TypeError or ValueError naming what is wrong.
    """
    u, d = _one_batch(wind_speed=_real("wind_speed", wind_speed),
                      wind_direction_deg=_real("wind_direction_deg", wind_direction_deg))
    if omega_c is None:  # a bad wind gives a bad omega_c too: validate_sea_state names the wind first
        omega_c = np.asarray(eckv_omega_c_from_fetch(u, FETCH_M))
    u, d, oc = _one_batch(wind_speed=u, wind_direction_deg=d, omega_c=_real("omega_c", omega_c))
    sea = SeaState(
        wind_speed=jnp.asarray(u),
        wind_direction=jnp.asarray(np.deg2rad(d), jnp.float32),
        omega_c=jnp.asarray(oc),
        key=_keys(key, u.shape[0]),
    )
    validate_sea_state(sea)
    return sea


def preset(name: str, wind_direction_deg: np.ndarray | float, key: jax.Array) -> SeaState:
    """The paper's named sea state (`calm`, `moderate`, `rough`) at the given direction(s)."""
    if not isinstance(name, str) or name not in PRESETS:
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
    if isinstance(batch, bool) or not isinstance(batch, numbers.Integral) or batch < 1:
        raise ValueError(f"batch must be a positive int, got {batch!r}")
    for name, (lo, hi), low in (("wind_range", wind_range, 0.0), ("fetch_range_m", fetch_range_m, 0.0),
                                ("direction_range_deg", direction_range_deg, -math.inf)):
        if not (math.isfinite(lo) and math.isfinite(hi) and low < lo <= hi):
            raise ValueError(f"{name} must be finite with {'0 < ' if low == 0.0 else ''}low <= high, got {(lo, hi)}")
    if wind_range[1] > MAX_WIND_SPEED:
        raise ValueError(f"wind_range must stay <= {MAX_WIND_SPEED:g} m/s (U10), got {wind_range}")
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
    "MAX_WIND_SPEED",
    "PAPER_DIRECTIONS_DEG",
    "PRESETS",
    "SeaState",
    "make_sea_states",
    "preset",
    "sample_sea_states",
    "validate_sea_state",
]
