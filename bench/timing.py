"""Shared timing helper of the benchmark scripts (run as `python bench/<script>.py`)."""

from __future__ import annotations

import time
from typing import Any, Callable

import jax


def timed(fn: Callable[..., Any], *args: Any, repeats: int = 3) -> tuple[float, float]:
    """(compile seconds, best-of-`repeats` run seconds) of a jitted function; compile = first call - best run."""
    start = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - start
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - start)
    return first - best, best
