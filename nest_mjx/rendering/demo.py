"""A fixed scene for the render benchmark, the committed PNGs and the tests: the vessel at rest, level.

The hull floats at its design draft (its frame origin `-waterline_z` above still water,
`hull.hydrostatic_properties`) and the Nest sits at mid-stroke, so the pad's top is
`deck_z + home_height + plate + pad thickness` above the hull origin, as the MJCF builds
it; no MuJoCo model is compiled.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from nest_mjx.nest.mjcf import PAD_THICKNESS, PLATE_THICKNESS
from nest_mjx.rendering.geometry import RenderGeometry, RenderScene, make_scene
from nest_mjx.rendering.render import Sea
from nest_mjx.rotations import mat_from_rpy
from nest_mjx.vessel.hull import hull_mesh, hydrostatic_properties
from waves import WaveGrid, make_spectrum, preset


def design_scene(geometry: RenderGeometry, hull_xy: tuple[float, float] = (0.0, 0.0), yaw: float = 0.0) -> RenderScene:
    """The vessel level at its design draft at `hull_xy`, heading `yaw` (rad), the pad level at mid-stroke."""
    vessel = geometry.vessel
    vertices, faces = hull_mesh(vessel.hull, refine=vessel.hull_mesh_refine)
    hull_z = -hydrostatic_properties(vessel.hull, vertices, faces).waterline_z
    pad_above_hull = vessel.deck_z + vessel.nest.home_height + PLATE_THICKNESS + PAD_THICKNESS
    rot = mat_from_rpy(jnp.float32(0.0), jnp.float32(0.0), jnp.float32(yaw))
    hull_pos = np.array([*hull_xy, hull_z], np.float32)
    return make_scene(hull_pos, rot, hull_pos + np.array([0.0, 0.0, pad_above_hull], np.float32), rot)


def demo_sea(
    grid: WaveGrid, name: str = "moderate", direction_deg: float = 30.0, seed: int = 0, t: float = 12.0
) -> Sea:
    """One preset sea state on `grid` at time t, unbatched for `render_all`."""
    sea_state = preset(name, direction_deg, jax.random.PRNGKey(seed))
    spectrum = jax.jit(make_spectrum, static_argnums=0)(grid, sea_state)
    return Sea(spectrum=jax.tree.map(lambda x: x[0], spectrum), t=jnp.float32(t), wind_speed=sea_state.wind_speed[0])


__all__ = ["demo_sea", "design_scene"]
