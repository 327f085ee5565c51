"""`python -m bench` from the repository root: the one benchmark command, `bench/run.py`, with the same flags."""

import runpy
from pathlib import Path

runpy.run_path(str(Path(__file__).with_name("run.py")), run_name="__main__")
