"""Brax environments, one per file (MuJoCo Playground style): `nest_stabiliser` and `nest_landing`.

Envs build on `sim` and `control`; `evaluation` does not import them.

Registration: `import nest_mjx` puts every env of `ENVS` into Brax's registry, so
`brax.envs.get_environment("nest_stabiliser")` works after it, whichever of the two is imported
first. It stays lazy: importing brax.envs imports jax (seconds), and `import nest_mjx` must not,
since eval.py checks its input on nest_mjx's numpy-only modules before anything slow is
imported. So `register_envs` enters, for each name, a small factory that imports the env's module
when Brax first builds the env; if brax.envs is not imported yet, a one-shot import hook
(`_RegisterAfterImport`) runs `register_envs` right after brax.envs has loaded. Importing an
env's module registers its class itself, which replaces the factory.
"""

from __future__ import annotations

import importlib
import importlib.abc
import sys
from typing import Any, Callable

#: Each env's Brax name -> (its module, its class).
ENVS: dict[str, tuple[str, str]] = {
    "nest_stabiliser": ("nest_mjx.envs.stabiliser", "NestStabiliserEnv"),
    "nest_landing": ("nest_mjx.envs.landing", "NestLandingEnv"),
}

_BRAX_ENVS = "brax.envs"


def _factory(module: str, cls: str) -> Callable[..., Any]:
    def make(**kwargs: Any) -> Any:
        return getattr(importlib.import_module(module), cls)(**kwargs)

    make.__name__ = make.__qualname__ = cls
    make.__doc__ = f"`{module}.{cls}(**kwargs)`, imported on first use."
    return make


def register_envs(brax_envs: Any) -> None:
    """Enter every env of ENVS into brax.envs' registry (`register_environment`), lazily; a name whose
    module is already imported gets its class itself."""
    for name, (module, cls) in ENVS.items():
        loaded = getattr(sys.modules.get(module), cls, None)  # None too while the module is still importing
        brax_envs.register_environment(name, loaded if loaded is not None else _factory(module, cls))


class _RegisterAfterImport(importlib.abc.MetaPathFinder):
    """Finds brax.envs through the other finders and has its loader call `register_envs` once the module has run;
    then leaves sys.meta_path."""

    def find_spec(self, fullname: str, path: Any, target: Any = None) -> Any:
        if fullname != _BRAX_ENVS:
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        for finder in list(sys.meta_path):
            find = getattr(finder, "find_spec", None)
            spec = find(fullname, path, target) if find is not None else None
            if spec is not None:
                break
        else:
            return None
        loader = spec.loader
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        run = loader.exec_module

        def exec_module(module: Any) -> None:
            run(module)
            register_envs(module)

        loader.exec_module = exec_module  # this spec's own loader instance: brax.envs' __loader__ stays the real one
        return spec


def register_on_brax_import() -> None:
    """Register now if brax.envs is imported, else as soon as it is (called by `import nest_mjx`)."""
    if _BRAX_ENVS in sys.modules:
        register_envs(sys.modules[_BRAX_ENVS])
    elif not any(isinstance(f, _RegisterAfterImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _RegisterAfterImport())
