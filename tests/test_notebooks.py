"""The notebooks run top to bottom at CI size (`NEST_MJX_NOTEBOOK_SIZE=ci`, CPU): no cell errors, and every cell that
carries a figure in the stored notebook draws one again. The kernel compiles cheaply (conftest's CHEAP_COMPILE): at CI
size a sweep's one program runs 2 s of simulated time, so compiling it costs far more than running it."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from conftest import child_env
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))


def _figures(nb: nbformat.NotebookNode) -> list[int]:
    """The PNG figures each code cell shows."""
    return [sum("image/png" in o.get("data", {}) for o in cell.get("outputs", []))
            for cell in nb.cells if cell.cell_type == "code"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(path: Path) -> None:
    stored = nbformat.read(path, as_version=4)
    assert sum(_figures(stored)) > 0, "the stored notebook carries no figure: store its outputs"
    nb = nbformat.read(path, as_version=4)
    env = child_env(cheap=True, NEST_MJX_NOTEBOOK_SIZE="ci", JAX_PLATFORMS="cpu")
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}).execute(env=env)
    errors = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    missing = [i for i, (want, got) in enumerate(zip(_figures(stored), _figures(nb))) if want and not got]
    assert not missing, f"code cells {missing} drew no figure"
