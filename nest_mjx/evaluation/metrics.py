"""Trial metrics in plain numpy: stabilisation efficacy, Student-t 95 % confidence intervals, Wilson intervals of a
success rate, sea-state groups.

Efficacy follows the paper: (1 - mean Nest tilt / mean deck tilt) x 100, the share of the
deck's tilt the Nest takes away. Confidence intervals are the Student-t interval of a mean
over independent trials; the t quantile is computed exactly (the closed-form t
distribution function for integer degrees of freedom, Abramowitz & Stegun 26.7.3-4,
inverted by bisection), so this module needs nothing beyond numpy. A success rate (the
share of trials landed) gets the Wilson score interval, which stays inside [0, 1] and
keeps its width at 0 or n successes, where the normal approximation collapses to a point.
"""

from __future__ import annotations

import functools
import math
import statistics
from collections.abc import Mapping

import numpy as np

CONFIDENCE = 0.95


def efficacy_pct(mean_deck: np.ndarray | float, mean_nest: np.ndarray | float) -> np.ndarray:
    """Stabilisation efficacy (%) = (1 - mean Nest tilt / mean deck tilt) x 100, elementwise."""
    deck = np.asarray(mean_deck, dtype=np.float64)
    nest = np.asarray(mean_nest, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (1.0 - nest / deck) * 100.0


def _t_central_mass(t: float, dof: int) -> float:
    """P(|T| < t) for Student's t with `dof` (integer >= 1) degrees of freedom (A&S 26.7.3-4)."""
    theta = math.atan(t / math.sqrt(dof))
    cos2 = math.cos(theta) ** 2
    if dof % 2:
        k = np.arange(1, (dof - 1) // 2)
        series = 1.0 + np.cumprod(2 * k / (2 * k + 1) * cos2).sum()
        return 2.0 / math.pi * (theta + math.sin(theta) * math.cos(theta) * series) if dof > 1 else 2.0 * theta / math.pi
    k = np.arange(1, dof // 2)
    return math.sin(theta) * (1.0 + np.cumprod((2 * k - 1) / (2 * k) * cos2).sum())


@functools.lru_cache(maxsize=256)
def t_quantile(dof: int, confidence: float = CONFIDENCE) -> float:
    """Two-sided Student-t critical value: P(|T| < t) = confidence, for integer dof >= 1."""
    if dof < 1:
        raise ValueError(f"dof must be >= 1, got {dof}")
    lo, hi = 0.0, 1.0
    while _t_central_mass(hi, dof) < confidence:
        lo, hi = hi, 2.0 * hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _t_central_mass(mid, dof) < confidence else (lo, mid)
    return 0.5 * (lo + hi)


def summarise(values: np.ndarray) -> tuple[float, float]:
    """Mean and Student-t 95 % CI half width of the mean; the half width is nan for n < 2 (both nan for n = 0)."""
    x = np.asarray(values, dtype=np.float64).ravel()
    if x.size == 0:
        return math.nan, math.nan
    mean = float(x.mean())
    if x.size == 1:
        return mean, math.nan
    return mean, t_quantile(x.size - 1) * float(x.std(ddof=1)) / math.sqrt(x.size)


def wilson_interval(successes: int, trials: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval (lower, upper) of a success probability from `successes` of `trials`; nan, nan for
    no trials."""
    if not 0 <= successes <= trials:
        raise ValueError(f"expected 0 <= successes <= trials, got {successes} of {trials}")
    if trials == 0:
        return math.nan, math.nan
    z = statistics.NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p, z2 = successes / trials, z * z / trials
    centre = (p + z2 / 2.0) / (1.0 + z2)
    half = z * math.sqrt(p * (1.0 - p) / trials + z2 / (4.0 * trials)) / (1.0 + z2)
    return max(0.0, centre - half), min(1.0, centre + half)


def sea_state_masks(wind_speed: np.ndarray, sea_states: Mapping[str, float]) -> dict[str, np.ndarray]:
    """Boolean mask per named sea state: the trials run at that state's wind speed (m/s)."""
    wind = np.asarray(wind_speed, dtype=np.float64)
    return {name: np.isclose(wind, speed) for name, speed in sea_states.items()}


def summarise_by_sea_state(
    columns: Mapping[str, np.ndarray], masks: Mapping[str, np.ndarray]
) -> dict[str, dict[str, tuple[float, float]]]:
    """(mean, CI half width) of every column over the trials selected by each sea state's mask."""
    return {name: {col: summarise(np.asarray(v)[mask]) for col, v in columns.items()} for name, mask in masks.items()}
