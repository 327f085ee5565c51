"""Execute notebooks top to bottom and write them with their outputs: what the repository's stored notebooks carry.

    NEST_MJX_NOTEBOOK_SIZE=full python bench/execute_notebooks.py notebooks/*.ipynb [--out DIR] [--timeout S]

nbclient runs each notebook in a fresh kernel from the notebook's own folder, as Jupyter would; the size comes from the
environment (`notebooks/sweeps.py`), and each notebook prints the size and the device it ran on. The executed copy goes
to `--out` (default: in place) as soon as it finishes, so a run cut short keeps the notebooks it finished. A notebook
with a failing cell is not written: the error is printed in one line and the script exits 1 after the others.
tests/test_notebooks.py runs the notebooks through `executed` at CI size. On the device machine it needs
bench/notebook-wheels.txt's packages: nbclient, nbformat and ipykernel with their dependencies, at the versions the
test extra installs here (`. .venv/bin/activate && bash ../shared/gpu/fetch-wheels.sh $(cat bench/notebook-wheels.txt)`;
the venv, because fetch-wheels.sh reads versions with pip); `bench/gpu_session.sh notebooks` runs it.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError


def executed(path: Path, timeout: int, env: dict[str, str] | None = None) -> nbformat.NotebookNode:
    """The notebook at `path` run top to bottom in a fresh kernel (in `env`, default this process's environment)."""
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}})
    client.execute(env=dict(os.environ) if env is None else env)
    return nb


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", type=Path, nargs="+")
    parser.add_argument("--out", type=Path, help="folder for the executed copies (default: each in place)")
    parser.add_argument("--timeout", type=int, default=1200, help="seconds a cell may run (default 1200)")
    args = parser.parse_args()
    failed = False
    for path in args.notebooks:
        out = args.out / path.name if args.out else path
        start = time.perf_counter()
        try:
            nb = executed(path, args.timeout)
        except CellExecutionError as error:
            failed = True
            print(f"{path}: a cell failed: {error.ename}: {error.evalue}", flush=True)
            continue
        out.parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, out)
        print(f"{path}: executed in {time.perf_counter() - start:.0f} s, written to {out}", flush=True)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
