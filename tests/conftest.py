"""Test session setup: CPU only, float32, JAX's persistent compilation cache; a loader of the repository's scripts;
the environment of a child process (a script, a notebook kernel) that shares that cache."""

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

#: XLA's cheap CPU compile, for a program compiled in a test and run for a moment: about 40 % less compile time for
#: about 3 x slower code (`jax.jit(..., compiler_options=CHEAP_COMPILE)`, or XLA_FLAGS in a child: `child_env`).
CHEAP_COMPILE = {"xla_backend_optimization_level": 0, "xla_llvm_disable_expensive_passes": True}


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


def child_env(cheap: bool = False, **extra: str) -> dict[str, str]:
    """os.environ for a child process (a script, a notebook kernel), with this session's persistent compilation cache
    (a program a child compiled is not compiled again here or in the next child), CHEAP_COMPILE in XLA_FLAGS where
    `cheap` (a child whose programs run for a moment), and `extra`."""
    env = os.environ | {"JAX_COMPILATION_CACHE_DIR": os.path.abspath(jax.config.jax_compilation_cache_dir),
                        "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": str(jax.config.jax_persistent_cache_min_compile_time_secs)}
    if cheap:
        flags = " ".join(f"--{k}={str(v).lower()}" for k, v in CHEAP_COMPILE.items())
        env["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {flags}".strip()
    return env | extra
