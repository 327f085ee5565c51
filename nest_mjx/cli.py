"""Command-line plumbing shared by train.py and eval.py: one-line errors (exit 2), argument types, JAX's
persistent compilation cache and a quiet import of MJX."""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import math
import os
from typing import Any, Callable, NoReturn

MAX_SEED = 2**31 - 1  # seeds travel as int32 (jax without x64)
#: The names of `nest_mjx.sensors.suite.SENSOR_SUITES`, for `--sensors` before jax is imported
#: (tests/test_eval_cli.py checks that the two agree; the scripts check again once it is loaded).
SENSOR_SUITE_NAMES: tuple[str, ...] = ("as-built", "no-offset", "ideal")
#: The names of `nest_mjx.sensors.faults.FAULTS`, for `eval.py --fault` before jax is imported (checked likewise).
FAULT_NAMES: tuple[str, ...] = ("none", "imu-frozen", "imu-delayed", "imu-biased", "gps-dropout")
#: The baselines a residual stabiliser policy can sit on, for `train.py --base` before jax is imported: those with a
#: linear form for the policy file (`nest_mjx.control.stabilisers.LINEAR_FORMS`; tests/test_eval_cli.py checks them).
RESIDUAL_BASES: tuple[str, ...] = ("pid", "pid_ff")
#: `nest_mjx.sim.config.BACKEND_CHOICES`, for the scripts' `--backend` before jax is imported (checked likewise).
BACKEND_NAMES: tuple[str, ...] = ("auto", "jax", "warp")
BACKEND_HELP = ("MJX's implementation of the physics step: jax, warp (NVIDIA GPUs, pip install 'mujoco-mjx[warp]') or "
                "auto (default: warp on a GPU where it is installed, else jax)")


#: The persistent compilation cache's folder unless JAX_COMPILATION_CACHE_DIR or NEST_MJX_JAX_CACHE names another;
#: NEST_MJX_JAX_CACHE=off leaves JAX without one.
DEFAULT_CACHE = os.path.join(os.path.expanduser("~"), ".cache", "nest_mjx", "jax")


def use_compilation_cache() -> None:
    """Keep compiled XLA programs on disk, so that a resumed run or a repeated evaluation loads its programs instead of
    compiling them again (minutes of a GPU call). A folder JAX was already given (its own JAX_COMPILATION_CACHE_DIR,
    a caller's `jax.config`) is kept."""
    import jax

    folder = os.environ.get("NEST_MJX_JAX_CACHE", DEFAULT_CACHE)
    if folder != "off" and not jax.config.jax_compilation_cache_dir:
        jax.config.update("jax_compilation_cache_dir", folder)


def import_mjx_quietly() -> None:
    """Import MuJoCo-MJX without the two lines it prints when warp-lang is not installed ("Failed to import warp",
    the normal case off NVIDIA GPUs, where `SimConfig.backend` "auto" runs MJX's JAX implementation). With warp-lang
    installed, MJX is left to import when the simulator needs it, so that a broken install still says why."""
    if importlib.util.find_spec("warp") is None:
        with contextlib.redirect_stdout(io.StringIO()):
            import mujoco.mjx  # noqa: F401


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors are one line, `<prog>: <message>`, with exit status 2 and no traceback."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see --help)\n")


def _converted(text: str, convert: Callable[[str], Any], valid: Callable[[Any], bool], expected: str) -> Any:
    """`convert(text)` if that parses and passes `valid`, else argparse's error naming `expected`."""
    try:
        value = convert(text)
    except ValueError:
        value = None
    if value is None or not valid(value):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def seed(text: str) -> int:
    """A seed in [0, MAX_SEED]."""
    return _converted(text, int, lambda v: 0 <= v <= MAX_SEED, f"an integer in [0, {MAX_SEED}]")


def positive_float(text: str) -> float:
    """A finite number > 0."""
    return _converted(text, float, lambda v: math.isfinite(v) and v > 0.0, "a positive number")


def residual_scale(text: str) -> float:
    """A residual's reach: a number in (0, 1] (a share of the full platform rate)."""
    return _converted(text, float, lambda v: 0.0 < v <= 1.0, "a number in (0, 1]")


def nonnegative_float(text: str) -> float:
    """A finite number >= 0."""
    return _converted(text, float, lambda v: math.isfinite(v) and v >= 0.0, "a number >= 0")


def finite_float(text: str) -> float:
    """Any finite number."""
    return _converted(text, float, math.isfinite, "a finite number")


def positive_int(text: str) -> int:
    """An integer > 0."""
    return _converted(text, int, lambda v: v > 0, "a positive integer")
