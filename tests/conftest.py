"""Test session setup: CPU only, float32, and JAX's persistent compilation cache."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402

# absolute: a test that changes directory still writes to it (each xdist worker shares the one cache)
jax.config.update("jax_compilation_cache_dir", os.path.abspath(os.environ.get("NEST_MJX_JAX_CACHE", ".jax_cache")))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
