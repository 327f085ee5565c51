"""The landing marker, in the spirit of ArTuga: an ArUco-like binary square whose border is heated.

On the pad's top face (pad frame, metres from its centre):
- visual: a 4 x 4 bit code inside a one-cell black border (6 x 6 cells of `cell` m) on
  a white quiet zone one cell wide, 8 x 8 cells in all, inside the 1.0 m pad; the code
  has no rotational symmetry, so it fixes the pad's heading as an ArUco marker does.
  Outside the square, the pad's own colour.
- thermal: heating strips under the black border cells, `heated_kelvin` above the pad: a
  hot square frame co-located with the code, symmetric about the centre (its centroid
  is the pad centre from any heading; the code gives the heading in RGB).
Both patterns are box-filtered over each ray's footprint (the square of side `footprint`
the pixel covers on the pad, axis-aligned in the pad frame), analytically: the filtered
value of a grid of cells is oy^T G ox with ox, oy the 1-D overlaps of the footprint with
each column and row. A 64-pixel camera at 12 m then sees the code as grey rather than as
aliased noise, as a real sensor integrating over its pixel would.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

# 1 = white; row index along the pad's +y, column index along its +x.
_CODE = ((1, 0, 1, 1), (0, 1, 0, 1), (0, 0, 1, 1), (0, 0, 1, 0))


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class MarkerSpec:
    """Geometry of the marker (m, pad frame), its code bits and its heating."""

    code: tuple[tuple[int, ...], ...] = _CODE
    cell: float = 0.085  # 8 cells = 0.68 m: the square's corners stay 2 cm inside the 0.5 m pad radius
    heated_kelvin: float = 30.0  # the border's excess over the unheated pad

    def __post_init__(self) -> None:
        bits = np.asarray(self.code)
        if any(np.array_equal(bits, np.rot90(bits, k)) for k in (1, 2, 3)):
            raise ValueError("the code must have no rotational symmetry (it fixes the heading)")

    @property
    def cells(self) -> int:
        """Cells a side of the white quiet zone (code + black border + quiet zone)."""
        return len(self.code) + 4

    @property
    def half_side(self) -> float:
        """Half side of the whole square (m)."""
        return 0.5 * self.cells * self.cell

    @property
    def border_half_side(self) -> float:
        """Half side of the heated border's outer edge (m): one quiet-zone cell inside the square."""
        return self.half_side - self.cell

    def albedo_grid(self) -> np.ndarray:
        """(cells, cells) reflectance: quiet zone 1, border 0, the code's bits."""
        grid = np.ones((self.cells, self.cells), np.float32)
        grid[1:-1, 1:-1] = 0.0
        grid[2:-2, 2:-2] = np.asarray(self.code, np.float32)
        return grid

    def heat_grid(self) -> np.ndarray:
        """(cells, cells) heated fraction: 1 on the black border cells."""
        grid = np.zeros((self.cells, self.cells), np.float32)
        grid[1:-1, 1:-1] = 1.0
        grid[2:-2, 2:-2] = 0.0
        return grid


def _overlaps(spec: MarkerSpec, coord: jax.Array, footprint: jax.Array) -> jax.Array:
    """Fraction (P, cells) of each footprint's extent along one axis that falls in each cell column."""
    edges = -spec.half_side + spec.cell * np.arange(spec.cells + 1, dtype=np.float32)
    lo, hi = coord[:, None] - 0.5 * footprint[:, None], coord[:, None] + 0.5 * footprint[:, None]
    return jnp.clip(jnp.minimum(hi, edges[1:]) - jnp.maximum(lo, edges[:-1]), 0.0) / footprint[:, None]


def marker_coverage(spec: MarkerSpec, xy: jax.Array, footprint: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Footprint-filtered fractions (P,) at pad-frame points xy (P, 2): on the square, white, heated.

    A pixel's reflectance is `white + (1 - square) * pad`; its heat `heated * heated_kelvin`.
    """
    ox, oy = _overlaps(spec, xy[:, 0], footprint), _overlaps(spec, xy[:, 1], footprint)
    square = jnp.sum(ox, axis=-1) * jnp.sum(oy, axis=-1)
    white = jnp.einsum("py,yx,px->p", oy, jnp.asarray(spec.albedo_grid()), ox)
    heated = jnp.einsum("py,yx,px->p", oy, jnp.asarray(spec.heat_grid()), ox)
    return square, white, heated


__all__ = ["MarkerSpec", "marker_coverage"]
