"""Mesh hydrostatics, hull damping and windage as pure jax.numpy wrenches for `xfrc_applied`.

Every function here has fixed shapes and is jit/vmap/grad-safe, so the same code runs
once per physics substep for thousands of sea states at once.

Model (what is in):
  * Pressure p = rho g depth on every hull triangle, where `depth` is the pressure head
    at the vertex: the wave's head there minus the vertex height (the caller samples
    it; `HullForces.wrench` (nest_mjx.sim.hull_forces) takes the surface height at the waterline, decaying
    toward each mode's exp(-k T) at the keel depth T, the Smith effect). Each triangle
    is clipped against the waterline (depth = 0, linear along the edges) into at most
    two sub-triangles, and the pressure, linear over each sub-triangle, is integrated
    *exactly* (force and first moment). In flat water this is exact Archimedes
    buoyancy and its metacentric righting moment for the polyhedral hull; in waves it
    is the Froude-Krylov force of the undisturbed incident wave.
  * Linear + quadratic damping of the body's motion relative to the water, in the body
    frame, scaled by how wet the hull is. It stands in for viscous drag and for the
    radiation damping that is not modelled (see `DampingParams`).
  * Quadratic wind drag on the above-water structure (`WindParams`).

Integration with MuJoCo: recompute the wrench from the current state before EVERY
physics step and use the semi-implicit `Euler` (or `implicitfast`) integrator. Measured
on the earlier 2 m hull free-rolling 5 deg without damping (tests/test_hull_hydrostatics.py): the
roll amplitude stays at 5.00 deg over 30 s (the energy oscillates +-3 %, the
symplectic scheme's signature, with no drift); holding the wrench over
4 steps (a 50 Hz update) capsizes the hull within 30 s (18.7 deg after 3 s); `RK4`
holds `xfrc_applied` over its four stages and is unstable the same way (28 deg
after 12 s).

Left out, deliberately (all matter more for big ships than for a 5 m catamaran whose
natural periods, ~1 s, are below the presets' peak periods, 1.51-3.86 s
(`python bench/sea_facts.py`), but they are real):
  * added mass (the hull accelerates water too; heave/roll/pitch periods here are those
    of the dry mass, so they come out shorter than a tank test would give: by 29 % in
    heave and 32 % in roll against a Lewis-form strip estimate, docs/hull_reference.md),
  * radiation damping (waves made by the hull's own motion; only lumped into the
    linear damping coefficients),
  * diffraction and all dynamic pressure beyond linear Froude-Krylov (the hull does
    not disturb the waves; no Bernoulli term from orbital velocities, no slamming, no
    planing lift).
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp

from nest_mjx.rotations import quat_to_mat
from waves import GRAVITY

RHO_WATER = 1025.0  # sea water, kg/m^3
RHO_AIR = 1.225  # kg/m^3


def mesh_world(vertices: jax.Array, faces, pos: jax.Array, quat: jax.Array) -> jax.Array:
    """World-frame triangles (T,3,3) of a body-frame mesh at pose (pos, MuJoCo quat w,x,y,z).

    `faces` should be a static (numpy) index array so the gather has a fixed shape.
    """
    tri_body = jnp.asarray(vertices)[faces]
    return tri_body @ quat_to_mat(quat).T + pos


def clip_triangles(tri: jax.Array, depth: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Submerged part of each triangle as two sub-triangles with the same winding.

    tri (T,3,3), depth (T,3) -> sub (T,2,3,3), sub_depth (T,2,3). A vertex is wet when
    depth > 0; the waterline crosses an edge where the linearly interpolated depth is 0.
    With k wet vertices: k=0 gives two degenerate (zero-area) triangles, k=1 one
    triangle, k=2 the wet quadrilateral split in two, k=3 the whole triangle. The
    vertex order is first rotated cyclically (which keeps the outward normal) so that
    the wet vertex (k=1) or the vertex after the dry one (k=2) comes first.
    """
    wet = depth > 0.0
    n_wet = wet.sum(-1)
    first_wet = jnp.argmax(wet, axis=-1)
    first_dry = jnp.argmax(~wet, axis=-1)
    shift = jnp.where(n_wet == 1, first_wet, jnp.where(n_wet == 2, (first_dry + 1) % 3, 0))
    order = (shift[:, None] + jnp.arange(3)) % 3
    v = jnp.take_along_axis(tri, order[..., None], axis=1)
    d = jnp.take_along_axis(depth, order, axis=1)
    a, b, c = v[:, 0], v[:, 1], v[:, 2]
    da, db, dc = d[:, 0], d[:, 1], d[:, 2]

    def cut(p, q, dp, dq):
        # Waterline point on edge p->q (p wet, q dry in the branches that use it). The
        # guarded denominator keeps unused branches finite, so gradients stay NaN-free;
        # when den <= 1e-12 the wet depth is below 1e-12 m and the error is negligible.
        den = dp - dq
        t = jnp.clip(dp / jnp.where(den > 1e-12, den, 1.0), 0.0, 1.0)
        return p + t[:, None] * (q - p)

    zero = jnp.zeros_like(da)
    degenerate = (jnp.stack([a, a, a], 1), jnp.stack([zero, zero, zero], 1))
    one_wet = (jnp.stack([a, cut(a, b, da, db), cut(a, c, da, dc)], 1), jnp.stack([da, zero, zero], 1))
    p_bc, p_ca = cut(b, c, db, dc), cut(a, c, da, dc)
    two_wet_1 = (jnp.stack([a, b, p_bc], 1), jnp.stack([da, db, zero], 1))
    two_wet_2 = (jnp.stack([a, p_bc, p_ca], 1), jnp.stack([da, zero, zero], 1))
    all_wet = (v, d)

    def pick(*cases):
        k = n_wet
        out_v = jnp.select([k[:, None, None] == i for i in range(4)], [cv for cv, _ in cases])
        out_d = jnp.select([k[:, None] == i for i in range(4)], [cd for _, cd in cases])
        return out_v, out_d

    s1v, s1d = pick(degenerate, one_wet, two_wet_1, all_wet)
    s2v, s2d = pick(degenerate, degenerate, two_wet_2, degenerate)
    return jnp.stack([s1v, s2v], 1), jnp.stack([s1d, s2d], 1)


def area_vectors(tri: jax.Array) -> jax.Array:
    """Area times outward unit normal, (...,3), of triangles (...,3,3) wound counter-clockwise."""
    return 0.5 * jnp.cross(tri[..., 1, :] - tri[..., 0, :], tri[..., 2, :] - tri[..., 0, :])


def hydrostatic_wrench(
    tri_world: jax.Array,
    depth: jax.Array,
    com_world: jax.Array,
    rho: float = RHO_WATER,
    g: float = GRAVITY,
) -> tuple[jax.Array, jax.Array]:
    """Hydrostatic force (3,) and torque about the centre of mass (3,), world frame.

    tri_world (T,3,3): outward-wound hull triangles; depth (T,3): water-surface height
    above each vertex (positive = submerged), e.g. surface_height(x, y) - z.
    Per region R of a triangle with area vector S_R = A n and depth d linear over it,
    corners x_i (relative to c) at depths d_i:
      force  = -rho g (integral of d dA) n      = -rho g S_R mean(d)
      torque = -rho g (integral of x d dA) x n
             = -rho g (1/12) (sum_i x_i sum_j d_j + sum_i d_i x_i) x S_R,
    both exact, summed over the wet part of every triangle. Two forms compute it:
    `wrench_by_clipping` over the sub-triangles of `clip_triangles`, and
    `wrench_by_corners` as whole triangles plus or minus one corner, whose intermediates
    are all per triangle, so that a GPU's compiler fuses the sum (5 x faster than the
    clipped form on an H200, BENCHMARKS.md). A CPU, which pays for arithmetic more than
    for memory passes, runs the clipped form (about 1.6 x faster there):
    `jax.lax.platform_dependent` picks the form for the platform it compiles for, and
    tests/test_hull_hydrostatics.py holds the two together. The torque is about
    `com_world` because `xfrc_applied` applies its torque about the body's centre of mass.
    """

    def by_corners(tri: jax.Array, d: jax.Array, c: jax.Array) -> tuple[jax.Array, jax.Array]:
        return wrench_by_corners(tri, d, c, rho, g)

    def by_clipping(tri: jax.Array, d: jax.Array, c: jax.Array) -> tuple[jax.Array, jax.Array]:
        return wrench_by_clipping(tri, d, c, rho, g)

    return jax.lax.platform_dependent(tri_world, depth, com_world, cpu=by_clipping, default=by_corners)


def wrench_by_clipping(tri_world: jax.Array, depth: jax.Array, com_world: jax.Array, rho: float = RHO_WATER,
                       g: float = GRAVITY) -> tuple[jax.Array, jax.Array]:
    """`hydrostatic_wrench` integrated over the sub-triangles of `clip_triangles` (the CPU's form)."""
    sub, sub_d = clip_triangles(tri_world, depth)
    x = sub - com_world
    s = area_vectors(x)
    d_sum = sub_d.sum(-1)
    force = -rho * g * jnp.sum(s * (d_sum / 3.0)[..., None], axis=(0, 1))
    moment = (x.sum(-2) * d_sum[..., None] + jnp.sum(sub_d[..., None] * x, axis=-2)) / 12.0
    torque = -rho * g * jnp.sum(jnp.cross(moment, s), axis=(0, 1))
    return force, torque


def wrench_by_corners(tri_world: jax.Array, depth: jax.Array, com_world: jax.Array, rho: float = RHO_WATER,
                      g: float = GRAVITY) -> tuple[jax.Array, jax.Array]:
    """`hydrostatic_wrench` as whole triangles plus or minus one corner (the GPU's form): the wet part is the whole
    triangle (3 wet vertices), the corner at the one wet vertex (1), or the whole triangle minus the corner at the one
    dry vertex (2; the integrals are linear in the region and the dry corner's d is negative). A corner at vertex i,
    cut where d = 0 on its two edges (fractions t_j = d_i / (d_i - d_j)), has area vector t_j t_k S and depths
    (d_i, 0, 0)."""
    x = tri_world - com_world
    s = area_vectors(x)  # (T,3)
    wet = depth > 0.0
    n_wet = wet.sum(-1)
    # The vertex alone on its side of the waterline (1 or 2 wet vertices), as weights (T,3), and its two successors.
    odd = ((wet != jnp.roll(wet, -1, 1)) & (jnp.roll(wet, -1, 1) == jnp.roll(wet, -2, 1))).astype(x.dtype)
    at = lambda values, shift: jnp.sum(odd.reshape(odd.shape + (1,) * (values.ndim - 2)) * jnp.roll(values, -shift, 1), 1)  # noqa: E731
    x_i, x_j, x_k = at(x, 0), at(x, 1), at(x, 2)
    d_i, d_j, d_k = at(depth, 0), at(depth, 1), at(depth, 2)

    def fraction(d_other: jax.Array) -> jax.Array:
        # The guarded denominator keeps unused triangles finite, so gradients stay NaN-free (as `clip_triangles`).
        den = d_i - d_other
        return jnp.clip(d_i / jnp.where(jnp.abs(den) > 1e-12, den, 1.0), 0.0, 1.0)

    t_j, t_k = fraction(d_j), fraction(d_k)
    corner = jnp.where(n_wet == 1, 1.0, -1.0) * t_j * t_k * (n_wet % 3 != 0)  # signed corner area / triangle area
    whole = (n_wet >= 2).astype(x.dtype)
    d_sum = depth.sum(-1)
    mean_depth = whole * d_sum / 3.0 + corner * d_i / 3.0  # (integral of d dA) / A over the wet part
    c_j, c_k = x_i + t_j[:, None] * (x_j - x_i), x_i + t_k[:, None] * (x_k - x_i)
    moment = (whole[:, None] * (x.sum(-2) * d_sum[:, None] + jnp.sum(depth[..., None] * x, axis=-2))
              + corner[:, None] * d_i[:, None] * (2.0 * x_i + c_j + c_k)) / 12.0  # (integral of x d dA) / A
    force = -rho * g * jnp.sum(s * mean_depth[:, None], axis=0)
    torque = -rho * g * jnp.sum(jnp.cross(moment, s), axis=0)
    return force, torque


@dataclass(frozen=True)
class DampingParams:
    """Body-frame hull damping: F_i = -(lin_i + quad_i |v_i|) v_i for (surge, sway, heave, roll, pitch, yaw).

    Units: N s/m and N s^2/m^2 (translation), N m s/rad and N m s^2/rad^2 (rotation).
    Sized for the default `HullParams` (1170 kg; demihulls 2.3 m apart, waterline
    ~4.75 m x 0.55 m each, A_wp 5.1 m^2, draft 0.30 m, GM_T 5.5 m, GM_L 5.9 m); these are
    the coefficients first sized for the 2 m design, Froude-scaled by 2.5 (linear
    translation x 2.5^2.5, rotation x 2.5^4.5; quadratic translation x 2.5^2, rotation
    x 2.5^5), which keeps every damping ratio:
      * linear heave/roll/pitch stand in for radiation damping, which is not modelled:
        ~20 % of critical in heave (2 m w_n = 2 * 1170 * 6.6 ~ 15500 -> 3000) and
        ~12-14 % in roll and pitch (critical 2 sqrt(m g GM I) ~ 17900 and ~22400 N m s
        -> 2150, 3100). Small hulls radiate strongly near their natural frequency;
        without this the dry-mass model rings for tens of cycles after every wave group;
      * quadratic terms are cross-flow drag 0.5 rho Cd A with Cd ~ 1: heave on the
        waterplane (0.5 * 1025 * 5.1 ~ 2600), sway on the underwater lateral area of
        both hulls (~2.4 m^2 -> 1250), surge on the frontal area with Cd ~ 0.3 plus
        skin friction on ~9 m^2 wetted (~75); roll, pitch and yaw integrate the same
        strip drag along the hull (velocity = rate x lever arm, moment ~ lever^3):
        roll 2 * 1.15^3 * 0.5 rho (A_wp / 2) ~ 3900, pitch ~8300, yaw ~4900;
      * linear surge/sway/yaw are small (laminar skin friction at low speed) so that
        the position-hold controller sees a realistic, lightly damped plant.
    All terms are multiplied by the wet fraction (0 = out of the water, 1 = floating at
    rest), so a hull lifted clear of the water is undamped.
    """

    linear: tuple[float, float, float, float, float, float] = (100.0, 400.0, 3000.0, 2150.0, 3100.0, 620.0)
    quadratic: tuple[float, float, float, float, float, float] = (75.0, 1250.0, 2600.0, 3900.0, 8300.0, 4900.0)
    max_wet_fraction: float = 1.5  # cap: a hull pushed under does not get unbounded damping


def damping_wrench(
    lin_vel: jax.Array,
    ang_vel: jax.Array,
    quat: jax.Array,
    wet_fraction: jax.Array,
    params: DampingParams = DampingParams(),
    water_vel: jax.Array | None = None,
) -> tuple[jax.Array, jax.Array]:
    """Damping force (3,) and torque (3,) in the world frame, for `xfrc_applied`.

    lin_vel, ang_vel: the body's CoM linear and angular velocity in the WORLD frame
    (MuJoCo's free joint stores qvel[3:6] in the body frame: pass R @ qvel[3:6]).
    wet_fraction: submerged volume over the resting one, e.g. buoyancy_z / (m g); it is
    clipped to [0, params.max_wet_fraction], so a dry hull feels no damping.
    water_vel: velocity of the water at the hull (world; currents or wave orbital
    motion), zero if omitted.
    """
    rot = quat_to_mat(quat)
    rel = lin_vel if water_vel is None else lin_vel - water_vel
    v = jnp.concatenate([rot.T @ rel, rot.T @ ang_vel])
    lin = jnp.asarray(params.linear, dtype=v.dtype)
    quad = jnp.asarray(params.quadratic, dtype=v.dtype)
    scale = jnp.clip(wet_fraction, 0.0, params.max_wet_fraction)
    f_body = -scale * (lin + quad * jnp.abs(v)) * v
    return rot @ f_body[:3], rot @ f_body[3:]


@dataclass(frozen=True)
class WindParams:
    """Quadratic wind drag of the above-water structure, F = 0.5 rho_air Cd A |v| v per body axis.

    Areas for the default vessel (freeboard ~0.57 m, Nest ~0.6 m wide x ~0.3 m tall on
    deck, cross-deck edge ~12 cm):
      frontal (body x): two hull bows 2*0.7*0.57 + deck edge 3.0*0.12 + Nest 0.18 +
        mast/electronics 0.3 ~ 1.65 m^2;
      lateral (body y): windward hull side 4.75*0.57, half of the lee hull (shielded),
        deck edge 5.0*0.12, Nest 0.18, mast 0.3 ~ 5.2 m^2.
    Cd = 1.0 (bluff bodies). The centre of effort sits ~0.35 m above the CoM. The wind
    is given at the reference height of the sea state (U10); `height_factor` is the log
    profile U(z)/U10 = ln(z/z0)/ln(10/z0) at the structure's mean height z ~ 1 m over
    open sea (z0 = 2e-4 m): 0.79.
    """

    cd: float = 1.0
    area_frontal: float = 1.65  # m^2, projected on the body y-z plane
    area_lateral: float = 5.2  # m^2, projected on the body x-z plane
    centre_of_effort: tuple[float, float, float] = (0.0, 0.0, 0.35)  # body frame, from the CoM
    height_factor: float = 0.79
    rho_air: float = RHO_AIR


def wind_wrench(
    wind_xy: jax.Array,
    lin_vel: jax.Array,
    quat: jax.Array,
    params: WindParams = WindParams(),
) -> tuple[jax.Array, jax.Array]:
    """Wind force (3,) and torque about the CoM (3,), world frame.

    wind_xy (2,): mean wind velocity at the reference height (U10), world x-y, m/s;
    lin_vel (3,): the body's CoM velocity, world frame. The apparent wind is the
    profile-corrected wind minus the body's horizontal velocity, resolved on the body
    x and y axes (areas as in `WindParams`); its body-z part is ignored.
    """
    rot = quat_to_mat(quat)
    wind = jnp.concatenate([params.height_factor * wind_xy, jnp.zeros(1, wind_xy.dtype)])
    rel = wind - lin_vel * jnp.array([1.0, 1.0, 0.0], lin_vel.dtype)
    v_b = (rot.T @ rel) * jnp.array([1.0, 1.0, 0.0], rel.dtype)
    speed = jnp.sqrt(jnp.sum(v_b**2) + 1e-12)  # smooth at zero wind for grad
    area = jnp.array([params.area_frontal, params.area_lateral, 0.0], v_b.dtype)
    f_world = rot @ (0.5 * params.rho_air * params.cd * area * speed * v_b)
    lever = rot @ jnp.asarray(params.centre_of_effort, f_world.dtype)
    return f_world, jnp.cross(lever, f_world)
