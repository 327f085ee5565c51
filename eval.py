"""Evaluate stabilisers on the paper's trials: `python eval.py --controller ... --trials paper`."""

from __future__ import annotations

import sys


def main() -> int:
    """Entry point; the evaluator needs the vessel simulator, which is not built yet."""
    print("eval.py: the evaluator does not exist yet (it needs the vessel and Nest simulator).", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
