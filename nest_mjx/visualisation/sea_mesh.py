"""The sea surface around the vessel as a small mesh, rebuilt from a trial's own wave field and wave clock.

Not every grid node at every control step: a square patch of `SeaPatch.cells` cells a
side, centred on the hull (snapped to whole cells, so the mesh does not swim under a
drifting vessel), sampled at `SeaPatch.rate_hz` with the field's own sampling
(`waves.sample_surface`), so that what is drawn is the surface the hull felt.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from nest_mjx.evaluation.trajectory import Trajectory
from nest_mjx.sim.layout import ModelLayout
from waves import SeaState, WaveGrid, field_at, make_spectrum, sample_surface


@dataclasses.dataclass(frozen=True)
class SeaPatch:
    """The drawn patch: side (m), cells a side, frames per second of simulated time."""

    extent_m: float = 30.0  # six hull lengths: the rough sea's 33 m peak wave nearly fits
    cells: int = 30
    rate_hz: float = 10.0

    def stride(self, control_dt: float) -> int:
        """Control steps between two sea frames (the rate must divide the control rate)."""
        stride = round(1.0 / (self.rate_hz * control_dt))
        if stride < 1 or abs(stride * self.rate_hz * control_dt - 1.0) > 1e-6:
            raise ValueError(f"sea rate {self.rate_hz} Hz does not divide the control rate {1 / control_dt:g} Hz")
        return stride


class SeaFrames(NamedTuple):
    """The patch at its frames: which trajectory steps, vertices and unit normals (F, V, 3), triangles (T, 3)."""

    steps: np.ndarray
    vertices: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray


def patch_triangles(cells: int) -> np.ndarray:
    """Two counter-clockwise (seen from above) triangles per cell of a (cells + 1)^2 vertex grid, x fastest."""
    i, j = np.meshgrid(np.arange(cells), np.arange(cells), indexing="xy")
    a = (j * (cells + 1) + i).ravel()
    b, c, d = a + 1, a + cells + 1, a + cells + 2
    return np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)]).astype(np.uint32)


@functools.partial(jax.jit, static_argnums=0)
def _surface(grid: WaveGrid, sea: SeaState, times: jax.Array, xy: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Height (F, V) and unit normal (F, V, 3) of one sea state (batch of 1) at F times, V points each."""
    spectrum = jax.tree.map(lambda x: jnp.broadcast_to(x, times.shape + x.shape[1:]), make_spectrum(grid, sea))
    return sample_surface(field_at(grid, spectrum, times), xy.astype(jnp.float32))


def sea_frames(grid: WaveGrid, layout: ModelLayout, trajectory: Trajectory, patch: SeaPatch = SeaPatch()) -> SeaFrames:
    """The patch around the hull every `patch.stride` control steps of the trial, from its own wave field."""
    steps = np.arange(0, trajectory.frames.wave_time.shape[0], patch.stride(trajectory.frame_dt))
    cell = patch.extent_m / patch.cells
    hull_xy = np.asarray(trajectory.frames.qpos)[steps, layout.hull_qpos : layout.hull_qpos + 2]
    centre = np.round(hull_xy / cell) * cell
    offsets = (np.arange(patch.cells + 1) - patch.cells / 2) * cell
    gx, gy = np.meshgrid(offsets, offsets, indexing="xy")
    xy = centre[:, None, :] + np.stack([gx.ravel(), gy.ravel()], -1)[None]  # (F, V, 2)
    sea = jax.tree.map(lambda x: np.asarray(x)[None], trajectory.sea)
    height, normal = jax.device_get(_surface(grid, sea, np.asarray(trajectory.frames.wave_time)[steps], xy))
    vertices = np.concatenate([xy, height[..., None]], -1).astype(np.float32)
    return SeaFrames(steps, vertices, np.asarray(normal, np.float32), patch_triangles(patch.cells))


__all__ = ["SeaFrames", "SeaPatch", "patch_triangles", "sea_frames"]
