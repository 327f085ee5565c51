"""The Nest USV hull: catamaran geometry as a closed triangle mesh, mass properties, flat-water hydrostatics.

Body frame: x forward (bow), y port, z up, origin at the vessel's centre of mass
(the whole floating vessel, Nest included). The mesh is the two demihulls only: the
cross-deck and the Nest sit ~0.5 m above the water and are not part of the buoyant
volume (their windage is in `hydrostatics.WindParams`).

Each demihull is a loft of one multi-chine section (a 15 deg deadrise bottom, a bilge
chine, near-vertical topsides, a flat deck) scaled between the keel and the deck, with a
planform half-width b(x) that tapers to a point at a fine parabolic bow and at a full,
rounded stern, and a keel that rises toward the bow (rocker). Hard-chine sections are
what small aluminium/composite workboats are built with, and they are exactly planar
polygons: refining the mesh only resolves the curved planform better, so the
hydrostatics converge fast (draft and GM within ~1.5 % of the limit at the default
504 triangles).
The vessel's centre of mass is placed over the centre of buoyancy at the design draft,
so the hull floats on an even keel.

Flat-water properties (`hydrostatic_properties`) come from the exact clipped mesh: the
submerged volume and its moments are integrated over the wetted surface alone with the
divergence theorem, using integrands that vanish on the waterplane (so the waterplane
"lid" never has to be built); the waterplane area and its second moments follow from
the same trick, e.g. A_wp = -integral over the wetted surface of n_z dA.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from nest_mjx.vessel.hydrostatics import GRAVITY, RHO_WATER, clip_triangles


@dataclass(frozen=True)
class HullParams:
    """Nest USV: a 5 m twin-hull catamaran with the 3-RPU Nest on its deck.

    Geometry (m):
      length 5.0        overall length of each demihull (= LOA)
      beam_overall 3.0  outside-to-outside beam; demihull centrelines 2.3 m apart
      hull_beam 0.70    maximum beam of each demihull
      depth 0.875       keel to deck (sheer) at midship
      bow_rocker 0.20   keel rise at the bow tip (the stem is cut back, not plumb)
      section_offsets   port half-section from the keel (0, 0) up to the deck edge, as
                        (y / half-width, height / keel-to-deck depth): the chine points
                        (0.55, 0.06) 15 deg deadrise, (0.92, 0.22) bilge, (1.0, 0.45)
                        near-vertical topsides, (1.0, 1.0) deck edge
      bow_exponent 2.0       b(x) = b0 (1 - xi^2) forward: a fine bow, ~16 deg half-entrance
      stern_exponent 4.0     b(x) = b0 sqrt(1 - xi^4) aft: full and rounded
    Size: the paper does not give its USV's. A boat that carries a ~1 m landing pad, its
    drone and a day of batteries offshore is a 4-6 m survey catamaran, and the size is
    what the paper's deck tilt pins down (a fit, not a validation; `python
    bench/calibrate_deck.py --record ...`, bench/results/calibration/deck.json): a 2 m
    hull contours the calm sea's 3.6 m waves and a 6 m one smooths them (a 2 m hull's
    locked deck tilts 1.69 deg in calm seas against the paper's 0.62, a 6 m one's 0.36
    deg); 5 m, with the depth decay of wave pressure and
    fetch-limited seas (README, "Calibration"), lands all three sea states within
    +-25 %. Every dimension is the earlier 2 m design times 2.5 under Froude scaling
    (lengths x 2.5, masses x 2.5^3, periods x sqrt(2.5)), so the hydrostatic shape, the
    damping ratios and the control bandwidths carry over.
    Mass (a small survey USV of this size with batteries and the Nest):
      mass 1170 kg = two GRP demihulls 2 x 170, cross-deck and frame 160, LiFePO4
      batteries 2 x 150 (low in the hulls), four thrusters 4 x 15, electronics and
      GPS/IMU mast 45, Nest (base, three actuators, top plate, pad) 15 (the Nest is not
      scaled), payload and ballast 250.
      kg 0.75: CoM height above the keel; batteries low in the hulls, deck structure
      above the 0.875 m sheer put it ~0.45 m above the waterline (a catamaran's huge
      transverse BM, ~6 m, makes that fine).
      The longitudinal CoM is not a parameter: it is put over the centre of buoyancy.
      Radii of gyration about the CoM: roll 1.05 (the demihulls at +-1.15 m carry
      most of the mass), pitch 1.25 (mass spread over 5 m, concentrated amidships),
      yaw 1.50 (~sqrt(k_roll^2 + k_pitch^2) for a flat distribution, minus the deck's
      height).
    Mesh resolution: `stations` sections per demihull (cosine spaced) times `refine`;
    each section polygon has 9 corners, and `refine` splits its segments as well.
    """

    length: float = 5.0
    beam_overall: float = 3.0
    hull_beam: float = 0.70
    depth: float = 0.875
    bow_rocker: float = 0.20
    section_offsets: tuple[tuple[float, float], ...] = ((0.55, 0.06), (0.92, 0.22), (1.0, 0.45), (1.0, 1.0))
    bow_exponent: float = 2.0
    stern_exponent: float = 4.0
    mass: float = 1170.0
    kg: float = 0.75
    radius_roll: float = 1.05
    radius_pitch: float = 1.25
    radius_yaw: float = 1.50
    stations: int = 14
    rho: float = RHO_WATER

    @property
    def hull_spacing(self) -> float:
        """Distance between the demihull centrelines."""
        return self.beam_overall - self.hull_beam

    @property
    def inertia(self) -> np.ndarray:
        """Principal moments of inertia about the CoM (kg m^2), body axes x, y, z."""
        k = np.array([self.radius_roll, self.radius_pitch, self.radius_yaw])
        return self.mass * k**2


def _half_width(params: HullParams, xi: np.ndarray) -> np.ndarray:
    """Demihull half-width at xi = 2 x / L in [-1 (stern), 1 (bow)]."""
    a = np.abs(xi)
    bow = 1.0 - a**params.bow_exponent
    stern = np.sqrt(np.clip(1.0 - a**params.stern_exponent, 0.0, None))
    return 0.5 * params.hull_beam * np.clip(np.where(xi >= 0, bow, stern), 0.0, None)


def _keel_height(params: HullParams, xi: np.ndarray) -> np.ndarray:
    """Keel height above the midship keel: flat aft, rising quadratically over the fore 70 %."""
    return params.bow_rocker * (np.clip(xi - 0.3, 0.0, None) / 0.7) ** 2


def _unit_section(params: HullParams, refine: int) -> tuple[np.ndarray, np.ndarray]:
    """Ring (cy, s) of the unit section (half-width 1, keel-to-deck height 1).

    Counter-clockwise seen from the bow (y right, z up): keel, port chines, port deck
    edge, flat deck, starboard deck edge, starboard chines; `refine` splits every
    segment, so the polygon (and with it the section) is the same at any refinement.
    """
    port = np.array([(0.0, 0.0), *params.section_offsets])
    stbd = port[-2:0:-1] * np.array([-1.0, 1.0])
    corners = np.concatenate([port, port[-1:] * np.array([-1.0, 1.0]), stbd])
    nxt = np.roll(corners, -1, axis=0)
    t = (np.arange(refine) / refine)[None, :, None]
    ring = (corners[:, None] + t * (nxt - corners)[:, None]).reshape(-1, 2)
    return ring[:, 0], ring[:, 1]


def _unit_section_area(params: HullParams) -> float:
    """Area of the unit section polygon (shoelace)."""
    cy, s = _unit_section(params, 1)
    return float(0.5 * np.sum(cy * np.roll(s, -1) - np.roll(cy, -1) * s))


def section_area(params: HullParams, xi: np.ndarray) -> np.ndarray:
    """Exact area of the hull section (keel to deck) at xi, for convergence checks."""
    height = params.depth - _keel_height(params, xi)
    return _unit_section_area(params) * _half_width(params, xi) * height


def smooth_volume(params: HullParams, samples: int = 200_001) -> float:
    """Volume of both demihulls with continuous stations (what the mesh converges to), by quadrature."""
    theta = np.linspace(0.0, np.pi, samples)
    xi = -np.cos(theta)  # cosine map clusters samples at the ends, where b(x) has a sqrt edge
    integrand = section_area(params, xi) * np.sin(theta)
    dx_dtheta = 0.5 * params.length
    return float(2.0 * dx_dtheta * np.trapezoid(integrand, theta))


def _demihull(params: HullParams, refine: int, y0: float) -> tuple[np.ndarray, np.ndarray]:
    """One demihull in the keel frame (z = 0 at the midship keel, x = 0 amidships)."""
    n_st = params.stations * refine
    xi = -np.cos(np.pi * np.arange(1, n_st + 1) / (n_st + 1))
    b = _half_width(params, xi)
    z_keel = _keel_height(params, xi)
    cy, s = _unit_section(params, refine)
    n_ring = len(cy)
    x = np.repeat(0.5 * params.length * xi, n_ring)
    y = y0 + (b[:, None] * cy[None, :]).ravel()
    z = (z_keel[:, None] + (params.depth - z_keel)[:, None] * s[None, :]).ravel()
    ring_verts = np.stack([x, y, z], axis=1)
    # The end caps are fans to a tip on the stem / stern post at mid-depth.
    z_tip = 0.5 * (z_keel + params.depth)
    stern_tip = np.array([[-0.5 * params.length, y0, z_tip[0]]])
    bow_tip = np.array([[0.5 * params.length, y0, z_tip[-1]]])
    verts = np.concatenate([ring_verts, stern_tip, bow_tip])
    i_stern, i_bow = n_st * n_ring, n_st * n_ring + 1

    # Sections are counter-clockwise seen from the bow, so (a, b, c), (a, c, d) with
    # a=(i,j), b=(i,j+1), c=(i+1,j+1), d=(i+1,j) face outward.
    i, j = np.meshgrid(np.arange(n_st - 1), np.arange(n_ring), indexing="ij")
    a = i * n_ring + j
    bb = i * n_ring + (j + 1) % n_ring
    c = bb + n_ring
    d = a + n_ring
    band = np.concatenate([np.stack([a, bb, c], -1), np.stack([a, c, d], -1)]).reshape(-1, 3)
    jr = np.arange(n_ring)
    stern = np.stack([np.full(n_ring, i_stern), (jr + 1) % n_ring, jr], -1)
    last = (n_st - 1) * n_ring
    bow = np.stack([last + jr, last + (jr + 1) % n_ring, np.full(n_ring, i_bow)], -1)
    return verts, np.concatenate([band, stern, bow])


def _keel_frame_mesh(params: HullParams, refine: int) -> tuple[np.ndarray, np.ndarray]:
    """Both demihulls in the keel frame (float64); starboard is the mirror image of port.

    Mirroring (y -> -y, winding reversed) rather than translating keeps the quad
    diagonals symmetric, so the mesh's centre of buoyancy is exactly on the centreline.
    """
    v_port, f_port = _demihull(params, refine, 0.5 * params.hull_spacing)
    v_stbd = v_port * np.array([1.0, -1.0, 1.0])
    f_stbd = f_port[:, ::-1] + len(v_port)
    return np.concatenate([v_port, v_stbd]), np.concatenate([f_port, f_stbd])


def hull_mesh(params: HullParams = HullParams(), refine: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Closed, outward-wound hull mesh in the body frame: vertices (V,3) float32, faces (F,3) int32.

    The keel sits at z = -kg; longitudinally the CoM is put over the centre of buoyancy
    at the Archimedes draft of this very mesh, so the vessel floats level. The default
    (refine=1) has 4 x stations x 9 = 504 triangles; refine=r has r^2 times more.
    """
    verts, faces = _keel_frame_mesh(params, refine)
    tri = verts[faces]
    level = _waterline(tri, params.mass / params.rho)
    wet = _wetted_moments(tri, level)
    x_b = wet["x_dv"] / wet["volume"]
    verts = verts - np.array([x_b, 0.0, params.kg])
    return verts.astype(np.float32), faces.astype(np.int32)


def mesh_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Enclosed volume by the divergence theorem (sum of signed tetrahedra); > 0 iff outward."""
    t = np.asarray(vertices, np.float64)[faces]
    return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)


@jax.jit
def _clip_flat(tri: jax.Array, level: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Wetted sub-triangles below a flat waterline at height `level` (frame of `tri`)."""
    return clip_triangles(tri, level - tri[..., 2])


def _wetted_moments(tri: np.ndarray, level: float) -> dict[str, float]:
    """Submerged-volume and waterplane moments of a closed mesh cut by the plane z = level.

    With z' = z - level (zero on the waterplane) and the divergence theorem:
      V = int z' n_z dA,  int x dV = int x z' n_z dA,  int z' dV = int z'^2/2 n_z dA,
      A_wp = -int n_z dA,  int_wp f(x, y) dA = -int f n_z dA  (f independent of z),
    all over the wetted surface only. Each integrand is a polynomial of degree <= 2 on a
    flat sub-triangle, integrated exactly from its vertex values (clipping in float32,
    moments in float64).
    """
    sub, _ = _clip_flat(jnp.asarray(tri, jnp.float32), jnp.float32(level))
    sub = np.asarray(sub, np.float64).reshape(-1, 3, 3)
    x, y, z = sub[..., 0], sub[..., 1], sub[..., 2] - level
    s_z = 0.5 * np.cross(sub[:, 1] - sub[:, 0], sub[:, 2] - sub[:, 0])[:, 2]

    def mean2(f: np.ndarray, g: np.ndarray) -> np.ndarray:
        # exact mean of f * g (both linear) over each triangle
        return (f.sum(-1) * g.sum(-1) + (f * g).sum(-1)) / 12.0

    return {
        "volume": float(np.sum(s_z * z.mean(-1))),
        "x_dv": float(np.sum(s_z * mean2(x, z))),
        "y_dv": float(np.sum(s_z * mean2(y, z))),
        "z_dv": float(np.sum(s_z * 0.5 * mean2(z, z))),
        "a_wp": float(-np.sum(s_z)),
        "x_wp": float(-np.sum(s_z * x.mean(-1))),
        "y_wp": float(-np.sum(s_z * y.mean(-1))),
        "xx_wp": float(-np.sum(s_z * mean2(x, x))),
        "yy_wp": float(-np.sum(s_z * mean2(y, y))),
    }


def _waterline(tri: np.ndarray, volume: float, iterations: int = 60) -> float:
    """Height of the flat waterline that submerges `volume` (bisection; V(level) is monotone)."""
    lo, hi = float(tri[..., 2].min()), float(tri[..., 2].max())
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _wetted_moments(tri, mid)["volume"] < volume else (lo, mid)
    return 0.5 * (lo + hi)


def waterline_height(vertices: np.ndarray, faces: np.ndarray, volume: float) -> float:
    """Body-frame z of the flat, level waterline at which the upright mesh displaces `volume`."""
    return _waterline(np.asarray(vertices, np.float64)[faces], volume)


@dataclass(frozen=True)
class HydrostaticProperties:
    """Upright flat-water hydrostatics of a mesh at its Archimedes draft (SI units, body frame).

    waterline_z is the body-frame height of the waterline, so the CoM floats at
    -waterline_z above the water; GM = z_B + BM (the CoM is the origin, KG = 0 here).
    """

    volume: float
    draft: float
    waterline_z: float
    centre_of_buoyancy: tuple[float, float, float]
    waterplane_area: float
    centre_of_flotation: tuple[float, float]
    inertia_t: float  # waterplane second moment about the longitudinal axis through the CoF
    inertia_l: float  # ... about the transverse axis through the CoF
    bm_t: float
    bm_l: float
    gm_t: float
    gm_l: float


def hydrostatic_properties(
    params: HullParams, vertices: np.ndarray, faces: np.ndarray
) -> HydrostaticProperties:
    """Archimedes draft for `params.mass` in flat water and the exact waterplane/metacentre of the mesh."""
    tri = np.asarray(vertices, np.float64)[faces]
    volume = params.mass / params.rho
    level = _waterline(tri, volume)
    m = _wetted_moments(tri, level)
    z_b = level + m["z_dv"] / m["volume"]
    a = m["a_wp"]
    x_f, y_f = m["x_wp"] / a, m["y_wp"] / a
    i_t = m["yy_wp"] - a * y_f**2
    i_l = m["xx_wp"] - a * x_f**2
    bm_t, bm_l = i_t / m["volume"], i_l / m["volume"]
    return HydrostaticProperties(
        volume=m["volume"],
        draft=level + params.kg,
        waterline_z=level,
        centre_of_buoyancy=(m["x_dv"] / m["volume"], m["y_dv"] / m["volume"], z_b),
        waterplane_area=a,
        centre_of_flotation=(x_f, y_f),
        inertia_t=i_t,
        inertia_l=i_l,
        bm_t=bm_t,
        bm_l=bm_l,
        gm_t=z_b + bm_t,
        gm_l=z_b + bm_l,
    )


@dataclass(frozen=True)
class NaturalPeriods:
    """Undamped natural periods (s) without added mass: the dry-mass upper bound on frequency."""

    heave: float
    roll: float
    pitch: float


def natural_periods(
    params: HullParams, props: HydrostaticProperties, g: float = GRAVITY
) -> NaturalPeriods:
    """Heave 2 pi sqrt(m / (rho g A_wp)); roll, pitch 2 pi k / sqrt(g GM)."""
    return NaturalPeriods(
        heave=2 * math.pi * math.sqrt(params.mass / (params.rho * g * props.waterplane_area)),
        roll=2 * math.pi * params.radius_roll / math.sqrt(g * props.gm_t),
        pitch=2 * math.pi * params.radius_pitch / math.sqrt(g * props.gm_l),
    )
