"""Test session setup: CPU only, float32, JAX's persistent compilation cache; a loader of the repository's scripts."""

import importlib.util
import os
import types
from pathlib import Path
from typing import Callable

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402

# absolute: a test that changes directory still writes to it (each xdist worker shares the one cache)
jax.config.update("jax_compilation_cache_dir", os.path.abspath(os.environ.get("NEST_MJX_JAX_CACHE", ".jax_cache")))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


import pytest  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def load_script() -> Callable[[str, str], types.ModuleType]:
    """`load(path, name)`: the repository script at `path` (eval.py, bench/...) run as a fresh module `name`, one
    per caller, so that a test may patch it without touching another's."""

    def load(path: str, name: str) -> types.ModuleType:
        spec = importlib.util.spec_from_file_location(name, ROOT / path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load
