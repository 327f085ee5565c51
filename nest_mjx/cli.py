"""Command-line plumbing shared by train.py and eval.py: one-line errors (exit 2) and argument types."""

from __future__ import annotations

import argparse
import math
from typing import NoReturn

MAX_SEED = 2**31 - 1  # seeds travel as int32 (jax without x64)


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors are one line, `<prog>: <message>`, with exit status 2 and no traceback."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see --help)\n")


def seed(text: str) -> int:
    """A seed in [0, MAX_SEED]."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"expected an integer in [0, {MAX_SEED}], got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An integer > 0."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value
