"""Train the deck stabiliser (and later the lander): `python train.py --sea rough`."""

from __future__ import annotations

import sys


def main() -> int:
    """Entry point; the SAC trainer is not built yet (see the project's open issues)."""
    print(
        "train.py: the trainer does not exist yet. The ocean (waves/) is built; the vessel "
        "and Nest simulator and the SAC stabiliser come next. Nothing was trained.",
        file=sys.stderr,
    )
    return 1


if __name__ == "__main__":
    sys.exit(main())
