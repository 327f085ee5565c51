"""Hull mesh and mesh hydrostatics: closed mesh, exact pressure integration, clipping, and a hull floating in MJX."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from nest_mjx.vessel import hull
from nest_mjx.vessel import hydrostatics as hs
from waves.spectra import eckv_peak_wavenumber

RHO, G = hs.RHO_WATER, hs.GRAVITY
wrench = jax.jit(hs.hydrostatic_wrench)


def quat_axis_angle(axis, angle: float) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) of a rotation by `angle` about `axis`."""
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis]).astype(np.float32)


def flat_wrench(vertices, faces, pos, quat, level: float = 0.0):
    """Hydrostatic wrench about `pos` in flat water with the surface at z = level."""
    tri = hs.mesh_world(vertices, faces, jnp.asarray(pos, jnp.float32), jnp.asarray(quat))
    return wrench(tri, level - tri[..., 2], jnp.asarray(pos, jnp.float32))


def box_mesh(lx: float, ly: float, lz: float) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box centred at the origin, 12 outward-wound triangles."""
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float32)
    v *= 0.5 * np.array([lx, ly, lz], np.float32)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], np.int32)
    return v, f


def volume_centroid(vertices, faces) -> np.ndarray:
    """Centroid of the enclosed volume (signed tetrahedra from the origin), float64."""
    t = np.asarray(vertices, np.float64)[faces]
    vol = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])) / 6.0
    return (vol[:, None] * t.sum(1) / 4.0).sum(0) / vol.sum()


@pytest.fixture(scope="module")
def vessel():
    params = hull.HullParams()
    v, f = hull.hull_mesh(params)
    return params, v, f, hull.hydrostatic_properties(params, v, f)


# --- the mesh ------------------------------------------------------------------------


def test_hull_mesh_is_closed_outward_and_converges(vessel):
    params, v, f, _ = vessel
    assert v.dtype == np.float32 and f.dtype == np.int32
    assert 200 <= len(f) <= 600
    directed = {(int(a), int(b)) for tri in f for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0]))}
    assert len(directed) == 3 * len(f), "a directed edge repeats: inconsistent winding"
    assert all((b, a) in directed for a, b in directed), "an edge has only one face: not closed"
    n_edges = len(directed) // 2
    assert len(v) - n_edges + len(f) == 4, "Euler characteristic of two closed demihulls"
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    assert area.min() > 1e-7
    # Divergence theorem: positive (outward) and converging on the smooth loft, O(1/n^2).
    exact = hull.smooth_volume(params)
    err1 = abs(hull.mesh_volume(v, f) / exact - 1)
    err4 = abs(hull.mesh_volume(*hull.hull_mesh(params, refine=4)) / exact - 1)
    assert hull.mesh_volume(v, f) > 0 and err1 < 0.015 and err4 < err1 / 8
    # Principal dimensions as specified.
    ext = v.max(0) - v.min(0)
    np.testing.assert_allclose(ext, [params.length, params.beam_overall, params.depth], rtol=1e-4)
    np.testing.assert_allclose(v[:, 2].min(), -params.kg, atol=1e-6)


def test_hull_floats_level_at_archimedes_draft(vessel):
    params, v, f, props = vessel
    np.testing.assert_allclose(props.volume * RHO, params.mass, rtol=1e-6)
    np.testing.assert_allclose(props.centre_of_buoyancy[:2], 0.0, atol=1e-6)  # CoM over CoB
    force, torque = flat_wrench(v, f, [0.0, 0.0, -props.waterline_z], [1, 0, 0, 0])
    weight = params.mass * G
    assert abs(force[2] - weight) < 1e-4 * weight
    assert np.abs(force[:2]).max() < 1e-4 * weight
    stiffness = weight * props.gm_t  # N m/rad, ~63 kN m/rad
    assert np.abs(torque).max() < 1e-6 * stiffness  # a level trim error under 1e-6 rad


def test_hull_righting_moments_match_metacentric_heights(vessel):
    params, v, f, props = vessel
    pos = [0.0, 0.0, -props.waterline_z]
    phi = np.radians(1.0)
    _, t_roll = flat_wrench(v, f, pos, quat_axis_angle([1, 0, 0], phi))
    _, t_pitch = flat_wrench(v, f, pos, quat_axis_angle([0, 1, 0], phi))
    weight = params.mass * G
    np.testing.assert_allclose(-t_roll[0], weight * props.gm_t * np.sin(phi), rtol=2e-3)
    np.testing.assert_allclose(-t_pitch[1], weight * props.gm_l * np.sin(phi), rtol=1e-2)


def test_refinement_changes_draft_and_gm_by_under_two_percent(vessel):
    params, _, _, p1 = vessel
    p2, p4 = (hull.hydrostatic_properties(params, *hull.hull_mesh(params, r)) for r in (2, 4))
    for name in ("draft", "gm_t", "gm_l", "waterplane_area"):
        a, b, c = getattr(p1, name), getattr(p2, name), getattr(p4, name)
        assert abs(a / c - 1) < 0.02, name
        assert abs(b - c) < abs(a - c), f"{name} does not converge"


def test_natural_periods_are_below_the_wave_periods(vessel):
    params, _, _, props = vessel
    t = hull.natural_periods(params, props)
    np.testing.assert_allclose(t.heave, 2 * np.pi * np.sqrt(params.mass / (RHO * G * props.waterplane_area)))
    np.testing.assert_allclose(t.roll, 2 * np.pi * params.radius_roll / np.sqrt(G * props.gm_t))
    # The 5 m catamaran's ~1 s periods sit below even the calm sea's 1.5 s peak period:
    # it follows the waves long enough to tilt it instead of resonating with them.
    calm_peak_period = 2 * np.pi / np.sqrt(G * float(eckv_peak_wavenumber(2.0)))
    assert max(t.heave, t.roll, t.pitch) < 0.75 * calm_peak_period and min(t.heave, t.roll, t.pitch) > 0.5


# --- exact integration ---------------------------------------------------------------


@pytest.mark.parametrize("level", [0.3, 3.0, 30.0])
def test_submerged_closed_mesh_gets_exact_archimedes_at_any_depth(vessel, level):
    _, v, f, _ = vessel
    quat = quat_axis_angle([0.3, -0.5, 0.8], 0.7)
    pos = np.array([1.0, -2.0, -3.0], np.float32)  # the 5 m hull's far corner is < 3 m from its CoM
    tri = hs.mesh_world(v, f, jnp.asarray(pos), jnp.asarray(quat))
    world_v = v.astype(np.float64) @ np.asarray(hs.quat_to_mat(jnp.asarray(quat)), np.float64).T + pos
    assert np.asarray(tri[..., 2]).max() < level  # fully submerged
    volume, centroid = hull.mesh_volume(world_v, f), volume_centroid(world_v, f)
    force, torque = wrench(tri, level - tri[..., 2], jnp.asarray(centroid, jnp.float32))
    buoyancy = RHO * G * volume
    rtol = 2e-5 * (1 + level)  # float32: the net force is a difference of O(rho g level) pressures
    np.testing.assert_allclose(force, [0, 0, buoyancy], atol=rtol * buoyancy)
    # Torque about the centroid vanishes, so the centre of pressure is the centroid of volume.
    assert np.abs(torque).max() < rtol * buoyancy * 0.1


def test_half_submerged_box_matches_wall_sided_formulas():
    lx, ly, lz = 2.0, 1.0, 0.5
    v, f = box_mesh(lx, ly, lz)
    draft, kg = lz / 2, lz / 2  # CoM at the box centre, water at the centre plane
    vol = lx * ly * draft
    force, torque = flat_wrench(v, f, [0, 0, 0], [1, 0, 0, 0])
    np.testing.assert_allclose(force, [0, 0, RHO * G * vol], atol=1e-5 * RHO * G * vol)
    np.testing.assert_allclose(torque, 0.0, atol=1e-3)
    bm, kb = ly**2 / (12 * draft), draft / 2
    gm = kb + bm - kg
    for phi_deg in (2.0, 6.0):
        phi = np.radians(phi_deg)
        force, torque = flat_wrench(v, f, [0, 0, 0], quat_axis_angle([1, 0, 0], phi))
        # Heeling about the waterline keeps a wall-sided volume; GZ = (GM + BM tan^2/2) sin phi exactly.
        gz = (gm + 0.5 * bm * np.tan(phi) ** 2) * np.sin(phi)
        np.testing.assert_allclose(force[2], RHO * G * vol, rtol=1e-5)
        np.testing.assert_allclose(-torque[0], RHO * G * vol * gz, rtol=1e-4)
        if phi_deg == 2.0:  # and the small-angle metacentric moment within a few %
            np.testing.assert_allclose(-torque[0], RHO * G * vol * gm * np.sin(phi), rtol=0.01)


def brute_force(tri: np.ndarray, depth: np.ndarray, origin: np.ndarray, n: int = 400):
    """Force and torque of p = rho g max(d, 0) on one triangle by centroid-rule sampling of n^2 cells."""
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    keep = i + j < n
    up = np.stack([i[keep] + 1 / 3, j[keep] + 1 / 3], -1) / n  # centroids of the "up" cells
    keep = i + j < n - 1
    down = np.stack([i[keep] + 2 / 3, j[keep] + 2 / 3], -1) / n  # and of the "down" cells
    uv = np.concatenate([up, down])
    bary = np.stack([1 - uv.sum(1), uv[:, 0], uv[:, 1]], -1)
    x, d = bary @ tri, np.maximum(bary @ depth, 0.0)
    s = 0.5 * np.cross(tri[1] - tri[0], tri[2] - tri[0])
    da = 1.0 / n**2  # each cell is 1/n^2 of the triangle
    force = -RHO * G * d.sum() * da * s
    torque = np.cross((x - origin) * d[:, None], -RHO * G * s).sum(0) * da
    return force, torque


def test_clipped_triangle_matches_brute_force_integration():
    rng = np.random.default_rng(0)
    cases = [[0.4, -0.3, -0.2], [0.4, 0.3, -0.2], [-0.1, 0.5, 0.2], [0.2, 0.1, 0.3], [-0.1, -0.2, -0.3]]
    tris = rng.normal(size=(len(cases), 3, 3))
    depths = np.array(cases) + 0.1 * rng.normal(size=(len(cases), 3)) * (np.abs(cases) > 0.15)
    origin = np.array([0.3, -0.2, 0.1])
    for tri, depth in zip(tris, depths):
        f_ref, t_ref = brute_force(tri, depth, origin)
        f, t = wrench(jnp.asarray(tri[None], jnp.float32), jnp.asarray(depth[None], jnp.float32),
                      jnp.asarray(origin, jnp.float32))
        scale = max(np.linalg.norm(f_ref), 1e-3)
        np.testing.assert_allclose(f, f_ref, atol=1e-4 * scale)
        np.testing.assert_allclose(t, t_ref, atol=1e-4 * scale * np.abs(tri - origin).max())


def test_clip_keeps_winding_and_area():
    tri = jnp.asarray([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]] * 4, jnp.float32)
    depth = jnp.asarray([[1.0, -1, -1], [1, 1, -1], [-1, 1, 1], [1, 1, 1]], jnp.float32)
    sub, sub_d = jax.jit(hs.clip_triangles)(tri, depth)
    s = np.asarray(hs.area_vectors(sub)).sum(1)
    # wet area of a linear depth field on the unit right triangle: 1/8, 1/2 - 1/8, 1/2 - 1/8, 1/2
    np.testing.assert_allclose(s[:, 2], [1 / 8, 3 / 8, 3 / 8, 1 / 2], rtol=1e-6)
    np.testing.assert_allclose(s[:, :2], 0.0, atol=1e-7)
    assert float(sub_d.min()) >= 0.0


# --- jax transformations -------------------------------------------------------------


def test_jit_vmap_matches_per_pose_and_grad_is_finite(vessel):
    params, v, f, props = vessel
    faces = np.asarray(f)

    def wrench6(pose: jax.Array, swell: jax.Array) -> jax.Array:
        """(force, torque) of the hull at pose = (x, y, z, rotation vector) under a swell of amplitude `swell`."""
        angle = jnp.sqrt(jnp.sum(pose[3:] ** 2) + 1e-12)
        quat = jnp.concatenate([jnp.cos(angle / 2)[None], jnp.sin(angle / 2) * pose[3:] / angle])
        tri = hs.mesh_world(v, faces, pose[:3], quat)
        surface = swell * jnp.sin(0.8 * tri[..., 0] + 0.3 * tri[..., 1])
        return jnp.concatenate(hs.hydrostatic_wrench(tri, surface - tri[..., 2], pose[:3]))

    rng = np.random.default_rng(1)
    poses = np.zeros((6, 6), np.float32)
    poses[:, :2] = rng.uniform(-3, 3, (6, 2))
    poses[:, 2] = -props.waterline_z + rng.uniform(-0.04, 0.04, 6)
    poses[:, 3:] = rng.uniform(-0.1, 0.1, (6, 3))
    swell = jnp.float32(0.05)
    batched = jax.jit(jax.vmap(wrench6, in_axes=(0, None)))(jnp.asarray(poses), swell)
    single = jax.jit(wrench6)
    for k in range(len(poses)):
        np.testing.assert_allclose(batched[k], single(jnp.asarray(poses[k]), swell), rtol=1e-5, atol=1e-3)

    # Gradients: finite in waves, and in flat water at rest they are the hydrostatic stiffnesses.
    jac = jax.jit(jax.jacfwd(wrench6))
    assert np.isfinite(np.asarray(jac(jnp.asarray(poses[0]), swell))).all()
    rest = jnp.asarray([0.0, 0.0, -props.waterline_z, 1e-4, 0.0, 0.0])
    k = np.asarray(jac(rest, jnp.float32(0.0)))
    assert np.isfinite(k).all()
    np.testing.assert_allclose(-k[2, 2], RHO * G * props.waterplane_area, rtol=1e-3)
    np.testing.assert_allclose(-k[3, 3], params.mass * G * props.gm_t, rtol=1e-3)


# --- damping and wind ----------------------------------------------------------------


def test_damping_dissipates_and_vanishes_out_of_the_water():
    rng = np.random.default_rng(2)
    quat = jnp.asarray(quat_axis_angle([0.2, 0.1, 1.0], 0.8))
    damp = jax.jit(hs.damping_wrench)
    for _ in range(5):
        v, w = (jnp.asarray(rng.normal(size=3), jnp.float32) for _ in range(2))
        f, t = damp(v, w, quat, 1.0)
        assert float(f @ v + t @ w) < 0.0
        f0, t0 = damp(v, w, quat, 0.0)
        assert float(jnp.abs(f0).max() + jnp.abs(t0).max()) == 0.0
    p = hs.DampingParams()
    f, _ = damp(jnp.asarray([0.0, 0.0, 0.3]), jnp.zeros(3), jnp.asarray([1.0, 0, 0, 0]), 1.0)
    np.testing.assert_allclose(f[2], -(p.linear[2] + p.quadratic[2] * 0.3) * 0.3, rtol=1e-6)


def test_wind_drag_follows_the_apparent_wind():
    p = hs.WindParams()
    upright = jnp.asarray([1.0, 0, 0, 0])
    f, t = hs.wind_wrench(jnp.asarray([-8.0, 0.0]), jnp.zeros(3), upright)  # head wind
    u = p.height_factor * 8.0
    np.testing.assert_allclose(f, [-0.5 * p.rho_air * p.cd * p.area_frontal * u * u, 0, 0], rtol=1e-5, atol=1e-6)
    assert float(t[1]) < 0  # drag above the CoM pitches the bow up (negative pitch about y)
    f, _ = hs.wind_wrench(jnp.asarray([0.0, 5.0]), jnp.asarray([0.0, 5.0 * p.height_factor, 0.0]), upright)
    np.testing.assert_allclose(f, 0.0, atol=1e-5)  # drifting with the wind: no apparent wind
    yawed = jnp.asarray(quat_axis_angle([0, 0, 1], np.pi / 2))  # beam wind from the side
    f, _ = hs.wind_wrench(jnp.asarray([-8.0, 0.0]), jnp.zeros(3), yawed)
    np.testing.assert_allclose(f[0], -0.5 * p.rho_air * p.cd * p.area_lateral * u * u, rtol=1e-5)


# --- floating in MuJoCo-MJX ----------------------------------------------------------

DT, SAMPLE_EVERY, SECONDS = 0.005, 2, 30.0


def floating_body_xml(params: hull.HullParams) -> str:
    ixx, iyy, izz = params.inertia
    return f"""
<mujoco>
  <option timestep="{DT}" gravity="0 0 {-G}" integrator="Euler"><flag contact="disable"/></option>
  <worldbody>
    <body name="hull"><freejoint/>
      <inertial pos="0 0 0" mass="{params.mass}" diaginertia="{ixx} {iyy} {izz}"/>
    </body>
  </worldbody>
</mujoco>"""


def roll_pitch(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    return roll, pitch


@pytest.fixture(scope="module")
def floating(vessel):
    """Five free-floating runs in flat water (z = 0): one compile, one vmapped scan, 30 s at 200 Hz.

    0: dropped 5 cm above equilibrium, damped; 1: at rest at equilibrium, undamped;
    2: heeled 5 deg, undamped; 3: heeled 10 deg and pitched 3 deg, damped;
    4: as 2, but the wrench is held for 4 physics steps (a 50 Hz force update), the
       lag the energy test must catch. Runs 0-3 recompute it before every mjx.step.
    """
    params, v, f, props = vessel
    model = mjx.put_model(mujoco.MjModel.from_xml_string(floating_body_xml(params)), impl="jax")
    inertia = jnp.asarray(params.inertia, jnp.float32)
    faces = np.asarray(f)
    z_eq = -props.waterline_z

    def loads(d):
        pos, quat = d.qpos[:3], d.qpos[3:7]
        tri = hs.mesh_world(v, faces, pos, quat)
        depth = -tri[..., 2]
        force, torque = hs.hydrostatic_wrench(tri, depth, pos)
        return tri, depth, force, torque

    def energy(d):
        """Kinetic + gravitational + hydrostatic potential, U_b = -rho g int_sub z dV."""
        tri, depth, _, _ = loads(d)
        sub, sub_d = hs.clip_triangles(tri, depth)
        s_z = hs.area_vectors(sub)[..., 2]
        int_z_dv = jnp.sum(s_z * (sub_d.sum(-1) ** 2 + jnp.sum(sub_d**2, -1)) / 24.0)  # z = -d
        kinetic = 0.5 * params.mass * jnp.sum(d.qvel[:3] ** 2) + 0.5 * jnp.sum(inertia * d.qvel[3:] ** 2)
        return kinetic + params.mass * G * d.qpos[2] - RHO * G * int_z_dv

    def physics_step(step, d, damping, hold):
        _, _, force, torque = loads(d)
        quat = d.qpos[3:7]
        ang_world = hs.quat_to_mat(quat) @ d.qvel[3:]
        f_d, t_d = hs.damping_wrench(d.qvel[:3], ang_world, quat, force[2] / (params.mass * G))
        fresh = jnp.concatenate([force + damping * f_d, torque + damping * t_d])
        wrench6 = jnp.where(step % hold == 0, fresh, d.xfrc_applied[1])
        return mjx.step(model, d.replace(xfrc_applied=d.xfrc_applied.at[1].set(wrench6)))

    def run(qpos0, damping, hold):
        d0 = mjx.make_data(model).replace(qpos=qpos0)

        def sample(d, k):
            d = jax.lax.fori_loop(
                0, SAMPLE_EVERY, lambda j, d: physics_step(k * SAMPLE_EVERY + j, d, damping, hold), d
            )
            return d, (d.qpos, energy(d))

        _, (qpos, e) = jax.lax.scan(sample, d0, jnp.arange(int(SECONDS / DT / SAMPLE_EVERY)))
        return qpos, e, energy(d0)

    def qpos(z, quat):
        return np.concatenate([[0.0, 0.0, z], quat]).astype(np.float32)

    heel5 = qpos(z_eq, quat_axis_angle([1, 0, 0], np.radians(5.0)))
    q0 = np.stack([
        qpos(z_eq + 0.05, [1, 0, 0, 0]),
        qpos(z_eq, [1, 0, 0, 0]),
        heel5,
        qpos(z_eq, quat_axis_angle([np.radians(10.0), np.radians(3.0), 0], np.radians(10.44))),
        heel5,
    ])
    damping = jnp.asarray([1.0, 0.0, 0.0, 1.0, 0.0])
    hold = jnp.asarray([1, 1, 1, 1, 4])
    qpos_t, e_t, e_0 = jax.jit(jax.vmap(run))(jnp.asarray(q0), damping, hold)
    t = DT * SAMPLE_EVERY * np.arange(1, qpos_t.shape[1] + 1)
    return t, np.asarray(qpos_t), np.asarray(e_t), np.asarray(e_0), props


def test_dropped_hull_settles_at_archimedes_draft(floating):
    t, qpos, _, _, props = floating
    late = (t > 9.0) & (t <= 10.0)
    z_eq = -props.waterline_z
    assert np.abs(qpos[0, late, 2] - z_eq).max() < 0.02 * props.draft
    assert qpos[0, :, 2].min() < z_eq - 0.01  # it really fell through and bounced back


def test_hull_at_equilibrium_stays_put(floating):
    t, qpos, _, _, props = floating
    first = t <= 10.0
    drift = np.linalg.norm(qpos[1, first, :3] - [0, 0, -props.waterline_z], axis=-1)
    assert drift.max() < 0.01
    roll, pitch = roll_pitch(qpos[1, first, 3:])
    assert np.degrees(np.abs(roll).max()) < 0.05 and np.degrees(np.abs(pitch).max()) < 0.05


def test_undamped_roll_conserves_energy_at_natural_period(floating, vessel):
    """Semi-implicit Euler with the wrench of the current state: the energy oscillates
    (+-3 % at w dt = 0.055, the symplectic scheme's signature) but does not drift."""
    t, qpos, e, e0, props = floating
    params = vessel[0]
    excitation = e[2] - e0[1]  # energy above the resting state
    start, end = t <= 3.0, t > SECONDS - 3.0
    assert excitation[end].max() < 1.01 * excitation[start].max()
    assert excitation[end].min() > 0.95 * excitation[start].min()
    # The same test fails for a wrench held over 4 steps: the lag pumps energy in.
    lagged = e[4] - e0[1]
    assert lagged[(t > 1.0) & (t <= 4.0)].max() > 2.0 * excitation[start].max()
    roll, _ = roll_pitch(qpos[2, :, 3:])
    assert np.abs(roll[end]).max() < 1.01 * np.abs(roll[start]).max()
    assert np.abs(roll[end]).max() > 0.97 * np.radians(5.0)  # not numerically damped either
    ups = np.nonzero((roll[:-1] < 0) & (roll[1:] >= 0))[0]
    crossings = t[ups] + (t[ups + 1] - t[ups]) * roll[ups] / (roll[ups] - roll[ups + 1])
    period = np.diff(crossings).mean()
    np.testing.assert_allclose(period, hull.natural_periods(params, props).roll, rtol=0.02)


def test_heeled_hull_is_righted_with_damping(floating):
    t, qpos, _, _, _ = floating
    roll, pitch = roll_pitch(qpos[3, :, 3:])
    assert np.degrees(np.abs(roll[0])) > 9.0
    late = (t > 9.0) & (t <= 10.0)
    assert np.degrees(np.abs(roll[late]).max()) < 0.05 and np.degrees(np.abs(pitch[late]).max()) < 0.05


def test_the_gpu_and_cpu_forms_of_the_wrench_agree() -> None:
    """`wrench_by_corners` (what a GPU runs) and `wrench_by_clipping` (what a CPU runs, so every other test here
    checks it) on random triangles with 0-3 wet vertices, exact zeros among the depths: the same force and torque
    within float rounding, and a finite gradient through the corner form."""
    rng = np.random.default_rng(11)
    tri = jnp.asarray(rng.normal(size=(600, 3, 3)), jnp.float32)
    depth = jnp.asarray(rng.normal(size=(600, 3)), jnp.float32).at[::5, 1].set(0.0).at[::9, 2].set(0.0)
    wet = np.asarray(depth > 0).sum(1)
    assert all(np.any(wet == k) for k in range(4))
    com = jnp.asarray([0.1, -0.2, 0.05])
    for corners, clipped in zip(jax.jit(hs.wrench_by_corners)(tri, depth, com), jax.jit(hs.wrench_by_clipping)(tri, depth, com)):
        scale = float(jnp.abs(clipped).max())
        assert scale > 1e3 and float(jnp.abs(corners - clipped).max()) <= 1e-5 * scale
    grad = jax.grad(lambda d: jnp.sum(jnp.concatenate(hs.wrench_by_corners(tri, d, com))))(depth)
    assert np.all(np.isfinite(np.asarray(grad)))
