"""The UAV's rendered sensors: determinism, pinhole geometry, the sea intersection, the marker, degradations."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from nest_mjx.rendering import (
    RENDER_SUITES,
    RenderConfig,
    draw_degradation,
    lidar_pixel,
    make_scene,
    no_degradation,
    project,
    render_all,
    render_frame,
    surfaces,
)
from nest_mjx.rendering.camera import lidar_rays
from nest_mjx.rendering.demo import demo_sea, design_scene
from nest_mjx.rendering.geometry import HULL, PAD, SEA, cast_solids
from nest_mjx.rendering.rgb import glint_slope_variance
from nest_mjx.rendering.surface import sun_direction
from nest_mjx.rendering.thermal import to_display
from waves import field_at, sample_surface

CONFIG = RenderConfig(suite=RENDER_SUITES["degraded"])  # nominal noise; the faults come from each test's draw
OFF_CENTRE = (jnp.array([1.0, -0.7, 6.5]), jnp.float32(0.7))  # the pad ~1.2 m off nadir, off both image axes
render_with_truth = jax.jit(render_frame, static_argnums=0)
see = jax.jit(surfaces, static_argnums=0)


def render(*args):
    """`render_all` through the one compiled `render_frame` the tests share."""
    return render_with_truth(*args)[0]


@pytest.fixture(scope="module")
def scene():
    """The vessel at its design draft, turned 0.3 rad, with the pad tilted 5 deg about its x axis."""
    level = design_scene(CONFIG.geometry, yaw=0.3)
    tilt = jnp.asarray(np.array([[1.0, 0.0, 0.0], [0.0, np.cos(0.087), -np.sin(0.087)], [0.0, np.sin(0.087), np.cos(0.087)]]))
    return make_scene(level.hull_pos, level.hull_rot, level.pad_pos, level.pad_rot @ tilt)


@pytest.fixture(scope="module")
def sea():
    return demo_sea(CONFIG.wave_grid, "rough", direction_deg=40.0, seed=2, t=5.0)


@pytest.fixture(scope="module")
def frame(scene, sea):
    return render(CONFIG, scene, sea, *OFF_CENTRE, no_degradation(), jax.random.PRNGKey(0))


@pytest.fixture(scope="module")
def truth(scene, sea):
    return see(CONFIG, scene, sea, *OFF_CENTRE)


def test_renders_are_deterministic_for_a_seed(scene, sea, frame):
    again = render(CONFIG, scene, sea, *OFF_CENTRE, no_degradation(), jax.random.PRNGKey(0))
    other = render(CONFIG, scene, sea, *OFF_CENTRE, no_degradation(), jax.random.PRNGKey(1))
    for a, b in zip(frame, again):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(frame.rgb, other.rgb) and not np.array_equal(frame.lidar, other.lidar)


def _centroid(weight: np.ndarray) -> np.ndarray:
    """(v, u) weighted centroid in continuous image coordinates (pixel centres at i + 0.5)."""
    v, u = np.indices(weight.shape) + 0.5
    return np.array([(weight * v).sum(), (weight * u).sum()]) / weight.sum()


def test_the_pad_centre_projects_where_the_pinhole_geometry_says(scene, sea, frame, truth):
    pos, yaw = OFF_CENTRE
    _, pad_rays = render_with_truth(CONFIG, scene, sea, *OFF_CENTRE, no_degradation(), jax.random.PRNGKey(0))
    np.testing.assert_array_equal(pad_rays, [int(np.sum(s.material == PAD)) for s, _ in truth])
    assert np.all(np.asarray(pad_rays) > 3)
    for spec, (surface, _) in ((CONFIG.rgb, truth[0]), (CONFIG.thermal, truth[1])):
        expected = np.asarray(project(spec, pos, yaw, scene.pad_pos))
        assert 8 < expected.min() and expected.max() < spec.size - 8  # well inside, off the centre
        on_pad = np.asarray(surface.material == PAD).reshape(spec.size, spec.size)
        np.testing.assert_allclose(_centroid(on_pad), expected, atol=1.0)
    green = np.asarray(frame.rgb)
    pad_green = (green[..., 1] > green[..., 0] + 0.15) & (green[..., 1] > green[..., 2] + 0.1)
    np.testing.assert_allclose(_centroid(pad_green), project(CONFIG.rgb, pos, yaw, scene.pad_pos), atol=1.0)
    look = CONFIG.thermal_look
    unheated_max = to_display(look, look.pad_c + look.solar_kelvin + 2.0)
    heat = np.maximum(np.asarray(frame.thermal) - float(unheated_max), 0.0)
    np.testing.assert_allclose(_centroid(heat), project(CONFIG.thermal, pos, yaw, scene.pad_pos), atol=1.0)


def test_the_lidar_return_nearest_the_pad_centre_is_at_its_scan_pixel(scene, frame):
    pos, yaw = OFF_CENTRE
    points = np.asarray(pos) + np.asarray(frame.lidar).reshape(-1, 1) * np.asarray(lidar_rays(CONFIG.lidar, yaw))
    dist = np.where(np.asarray(frame.lidar).ravel() > 0, np.linalg.norm(points - np.asarray(scene.pad_pos), axis=-1), np.inf)
    row, col = divmod(int(np.argmin(dist)), CONFIG.lidar.azimuths)
    expected = np.asarray(lidar_pixel(CONFIG.lidar, pos, yaw, scene.pad_pos))
    assert 2 < expected[0] < CONFIG.lidar.rings - 2
    wrapped = (col - expected[1] + CONFIG.lidar.azimuths / 2) % CONFIG.lidar.azimuths - CONFIG.lidar.azimuths / 2
    assert abs(row - expected[0]) <= 1.0 and abs(wrapped) <= 1.0


def test_lidar_range_to_a_level_pad_below_is_the_geometry(scene, sea):
    level = design_scene(CONFIG.geometry)
    height = 2.5
    pos, yaw = level.pad_pos + jnp.array([0.0, 0.0, height]), jnp.float32(1.1)
    _, _, (surface, _) = see(CONFIG, level, sea, pos, yaw)
    obs = render(CONFIG, level, sea, pos, yaw, no_degradation(), jax.random.PRNGKey(3))
    theta = CONFIG.lidar.off_nadir()
    rings = np.flatnonzero(height * np.tan(theta) < 0.9 * CONFIG.geometry.pad_radius)
    assert len(rings) >= 3
    expected = np.repeat(height / np.cos(theta[rings]), CONFIG.lidar.azimuths).reshape(len(rings), -1)
    t = np.asarray(surface.t).reshape(CONFIG.lidar.rings, -1)[rings]
    np.testing.assert_allclose(t, expected, rtol=1e-5)
    assert np.all(np.asarray(surface.material).reshape(CONFIG.lidar.rings, -1)[rings] == PAD)
    np.testing.assert_allclose(np.asarray(obs.lidar)[rings], expected, atol=5 * 0.02)  # nominal 2 cm noise


def _sim_field(sea):
    """The simulator's own 64 x 64 FFT field of the test sea."""
    return jax.jit(field_at, static_argnums=0)(CONFIG.wave_grid, jax.tree.map(lambda x: x[None], sea.spectrum), sea.t)


def _exact_surface(sea, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Height and slopes at world points from the simulator's FFT nodes, by a full-plane trigonometric sum (float64)."""
    grid = CONFIG.wave_grid
    nodes = np.asarray(_sim_field(sea).channels[0, 0], np.float64)
    n, tile = grid.n, float(sea.spectrum.tile)
    coeff = np.fft.fft2(nodes) / n**2  # [my, mx], full plane
    m = np.fft.fftfreq(n, 1.0 / n)
    phase_x = np.exp(2j * np.pi * np.outer(xy[:, 0], m) / tile)  # (P, N) over mx
    phase_y = np.exp(2j * np.pi * np.outer(xy[:, 1], m) / tile)
    k = 2.0 * np.pi * m / tile
    height = np.einsum("py,yx,px->p", phase_y, coeff, phase_x).real
    slope_x = np.einsum("py,yx,px->p", phase_y, coeff * 1j * k[None, :], phase_x).real
    slope_y = np.einsum("py,yx,px->p", phase_y, coeff * 1j * k[:, None], phase_x).real
    return height, np.stack([slope_x, slope_y], axis=-1)


def test_rays_meet_the_sea_on_the_mode_sum_surface_with_its_slopes(sea, truth):
    pos, _ = OFF_CENTRE
    surface, dirs = truth[0]
    on_sea = np.asarray(surface.material == SEA)
    hit = np.asarray(pos) + np.asarray(surface.t)[:, None] * np.asarray(dirs)
    hit = hit[on_sea]
    height, slope = _exact_surface(sea, hit[:, :2])
    assert np.std(height) > 0.1  # a rough sea: the test has waves to miss
    assert np.max(np.abs(hit[:, 2] - height)) < 0.005  # measured: 1.4 mm
    normal = np.asarray(surface.normal)[on_sea]
    slope_rendered = -normal[:, :2] / normal[:, 2:]
    error = np.sqrt(np.mean((slope_rendered - slope) ** 2))
    bilinear = np.asarray(jax.jit(sample_surface)(_sim_field(sea), hit[None])[1][0])
    error_64 = np.sqrt(np.mean((-bilinear[:, :2] / bilinear[:, 2:] - slope) ** 2))
    rms = np.sqrt(np.mean(slope**2))
    assert error < 0.03 * rms and error < 0.1 * error_64, (error, error_64, rms)  # measured: 0.9 % and 31 % of rms


def test_the_heated_marker_is_hotter_than_everything_around_it(scene, sea):
    pos, yaw = scene.pad_pos + jnp.array([0.2, -0.1, 3.0]), jnp.float32(0.4)
    obs = render(CONFIG, scene, sea, pos, yaw, no_degradation(), jax.random.PRNGKey(5))
    _, (surface, _), _ = see(CONFIG, scene, sea, pos, yaw)
    thermal = np.asarray(obs.thermal).ravel()
    xy = np.abs(np.asarray(surface.pad_xy)).max(axis=-1)
    material = np.asarray(surface.material)
    marker = CONFIG.marker
    border = (material == PAD) & (xy > marker.half_side - 1.8 * marker.cell) & (xy < marker.half_side - 1.2 * marker.cell)
    rest_of_pad = (material == PAD) & (xy > marker.half_side + 0.02)
    around = (material == SEA) | (material == HULL)
    assert border.sum() >= 4 and rest_of_pad.sum() >= 4 and around.sum() >= 4
    kelvin = 1.0 / (CONFIG.thermal_look.span_c[1] - CONFIG.thermal_look.span_c[0])
    assert thermal[border].mean() > thermal[rest_of_pad].mean() + 10 * kelvin
    assert thermal[border].min() > thermal[around].max()


def test_a_dropped_modality_is_blank_with_its_mask_bit_off(scene, sea, frame):
    draw = no_degradation()._replace(dropped=jnp.array([False, True, False]))
    obs = render(CONFIG, scene, sea, *OFF_CENTRE, draw, jax.random.PRNGKey(0))
    assert np.all(np.asarray(obs.thermal) == 0.0)
    np.testing.assert_array_equal(obs.mask, [1.0, 0.0, 1.0])
    np.testing.assert_array_equal(obs.rgb, frame.rgb)


def test_fog_and_occlusion_spoil_the_image_where_drawn(scene, sea, frame):
    fog = no_degradation()._replace(contrast=jnp.full(3, 0.3, jnp.float32))
    fogged = render(CONFIG, scene, sea, *OFF_CENTRE, fog, jax.random.PRNGKey(0))
    assert np.std(fogged.rgb) < 0.45 * np.std(frame.rgb)
    assert np.sum(fogged.lidar > 0) < 0.8 * np.sum(frame.lidar > 0)
    blob = no_degradation()._replace(occluder=jnp.tile(jnp.array([0.5, 0.5, 0.2], jnp.float32), (3, 1)))
    occluded = render(CONFIG, scene, sea, *OFF_CENTRE, blob, jax.random.PRNGKey(0))
    assert abs(float(np.mean(occluded.rgb[28:36, 28:36])) - 0.08) < 0.03
    assert np.all(np.asarray(occluded.lidar)[7:9, 30:34] == 0.0)


def test_degradations_are_drawn_at_the_suite_rates():
    suite = RENDER_SUITES["degraded"]
    both = jax.jit(jax.vmap(lambda k: (draw_degradation(suite, k), draw_degradation(RENDER_SUITES["no-lidar"], k))))
    draws, no_lidar = both(jax.random.split(jax.random.PRNGKey(0), 4000))
    assert np.all(no_lidar.dropped[:, 2]) and not np.any(no_lidar.dropped[:, :2])  # unsimulated = always dropped
    np.testing.assert_allclose(np.mean(draws.dropped, axis=0), suite.rgb.p_dropped, atol=0.02)
    np.testing.assert_allclose(np.mean(draws.contrast < 1.0, axis=0), suite.rgb.p_fogged, atol=0.025)
    np.testing.assert_allclose(np.mean(draws.occluder[:, :, 2] > 0.0, axis=0), suite.rgb.p_occluded, atol=0.025)
    assert np.corrcoef(draws.dropped[:, 0], draws.dropped[:, 1])[0, 1] < 0.05  # independent per modality
    ideal = draw_degradation(RENDER_SUITES["ideal"], jax.random.PRNGKey(1))
    assert not np.any(ideal.dropped) and np.all(ideal.contrast == 1.0)


def test_the_hull_render_geometry_spans_the_hull():
    planes, _ = CONFIG.geometry.polytopes()
    hull = CONFIG.geometry.vessel.hull
    bounds = -planes[:, :6, 3].reshape(-1, 3, 2)[..., 1], planes[:, :6, 3].reshape(-1, 3, 2)[..., 0]
    np.testing.assert_allclose(bounds[1][:2].max(axis=0)[1] - bounds[0][:2].min(axis=0)[1], hull.beam_overall, atol=1e-5)
    np.testing.assert_allclose(bounds[1][0, 0] - bounds[0][0, 0], hull.length, atol=1e-3)


def test_a_vmapped_batch_renders_each_env_as_alone(scene, sea, frame):
    pos, yaw = OFF_CENTRE
    two = lambda x: jnp.stack([x, x])  # noqa: E731
    batch = list(jax.tree.map(two, (scene, sea, pos, yaw, no_degradation(), jax.random.PRNGKey(0))))
    batch[2] = batch[2].at[1].add(jnp.array([0.5, 0.0, 1.0]))
    obs = jax.jit(jax.vmap(lambda *a: render_all(CONFIG, *a)))(*batch)
    for batched, alone in zip(obs, frame):
        np.testing.assert_allclose(batched[0], alone, atol=1e-5)
    assert not np.allclose(obs.rgb[1], frame.rgb)


def test_sun_glint_lies_at_the_mirror_image_of_the_sun(scene):
    calm = demo_sea(CONFIG.wave_grid, "calm", seed=4)
    pos, yaw = jnp.array([40.0, 30.0, 10.0]), jnp.float32(np.radians(CONFIG.sun_azimuth_deg))  # open sea, nose sunward
    obs, pad_rays = render_with_truth(CONFIG, scene, calm, pos, yaw, no_degradation(), jax.random.PRNGKey(0))
    np.testing.assert_array_equal(pad_rays, [0, 0, 0])  # the vessel is 50 m away
    sun = sun_direction(CONFIG.sun_elevation_deg, CONFIG.sun_azimuth_deg)
    expected = np.asarray(project(CONFIG.rgb, pos, yaw, pos + 10.0 * sun * jnp.array([1.0, 1.0, -1.0])))
    luminance = np.asarray(obs.rgb).mean(axis=-1)
    glint = np.maximum(luminance - np.median(luminance) - 0.1, 0.0)
    assert luminance.max() > np.median(luminance) + 0.25
    np.testing.assert_allclose(_centroid(glint), expected, atol=2.5)  # the lobe is cut by the image's top edge
    look = CONFIG.rgb_look
    facets = [float(glint_slope_variance(look, jnp.float32(u), jnp.float32(0.01))) for u in (1.0, 4.0, 6.0)]
    assert facets[0] == pytest.approx(look.glint_min_slope_var) and facets[0] < facets[1] < facets[2]  # calmer, sharper


def test_rays_straight_down_meet_the_deck_and_the_pad_at_their_heights():
    level = design_scene(CONFIG.geometry)
    deck = float(level.hull_pos[2]) + CONFIG.geometry.vessel.deck_z
    hull_y = 0.5 * CONFIG.geometry.vessel.hull.hull_spacing
    origins = np.array([[0.0, 0.0, 6.0], [1.0, hull_y, 6.0], [-1.0, -hull_y - 0.3, 6.0]], np.float32)  # pad, hull, hull edge
    down = jnp.array([[0.0, 0.0, -1.0]])
    hits = jax.jit(jax.vmap(lambda o: cast_solids(CONFIG.geometry, level, o, down)))(jnp.asarray(origins))
    np.testing.assert_allclose(hits.t[:, 0], [6.0 - float(level.pad_pos[2]), 6.0 - deck, 6.0 - deck], atol=1e-5)
    assert hits.material[:, 0].tolist() == [PAD, HULL, HULL]
    np.testing.assert_allclose(hits.normal[:, 0], np.tile([0.0, 0.0, 1.0], (3, 1)), atol=1e-6)


def test_the_default_sensors_are_the_landing_tasks():
    from nest_mjx.uav.task import LandingTask

    task = LandingTask()
    assert (CONFIG.rgb.size,) * 2 == task.rgb_shape and CONFIG.rgb.fov_deg == task.rgb_fov_deg
    assert (CONFIG.thermal.size,) * 2 == task.thermal_shape and CONFIG.thermal.fov_deg == task.thermal_fov_deg
    assert (CONFIG.lidar.rings, CONFIG.lidar.azimuths) == task.lidar_shape
    assert CONFIG.geometry.pad_radius == task.pad_radius
