import sys, time, importlib.util
import jax, jax.numpy as jnp, numpy as np
sys.path.insert(0, ".")
from nest_mjx.vessel import hydrostatics as old_module
spec = importlib.util.spec_from_file_location("hs_new", "scratch/hs_new.py"); new = importlib.util.module_from_spec(spec); sys.modules["hs_new"] = new; spec.loader.exec_module(new)
old = old_module
from nest_mjx.vessel.hull import hull_mesh
from nest_mjx.sim.config import SimConfig
cfg = SimConfig()
v, f = hull_mesh(cfg.vessel.hull, refine=cfg.vessel.hull_mesh_refine)
v = jnp.asarray(v, jnp.float32); f = np.asarray(f)
B = int(sys.argv[1])
rng = np.random.default_rng(0)
z = jnp.asarray(rng.normal(0, 0.15, (B, 1)), jnp.float32)
heads = jnp.asarray(rng.normal(0, 0.2, (B, v.shape[0])), jnp.float32)
def make(mod):
    def one(zz, h):
        verts = v + jnp.array([0.0, 0.0, 1.0]) * zz
        depth = (h - verts[:, 2])[f]
        return jnp.concatenate(mod.hydrostatic_wrench(verts[f], depth, jnp.zeros(3)))
    return jax.jit(jax.vmap(one))
for name, mod in (("old", old), ("new", new), ("old", old), ("new", new)):
    fn = make(mod); out = fn(z, heads).block_until_ready()
    t = time.perf_counter(); n = 20
    for _ in range(n): out = fn(z, heads)
    out.block_until_ready()
    print(name, B, f"{(time.perf_counter() - t) / n * 1e3:.2f} ms", float(out[0, 2]))
a, b = make(old)(z, heads), make(new)(z, heads)
print("max rel diff", float(jnp.max(jnp.abs(a - b)) / jnp.max(jnp.abs(a))))
