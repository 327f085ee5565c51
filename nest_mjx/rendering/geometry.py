"""Render geometry of the vessel and the pad, their poses, and ray casting against them.

The solids are analytic: the pad is a capped cylinder (`PAD_RADIUS`, `PAD_THICKNESS` of
the Nest's MJCF, its frame at the top surface centre, the `pad_site`); the vessel is a
few convex polytopes (half-space intersections) in the hull frame, sized from
`HullParams`: two demihulls from keel to deck with their bows tapered in plan view, and a
bridge deck between them at deck height (render-only: the MJCF has no cross-deck geom,
the hull's mass budget has one). The Nest's legs and plate sit under the pad and are
left out. A ray meets a convex solid where it has entered every half-space and left none,
so one routine (`_polytopes`) serves every box and wedge.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from nest_mjx.nest.mjcf import PAD_RADIUS, PAD_THICKNESS
from nest_mjx.rotations import as_matrix
from nest_mjx.vessel.mjcf import VesselConfig

SKY, SEA, HULL, DECK, PAD = range(5)  # material ids
MISS = 1e9  # ray parameter of no hit
_PLANES = 8  # half-spaces per polytope (unused ones never bind)


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class RenderGeometry:
    """Static sizes of the render solids (m); the vessel's come from its `VesselConfig`."""

    vessel: VesselConfig = VesselConfig()
    pad_radius: float = PAD_RADIUS
    pad_thickness: float = PAD_THICKNESS
    bow_taper: float = 1.5  # length over which each demihull narrows to its stem
    bridge_length: float = 3.0  # cross-deck, centred on the hull frame origin
    bridge_thickness: float = 0.15

    def polytopes(self) -> tuple[np.ndarray, np.ndarray]:
        """Half-spaces (Q, 8, 4) as rows (n, d) with n . x <= d in the hull frame, and each one's material (Q,)."""
        return _hull_polytopes(self)


@functools.lru_cache(maxsize=8)
def _hull_polytopes(geometry: RenderGeometry) -> tuple[np.ndarray, np.ndarray]:
    hull = geometry.vessel.hull
    deck = geometry.vessel.deck_z
    keel = -hull.kg
    stern, bow = _hull_x_extent(geometry.vessel)
    half = 0.5 * hull.hull_beam
    taper = geometry.bow_taper
    parts, materials = [], []
    for yc in (0.5 * hull.hull_spacing, -0.5 * hull.hull_spacing):
        planes = _box(np.array([stern, yc - half, keel]), np.array([bow, yc + half, deck]))
        planes += [[half, taper, 0.0, bow * half + yc * taper], [half, -taper, 0.0, bow * half - yc * taper]]
        parts.append(planes)
        materials.append(HULL)
    span = 0.5 * hull.hull_spacing
    bridge = 0.5 * geometry.bridge_length
    parts.append(_box(np.array([-bridge, -span, deck - geometry.bridge_thickness]), np.array([bridge, span, deck])))
    materials.append(DECK)
    padded = [p + [[0.0, 0.0, 0.0, 1.0]] * (_PLANES - len(p)) for p in parts]
    return np.asarray(padded, np.float32), np.asarray(materials, np.int32)


def _hull_x_extent(vessel: VesselConfig) -> tuple[float, float]:
    """Stern and bow x of the demihull mesh in the hull frame (the frame origin is the CoM, not midships)."""
    from nest_mjx.vessel.hull import hull_mesh

    with jax.ensure_compile_time_eval():  # the mesh builder uses jnp: keep it out of any trace
        vertices, _ = hull_mesh(vessel.hull, refine=1)
    vertices = np.asarray(vertices)
    return float(vertices[:, 0].min()), float(vertices[:, 0].max())


def _box(lo: np.ndarray, hi: np.ndarray) -> list[list[float]]:
    """The six half-spaces of an axis-aligned box."""
    rows = []
    for axis in range(3):
        n = np.zeros(3)
        n[axis] = 1.0
        rows += [[*n, hi[axis]], [*(-n), -lo[axis]]]
    return rows


class RenderScene(NamedTuple):
    """Where the solids are at one instant (world frame); one env, no batch axis."""

    hull_pos: jax.Array  # (3,) hull frame origin
    hull_rot: jax.Array  # (3, 3) world from hull
    pad_pos: jax.Array  # (3,) pad top-surface centre (the MJCF's pad_site)
    pad_rot: jax.Array  # (3, 3) world from pad; its z is the pad's normal


def make_scene(hull_pos: jax.Array, hull_rot: jax.Array, pad_pos: jax.Array, pad_rot: jax.Array) -> RenderScene:
    """A `RenderScene` from poses whose rotations are (3, 3) matrices or MuJoCo (w, x, y, z) quaternions."""
    f32 = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    return RenderScene(f32(hull_pos), as_matrix(f32(hull_rot)), f32(pad_pos), as_matrix(f32(pad_rot)))


class Hits(NamedTuple):
    """The nearest solid each ray meets (material SKY and t = MISS where none)."""

    t: jax.Array  # (P,) distance along the unit ray
    material: jax.Array  # (P,) int32
    normal: jax.Array  # (P, 3) world, facing the ray
    pad_xy: jax.Array  # (P, 2) hit point in the pad frame (meaningful where material == PAD)


def _polytopes(planes: jax.Array, origin: jax.Array, dirs: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Entry distance (P, Q) into each polytope (MISS where the ray misses) and the index (P, Q) of the plane entered last."""
    n, d = planes[..., :3], planes[..., 3]
    denom = dirs @ n.reshape(-1, 3).T  # (P, Q*K)
    denom = denom.reshape(dirs.shape[0], *d.shape)
    gap = d - jnp.einsum("qkc,c->qk", n, origin)  # >= 0 inside the half-space
    parallel = jnp.abs(denom) < 1e-9  # such a plane never binds, unless the ray runs outside it
    t_plane = gap / jnp.where(parallel, 1.0, denom)
    t_in = jnp.where(~parallel & (denom < 0.0), t_plane, -jnp.inf)
    t_out = jnp.where(~parallel & (denom > 0.0), t_plane, jnp.inf)
    parallel_outside = parallel & (gap < 0.0)
    t_enter = jnp.max(t_in, axis=-1)
    t_exit = jnp.min(t_out, axis=-1)
    hit = (t_enter <= t_exit) & (t_enter > 0.0) & ~jnp.any(parallel_outside, axis=-1)
    return jnp.where(hit, t_enter, MISS), jnp.argmax(t_in, axis=-1)


def _cylinder(radius: float, thickness: float, origin: jax.Array, dirs: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Entry distance (P,) and local normal (P, 3) of a z-axis cylinder r <= radius, -thickness <= z <= 0."""
    dz = jnp.where(jnp.abs(dirs[:, 2]) < 1e-9, 1e-9, dirs[:, 2])
    t_top, t_bottom = -origin[2] / dz, (-thickness - origin[2]) / dz
    slab_in, slab_out = jnp.minimum(t_top, t_bottom), jnp.maximum(t_top, t_bottom)
    a = jnp.sum(dirs[:, :2] ** 2, axis=-1)
    b = dirs[:, :2] @ origin[:2]
    c = origin[:2] @ origin[:2] - radius**2
    disc = b * b - a * c
    root = jnp.sqrt(jnp.maximum(disc, 0.0))
    safe_a = jnp.maximum(a, 1e-12)
    vertical = a < 1e-12
    cyl_in = jnp.where(vertical, jnp.where(c <= 0.0, -jnp.inf, jnp.inf), (-b - root) / safe_a)
    cyl_out = jnp.where(vertical, jnp.where(c <= 0.0, jnp.inf, -jnp.inf), (-b + root) / safe_a)
    cyl_in = jnp.where(disc < 0.0, jnp.inf, cyl_in)
    t_enter = jnp.maximum(slab_in, cyl_in)
    hit = (t_enter <= jnp.minimum(slab_out, cyl_out)) & (t_enter > 0.0)
    side = origin[:2] + cyl_in[:, None] * dirs[:, :2]
    radial = jnp.concatenate([side / radius, jnp.zeros_like(side[:, :1])], axis=-1)
    cap = jnp.stack([jnp.zeros_like(dz), jnp.zeros_like(dz), -jnp.sign(dz)], axis=-1)
    normal = jnp.where((slab_in >= cyl_in)[:, None], cap, radial)
    return jnp.where(hit, t_enter, MISS), normal


def cast_solids(geometry: RenderGeometry, scene: RenderScene, origin: jax.Array, dirs: jax.Array) -> Hits:
    """The nearest solid (pad or vessel part) along each unit ray dirs (P, 3) from one origin (3,)."""
    planes, materials = geometry.polytopes()
    hull_o = scene.hull_rot.T @ (origin - scene.hull_pos)
    t_hull, face = _polytopes(jnp.asarray(planes), hull_o, dirs @ scene.hull_rot)
    best = jnp.argmin(t_hull, axis=-1)
    t_vessel = jnp.min(t_hull, axis=-1)
    plane = best * planes.shape[1] + jnp.take_along_axis(face, best[:, None], axis=-1)[:, 0]
    n_vessel = jnp.asarray(planes[..., :3].reshape(-1, 3))[plane] @ scene.hull_rot.T
    m_vessel = jnp.where(t_vessel < MISS, jnp.asarray(materials)[best], SKY)

    pad_o = scene.pad_rot.T @ (origin - scene.pad_pos)
    pad_d = dirs @ scene.pad_rot
    t_pad, n_pad = _cylinder(geometry.pad_radius, geometry.pad_thickness, pad_o, pad_d)
    on_pad = t_pad < t_vessel
    return Hits(
        t=jnp.where(on_pad, t_pad, t_vessel),
        material=jnp.where(on_pad, PAD, m_vessel).astype(jnp.int32),
        normal=jnp.where(on_pad[:, None], n_pad @ scene.pad_rot.T, n_vessel),
        pad_xy=pad_o[:2] + t_pad[:, None] * pad_d[:, :2],
    )


__all__ = ["DECK", "HULL", "MISS", "PAD", "SEA", "SKY", "Hits", "RenderGeometry", "RenderScene", "cast_solids", "make_scene"]
