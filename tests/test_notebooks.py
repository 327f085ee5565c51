"""The notebooks run top to bottom at CI size (`NEST_MJX_NOTEBOOK_SIZE=ci`, CPU): no cell errors, and every cell that
carries a figure in the stored notebook draws one again."""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))


def _figures(nb: nbformat.NotebookNode) -> list[int]:
    """The PNG figures each code cell shows."""
    return [sum("image/png" in o.get("data", {}) for o in cell.get("outputs", []))
            for cell in nb.cells if cell.cell_type == "code"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import jax

    stored = nbformat.read(path, as_version=4)
    assert sum(_figures(stored)) > 0, "the stored notebook carries no figure: store its outputs"
    monkeypatch.setenv("NEST_MJX_NOTEBOOK_SIZE", "ci")
    monkeypatch.setenv("JAX_PLATFORMS", "cpu")
    # The session's persistent compilation cache (conftest.py): the sweep notebooks run one program, compiled once.
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", os.path.abspath(jax.config.jax_compilation_cache_dir))
    monkeypatch.setenv("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", str(jax.config.jax_persistent_cache_min_compile_time_secs))
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}).execute()
    errors = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    missing = [i for i, (want, got) in enumerate(zip(_figures(stored), _figures(nb))) if want and not got]
    assert not missing, f"code cells {missing} drew no figure"
