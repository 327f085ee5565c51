"""The notebooks run top to bottom at CI size (`NEST_MJX_NOTEBOOK_SIZE=ci`, CPU): no cell errors, and every cell that
carries a figure in the stored notebook draws one again. The kernel compiles cheaply (conftest's CHEAP_COMPILE): at CI
size a sweep's one program runs 2 s of simulated time, so compiling it costs far more than running it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from conftest import child_env

ROOT = Path(__file__).parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def _figures(nb: nbformat.NotebookNode) -> list[int]:
    """The PNG figures each code cell shows."""
    return [sum("image/png" in o.get("data", {}) for o in cell.get("outputs", []))
            for cell in nb.cells if cell.cell_type == "code"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(path: Path, load_script) -> None:
    stored = nbformat.read(path, as_version=4)
    assert sum(_figures(stored)) > 0, "the stored notebook carries no figure: store its outputs"
    executor = load_script("bench/execute_notebooks.py", "execute_notebooks_for_tests")
    nb = executor.executed(path, 600, child_env(cheap=True, NEST_MJX_NOTEBOOK_SIZE="ci", JAX_PLATFORMS="cpu"))
    errors = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    missing = [i for i, (want, got) in enumerate(zip(_figures(stored), _figures(nb))) if want and not got]
    assert not missing, f"code cells {missing} drew no figure"


def test_the_executor_stores_outputs_and_writes_no_failed_notebook(tmp_path: Path) -> None:
    """bench/execute_notebooks.py (how the stored outputs are made): a notebook that runs is written with its
    outputs, one whose cell fails is not, its error is one line, and the exit status says so."""
    good, bad = tmp_path / "good.ipynb", tmp_path / "bad.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("print(6 * 7)")]), good)
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("1 / 0")]), bad)
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "bench/execute_notebooks.py", str(bad), str(good), "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300, env=child_env())
    assert done.returncode == 1, done.stderr[-2000:]
    assert f"{bad}: a cell failed: ZeroDivisionError: division by zero\n" in done.stdout
    assert sorted(p.name for p in out.iterdir()) == ["good.ipynb"]
    (cell,) = nbformat.read(out / "good.ipynb", as_version=4).cells
    assert [o["text"] for o in cell.outputs] == ["42\n"]
