"""The hull wrench, waves, leg drivers and position hold of `nest_mjx.sim`, ported to numba for the CPU MuJoCo peer.

The product code stays JAX; this port lives beside the benchmark that uses it
(`bench/cpu_mujoco_peer.py`) and is checked against the JAX code by
`tests/test_cpu_mujoco_peer.py`. Everything is float64 (the C engine's precision) and
compiled with `@numba.njit(nogil=True)`, fastmath off, so that threads run it in parallel.

What is ported, line for line (same formulas, same order of the cases):
  * `hull_wrench`: `HullForces.wrench` (nest_mjx/sim/hull_forces.py): the hull vertices
    posed in the world, the wave heads sampled bilinearly on the periodic N x N tile
    (`waves.sampling._bilinear`), the pressure head blended linearly from the surface
    down to the exp(-k T)-damped field at the keel depth T, then
    the integrals of `hydrostatic_wrench` through triangle clipping (`clip_triangles`: 0-3
    wet vertices, at most two sub-triangles, exact force and first moment about the CoM;
    `wrench_by_clipping`, the form JAX runs on a CPU; on a GPU it runs `wrench_by_corners`,
    the same integrals as whole triangles plus or minus one corner),
    `damping_wrench` (scaled by the wet fraction) and `wind_wrench`
    (nest_mjx/vessel/hydrostatics.py);
  * `wave_spectra`: `waves.field._amplitudes_at` (h0 e^{-i w t} + conj(h0(-k)) e^{i w t} with
    w rounded to the repeat period) times each channel's depth decay; the inverse real
    FFT is numpy's (`heads_from_spectra`) or a radix-2 numba port of it that needs no
    GIL (`heads_from_spectra_numba`, equal to 1e-12);
  * `leg_driver_step`: `step_leg_drivers` (nest_mjx/nest/leg_drivers.py);
  * `position_hold`: `position_hold` + `allocate_thrust` + the thrust clip of
    `low_level_step` (nest_mjx/sim/low_level.py), fed the TRUE hull state (ours reads the
    noisy GPS, compass and gyro);
  * `control_steps`: one control step of a chunk of vessels in compiled code, calling
    libmujoco's own `mj_step` through its C address (`mj_step_address`); `run_chunk`: a
    thread's whole run (waves, then `control_steps`, every control step) in one call, so a
    thread takes the GIL once a run, not once a physics step.

Not ported: the sensors and attitude filters (ours runs them every control step; the
locked controller reads only GPS, compass and gyro, here replaced by the truth) and the
stabiliser/heave layers (locked: the setpoint stays level at mid-stroke, so the leg
targets are a constant, passed in).
"""

from __future__ import annotations

import ctypes
import glob
import math
import os

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

#: index of each hull parameter in the float64 vector `hull_params` builds (`hull_wrench`'s `params`).
KEEL, WEIGHT, COM = 0, 1, slice(2, 5)
LIN, QUAD, MAX_WET = slice(5, 11), slice(11, 17), 17
CD, AREA_FRONTAL, AREA_LATERAL, COE, HEIGHT_FACTOR, RHO_AIR = 18, 19, 20, slice(21, 24), 24, 25
RHO_WATER, GRAVITY, DECAY = 26, 27, 28
N_PARAMS = 29
#: index of each low-level parameter in `hold_params`' vector (`position_hold`, `leg_driver_step`).
(POS_GAIN, MAX_SPEED, VEL_GAIN, VEL_INT_GAIN, MAX_INTEGRAL, HEADING_GAIN, MAX_YAW_RATE, YAW_RATE_GAIN,
 ARM_X, ARM_Y, THRUST_MAX, LEG_MIN, LEG_MAX, DRIVER_TAU, MAX_LEG_SPEED) = range(15)
N_HOLD = 15

JIT = {"nogil": True, "cache": True, "fastmath": False, "error_model": "numpy"}


def hull_params(sim) -> np.ndarray:
    """The float64 parameter vector of `hull_wrench` for a `nest_mjx.sim.simulator.Simulator`."""
    from nest_mjx.vessel.hydrostatics import RHO_WATER as rho
    from waves import GRAVITY as g

    cfg, hull = sim.config, sim.hull
    p = np.zeros(N_PARAMS)
    p[KEEL], p[WEIGHT], p[COM] = hull.keel_depth, hull.weight, np.asarray(hull.com_offset, np.float64)
    p[LIN], p[QUAD], p[MAX_WET] = cfg.damping.linear, cfg.damping.quadratic, cfg.damping.max_wet_fraction
    w = cfg.wind
    p[CD], p[AREA_FRONTAL], p[AREA_LATERAL], p[COE] = w.cd, w.area_frontal, w.area_lateral, w.centre_of_effort
    p[HEIGHT_FACTOR], p[RHO_AIR], p[RHO_WATER], p[GRAVITY] = w.height_factor, w.rho_air, rho, g
    p[DECAY] = 1.0 if cfg.pressure_decay else 0.0
    return p


def hold_params(config) -> np.ndarray:
    """The float64 parameter vector of `position_hold` and `leg_driver_step` for a `SimConfig`."""
    lo, v = config.low_level, config.vessel
    nest = v.nest
    return np.array([lo.pos_gain, lo.max_speed, lo.vel_gain, lo.vel_integral_gain, lo.max_integral, lo.heading_gain,
                     lo.max_yaw_rate, lo.yaw_rate_gain, v.thruster_arm_x, v.thruster_arm_y, v.thrust_max,
                     nest.leg_min, nest.leg_max, nest.driver_tau, nest.max_leg_speed], np.float64)


# --- the hull wrench -------------------------------------------------------------------------------------------------
@numba.njit(**JIT)
def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """`nest_mjx.rotations.quat_to_mat`: world-from-body rotation of a MuJoCo (w, x, y, z) quaternion."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    r = np.empty((3, 3))
    r[0, 0], r[0, 1], r[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r[1, 0], r[1, 1], r[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r[2, 0], r[2, 1], r[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    return r


@numba.njit(**JIT)
def _mv(r: np.ndarray, v):
    """r @ v for a (3, 3) matrix and a 3-vector (array or tuple), as a tuple (no BLAS: numba's @ needs SciPy's)."""
    return (r[0, 0] * v[0] + r[0, 1] * v[1] + r[0, 2] * v[2], r[1, 0] * v[0] + r[1, 1] * v[1] + r[1, 2] * v[2],
            r[2, 0] * v[0] + r[2, 1] * v[1] + r[2, 2] * v[2])


@numba.njit(**JIT)
def _mtv(r: np.ndarray, v):
    """r.T @ v, as a tuple."""
    return (r[0, 0] * v[0] + r[1, 0] * v[1] + r[2, 0] * v[2], r[0, 1] * v[0] + r[1, 1] * v[1] + r[2, 1] * v[2],
            r[0, 2] * v[0] + r[1, 2] * v[1] + r[2, 2] * v[2])


@numba.njit(**JIT)
def _bilinear(channel: np.ndarray, cell: float, x: float, y: float) -> float:
    """`waves.sampling._bilinear` of one (N, N) channel (index [iy, ix]) at one point: periodic tile."""
    n = channel.shape[-1]
    ux, uy = x / cell, y / cell
    bx, by = np.floor(ux), np.floor(uy)
    wx, wy = ux - bx, uy - by
    ix0, iy0 = int(bx) % n, int(by) % n
    ix1, iy1 = (ix0 + 1) % n, (iy0 + 1) % n
    return (channel[iy0, ix0] * (1 - wx) * (1 - wy) + channel[iy0, ix1] * wx * (1 - wy)
            + channel[iy1, ix0] * (1 - wx) * wy + channel[iy1, ix1] * wx * wy)


@numba.njit(**JIT)
def _cut(p, q, dp: float, dq: float):
    """`clip_triangles`' waterline point on edge p -> q (3-tuples; the same guarded denominator)."""
    den = dp - dq
    t = dp / (den if den > 1e-12 else 1.0)
    t = min(max(t, 0.0), 1.0)
    return (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * (q[2] - p[2]))


@numba.njit(**JIT)
def _add_sub_triangle(a, b, c, da: float, db: float, dc: float, com, acc: np.ndarray) -> None:
    """One wet sub-triangle (corners 3-tuples): acc[:3] += S mean(d), acc[3:] += (first moment of depth) x S."""
    x0 = (a[0] - com[0], a[1] - com[1], a[2] - com[2])
    x1 = (b[0] - com[0], b[1] - com[1], b[2] - com[2])
    x2 = (c[0] - com[0], c[1] - com[1], c[2] - com[2])
    e1 = (x1[0] - x0[0], x1[1] - x0[1], x1[2] - x0[2])
    e2 = (x2[0] - x0[0], x2[1] - x0[1], x2[2] - x0[2])
    s0 = 0.5 * (e1[1] * e2[2] - e1[2] * e2[1])
    s1 = 0.5 * (e1[2] * e2[0] - e1[0] * e2[2])
    s2 = 0.5 * (e1[0] * e2[1] - e1[1] * e2[0])
    d_sum = da + db + dc
    mean = d_sum / 3.0
    acc[0] += s0 * mean
    acc[1] += s1 * mean
    acc[2] += s2 * mean
    m0 = ((x0[0] + x1[0] + x2[0]) * d_sum + (da * x0[0] + db * x1[0] + dc * x2[0])) / 12.0
    m1 = ((x0[1] + x1[1] + x2[1]) * d_sum + (da * x0[1] + db * x1[1] + dc * x2[1])) / 12.0
    m2 = ((x0[2] + x1[2] + x2[2]) * d_sum + (da * x0[2] + db * x1[2] + dc * x2[2])) / 12.0
    acc[3] += m1 * s2 - m2 * s1
    acc[4] += m2 * s0 - m0 * s2
    acc[5] += m0 * s1 - m1 * s0


@numba.njit(**JIT)
def clipped_wrench(points: np.ndarray, depth: np.ndarray, faces: np.ndarray, com, rho: float, g: float) -> np.ndarray:
    """`hydrostatic_wrench` on an indexed mesh: points (P, 3) world, depth (P,) heads, faces (T, 3) -> (6,).

    Per face: the wet vertices counted, the order rotated cyclically as `clip_triangles`
    does (the wet vertex first with one wet, the vertex after the dry one first with two),
    then zero (no wet vertex: `clip_triangles`' degenerate, zero-area pair), one or two
    sub-triangles integrated exactly.
    """
    acc = np.zeros(6)
    for f in range(faces.shape[0]):
        i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
        wet0, wet1, wet2 = depth[i0] > 0.0, depth[i1] > 0.0, depth[i2] > 0.0
        n_wet = int(wet0) + int(wet1) + int(wet2)
        if n_wet == 0:
            continue
        if n_wet == 1:
            shift = 0 if wet0 else (1 if wet1 else 2)
        elif n_wet == 2:
            shift = ((0 if not wet0 else (1 if not wet1 else 2)) + 1) % 3
        else:
            shift = 0
        corner = (i0, i1, i2)
        ia, ib, ic = corner[shift], corner[(shift + 1) % 3], corner[(shift + 2) % 3]
        a = (points[ia, 0], points[ia, 1], points[ia, 2])
        b = (points[ib, 0], points[ib, 1], points[ib, 2])
        c = (points[ic, 0], points[ic, 1], points[ic, 2])
        da, db, dc = depth[ia], depth[ib], depth[ic]
        if n_wet == 1:
            _add_sub_triangle(a, _cut(a, b, da, db), _cut(a, c, da, dc), da, 0.0, 0.0, com, acc)
        elif n_wet == 2:
            p_bc, p_ca = _cut(b, c, db, dc), _cut(a, c, da, dc)
            _add_sub_triangle(a, b, p_bc, da, db, 0.0, com, acc)
            _add_sub_triangle(a, p_bc, p_ca, da, 0.0, 0.0, com, acc)
        else:
            _add_sub_triangle(a, b, c, da, db, dc, com, acc)
    return -rho * g * acc


@numba.njit(**JIT)
def hydrostatic_wrench(tri: np.ndarray, depth: np.ndarray, com: np.ndarray, rho: float, g: float) -> np.ndarray:
    """`nest_mjx.vessel.hydrostatics.hydrostatic_wrench`'s signature: tri (T, 3, 3), depth (T, 3) -> (6,)."""
    n = tri.shape[0]
    faces = np.arange(3 * n).reshape(n, 3)
    return clipped_wrench(tri.reshape(3 * n, 3), depth.reshape(3 * n), faces, (com[0], com[1], com[2]), rho, g)


@numba.njit(**JIT)
def hull_wrench(vertices: np.ndarray, faces: np.ndarray, heads: np.ndarray, tile: float, params: np.ndarray,
                pos: np.ndarray, quat: np.ndarray, vel: np.ndarray, omega_body: np.ndarray,
                wind_xy: np.ndarray) -> np.ndarray:
    """`HullForces.wrench`: hydrostatic + damping + wind wrench on the hull's CoM, (6,) world frame.

    vertices (V, 3) in the hull frame, faces (T, 3); heads (C, N, N) the env's wave field
    held over the control step (channel 0 the surface height, channel 1 the head at the
    keel depth when params[DECAY]); pos, quat, vel (world), omega_body: the hull's free
    joint (qpos[0:7], qvel[0:6]); wind_xy: U10 * (cos, sin) of the wind direction.
    """
    rot = quat_to_mat(quat)
    n_vert = vertices.shape[0]
    world = np.empty((n_vert, 3))
    head_minus_z = np.empty(n_vert)
    cell = tile / heads.shape[-1]
    keel = params[KEEL]
    decay = params[DECAY] != 0.0
    for v in range(n_vert):
        for i in range(3):
            world[v, i] = rot[i, 0] * vertices[v, 0] + rot[i, 1] * vertices[v, 1] + rot[i, 2] * vertices[v, 2] + pos[i]
        x, y, z = world[v, 0], world[v, 1], world[v, 2]
        head = _bilinear(heads[0], cell, x, y)
        if decay:
            deep = _bilinear(heads[1], cell, x, y)
            head = head + (deep - head) * min(max(-z / keel, 0.0), 1.0)
        head_minus_z[v] = head - z
    com = _mv(rot, params[COM])
    com = (com[0] + pos[0], com[1] + pos[1], com[2] + pos[2])
    out = clipped_wrench(world, head_minus_z, faces, com, params[RHO_WATER], params[GRAVITY])

    # damping_wrench(vel, rot @ omega_body, quat, wet, params.damping): body-frame rates, scaled by the wet fraction
    wet = min(max(out[2] / params[WEIGHT], 0.0), params[MAX_WET])
    v_lin = _mtv(rot, vel)
    v_ang = _mtv(rot, _mv(rot, omega_body))
    f_body = np.empty(6)
    for i in range(3):
        f_body[i] = -wet * (params[LIN][i] + params[QUAD][i] * abs(v_lin[i])) * v_lin[i]
        f_body[3 + i] = -wet * (params[LIN][3 + i] + params[QUAD][3 + i] * abs(v_ang[i])) * v_ang[i]
    f_damp, t_damp = _mv(rot, f_body[:3]), _mv(rot, f_body[3:])

    # wind_wrench(wind_xy, vel, quat, params.wind): the apparent wind on the body x and y axes
    hf = params[HEIGHT_FACTOR]
    v_b = _mtv(rot, (hf * wind_xy[0] - vel[0], hf * wind_xy[1] - vel[1], 0.0))
    speed = np.sqrt(v_b[0] ** 2 + v_b[1] ** 2 + 1e-12)
    k = 0.5 * params[RHO_AIR] * params[CD] * speed
    f_wind = _mv(rot, (k * params[AREA_FRONTAL] * v_b[0], k * params[AREA_LATERAL] * v_b[1], 0.0))
    lever = _mv(rot, params[COE])
    t_wind = (lever[1] * f_wind[2] - lever[2] * f_wind[1], lever[2] * f_wind[0] - lever[0] * f_wind[2],
              lever[0] * f_wind[1] - lever[1] * f_wind[0])
    for i in range(3):
        out[i] += f_damp[i] + f_wind[i]
        out[3 + i] += t_damp[i] + t_wind[i]
    return out


# --- waves -----------------------------------------------------------------------------------------------------------
@numba.njit(**JIT)
def wave_spectra(h0: np.ndarray, h0_neg_conj: np.ndarray, cycles: np.ndarray, decay: np.ndarray,
                 t_over_period: float, out: np.ndarray) -> None:
    """`waves.field._amplitudes_at` for a chunk of vessels, times each channel's depth decay, into out.

    h0, h0_neg_conj (B, N, N//2+1) complex; cycles (B, N, N//2+1) whole periods per repeat
    period (`waves.field.dispersion_cycles`); decay (B, C, N, N//2+1) exp(-k d) of each
    channel's depth; t_over_period: the wrapped time over the repeat period. out (B, C, N, N//2+1).
    """
    for b in range(h0.shape[0]):
        for i in range(h0.shape[1]):
            for j in range(h0.shape[2]):
                frac = cycles[b, i, j] * t_over_period
                angle = 2.0 * math.pi * (frac - math.floor(frac))
                cos, sin = math.cos(angle), math.sin(angle)
                a, g = h0[b, i, j], h0_neg_conj[b, i, j]
                # a (cos - i sin) + g (cos + i sin), the rotor exp(-i angle) written out
                real = (a.real + g.real) * cos + (a.imag - g.imag) * sin
                imag = (a.imag + g.imag) * cos - (a.real - g.real) * sin
                for c in range(out.shape[1]):
                    out[b, c, i, j] = complex(real * decay[b, c, i, j], imag * decay[b, c, i, j])


def heads_from_spectra(spectra: np.ndarray, n: int) -> np.ndarray:
    """`waves.field._to_real_space`: numpy's inverse real FFT of (B, C, N, N//2+1) spectra -> (B, C, N, N) float64."""
    return np.fft.irfft2(spectra, s=(n, n), axes=(-2, -1)) * (n * n)


def fft_plan(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Twiddles exp(+2 pi i k / n), k < n/2, and the bit-reversal permutation of a radix-2 inverse FFT of length n."""
    if n < 2 or n & (n - 1):
        raise ValueError(f"n must be a power of two, got {n}")
    bits = n.bit_length() - 1
    rev = np.array([int(format(i, f"0{bits}b")[::-1], 2) for i in range(n)], np.int64)
    return np.exp(2j * np.pi * np.arange(n // 2) / n), rev


@numba.njit(**JIT)
def _inverse_fft(a: np.ndarray, twiddle: np.ndarray) -> None:
    """Unnormalised inverse FFT in place, a[x] <- sum_k A[k] exp(+2 pi i k x / n), iterative radix-2, where a holds
    A in bit-reversed order (the caller scatters it so: `fft_plan`'s permutation)."""
    n = a.shape[0]
    size = 2
    while size <= n:
        half, step = size // 2, n // size
        for start in range(0, n, size):
            u, v = a[start], a[start + half]  # k = 0: the twiddle is 1
            a[start], a[start + half] = u + v, u - v
            for k in range(1, half):
                u, v = a[start + k], a[start + k + half] * twiddle[k * step]
                a[start + k] = u + v
                a[start + k + half] = u - v
        size *= 2


@numba.njit(**JIT)
def heads_from_spectra_numba(spectra: np.ndarray, twiddle: np.ndarray, rev: np.ndarray, out: np.ndarray) -> None:
    """`heads_from_spectra` without numpy (no GIL): (B, C, N, N//2+1) half-plane spectra -> out (B, C, N, N).

    numpy's irfft2 order: a complex inverse FFT of each kx column over ky, then the real
    inverse FFT of each row over kx, of which the Hermitian half is stored (the imaginary
    parts of the kx = 0 and N/2 bins are dropped, as pocketfft's c2r does). Two rows at
    once: row y1 + i row y2 extended Hermitian in kx gives row y1 as the real part and
    row y2 as the imaginary part of one complex inverse FFT. Unnormalised (= irfft2 x N^2).
    """
    n, half = spectra.shape[2], spectra.shape[3]
    column = np.empty(n, np.complex128)
    row = np.empty(n, np.complex128)
    mixed = np.empty((n, half), np.complex128)
    for b in range(spectra.shape[0]):
        for c in range(spectra.shape[1]):
            for kx in range(half):
                for ky in range(n):
                    column[rev[ky]] = spectra[b, c, ky, kx]
                _inverse_fft(column, twiddle)
                for y in range(n):
                    mixed[y, kx] = column[y]
            for y in range(0, n, 2):
                for kx in range(half):
                    p, q = mixed[y, kx], mixed[y + 1, kx]
                    if kx == 0 or kx == n // 2:
                        p, q = p.real + 0j, q.real + 0j
                    row[rev[kx]] = p + 1j * q
                    if 0 < kx < n - kx:
                        row[rev[n - kx]] = np.conj(p) + 1j * np.conj(q)
                _inverse_fft(row, twiddle)
                for x in range(n):
                    out[b, c, y, x] = row[x].real
                    out[b, c, y + 1, x] = row[x].imag


# --- the locked controller's actuators -------------------------------------------------------------------------------
@numba.njit(**JIT)
def leg_driver_step(length: np.ndarray, target: np.ndarray, dt: float, hp: np.ndarray) -> None:
    """`step_leg_drivers` in place on the drivers' lengths (3,): stroke clip, first-order lag, speed limit."""
    alpha = -np.expm1(-dt / hp[DRIVER_TAU])
    max_step = hp[MAX_LEG_SPEED] * dt
    for i in range(3):
        goal = min(max(target[i], hp[LEG_MIN]), hp[LEG_MAX])
        step = min(max(alpha * (goal - length[i]), -max_step), max_step)
        length[i] = length[i] + step


@numba.njit(**JIT)
def position_hold(integral: np.ndarray, pos: np.ndarray, vel: np.ndarray, quat: np.ndarray, omega_body: np.ndarray,
                  dt: float, hp: np.ndarray) -> np.ndarray:
    """`position_hold` + `allocate_thrust` + the thrust clip, on the true hull state: thrusts (4,); integral in place.

    heading = the yaw of `quat` (what ours' compass reads, less its noise); yaw rate = omega_body[2] (ours: the gyro).
    """
    vx, vy = -hp[POS_GAIN] * pos[0], -hp[POS_GAIN] * pos[1]
    scale = min(1.0, hp[MAX_SPEED] / (np.sqrt(vx * vx + vy * vy) + 1e-6))
    ex, ey = vx * scale - vel[0], vy * scale - vel[1]
    lim = hp[MAX_INTEGRAL]
    integral[0] = min(max(integral[0] + dt * hp[VEL_INT_GAIN] * ex, -lim), lim)
    integral[1] = min(max(integral[1] + dt * hp[VEL_INT_GAIN] * ey, -lim), lim)
    fwx, fwy = hp[VEL_GAIN] * ex + integral[0], hp[VEL_GAIN] * ey + integral[1]
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    heading = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    c, s = np.cos(heading), np.sin(heading)
    fx, fy = c * fwx + s * fwy, -s * fwx + c * fwy
    err = np.arctan2(np.sin(-heading), np.cos(-heading))
    rate_set = min(max(hp[HEADING_GAIN] * err, -hp[MAX_YAW_RATE]), hp[MAX_YAW_RATE])
    mz = hp[YAW_RATE_GAIN] * (rate_set - omega_body[2])
    ax, ay, tmax = hp[ARM_X], hp[ARM_Y], hp[THRUST_MAX]
    thrust = 0.5 * np.array([fy + 0.5 * mz / ax, fy - 0.5 * mz / ax, fx - 0.5 * mz / ay, fx + 0.5 * mz / ay])
    for i in range(4):
        thrust[i] = min(max(thrust[i], -tmax), tmax)
    return thrust


# --- one physics step's inputs, and whole control steps in compiled code ---------------------------------------------
@numba.njit(**JIT)
def prepare_substep(qpos, qvel, ctrl, xfrc, hull_id, legs, leg_target, thrust, heads, tile, wind_xy,
                    vertices, faces, params, hp, dt) -> None:
    """What precedes each `mj_step`: the leg drivers, then the hull wrench from the current pose, into ctrl and xfrc.

    Arrays are views of one MjData (xfrc (nbody, 6)); the hull's free joint is qpos[0:7], qvel[0:6].
    """
    leg_driver_step(legs, leg_target, dt, hp)
    ctrl[:4] = thrust
    ctrl[4:7] = legs
    xfrc[hull_id] = hull_wrench(vertices, faces, heads, tile, params, qpos[0:3], qpos[3:7], qvel[0:3], qvel[3:6],
                                wind_xy)


@intrinsic
def _f64_array_at(typingctx, address):
    """A float64 pointer from an integer address (an MjData array's `.ctypes.data`), for `numba.carray`."""
    sig = types.CPointer(types.float64)(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return sig, codegen


@intrinsic
def _call_mj_step(typingctx, function, model, data):
    """mj_step(model, data) through the C function's address: void (const mjModel*, mjData*)."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        pointer = ir.IntType(8).as_pointer()
        fn = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [pointer, pointer]).as_pointer())
        builder.call(fn, [builder.inttoptr(args[1], pointer), builder.inttoptr(args[2], pointer)])
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(**JIT)
def control_steps(mj_step, model, addresses, sizes, hull_id, legs, integral, leg_target, heads, tiles, wind_xy,
                  vertices, faces, params, hp, dt, substeps, control_dt) -> None:
    """One control step of a chunk of B vessels: position hold, then `substeps` x (`prepare_substep`, mj_step).

    mj_step: the C function's address (`mj_step_address`); model: the MjModel's `_address`;
    addresses (B, 5) int64: each MjData's `_address` and its qpos, qvel, ctrl, xfrc_applied
    `.ctypes.data`; sizes (nq, nv, nu, nbody). legs (B, 3), integral (B, 2) the drivers' and
    hold's state, in place; heads (B, C, N, N), tiles (B,), wind_xy (B, 2).
    """
    nq, nv, nu, nbody = sizes[0], sizes[1], sizes[2], sizes[3]
    for b in range(addresses.shape[0]):
        qpos = numba.carray(_f64_array_at(addresses[b, 1]), (nq,))
        qvel = numba.carray(_f64_array_at(addresses[b, 2]), (nv,))
        ctrl = numba.carray(_f64_array_at(addresses[b, 3]), (nu,))
        xfrc = numba.carray(_f64_array_at(addresses[b, 4]), (nbody, 6))
        thrust = position_hold(integral[b], qpos[0:3], qvel[0:3], qpos[3:7], qvel[3:6], control_dt, hp)
        for _ in range(substeps):
            prepare_substep(qpos, qvel, ctrl, xfrc, hull_id, legs[b], leg_target, thrust, heads[b], tiles[b],
                            wind_xy[b], vertices, faces, params, hp, dt)
            _call_mj_step(mj_step, model, addresses[b, 0])


@numba.njit(**JIT)
def run_chunk(steps, time, control_dt, period, h0, h0_neg_conj, cycles, decay, twiddle, rev, spectra, heads,
              mj_step, model, addresses, sizes, hull_id, legs, integral, leg_target, tiles, wind_xy, vertices, faces,
              params, hp, dt, substeps) -> None:
    """`steps` control steps of a chunk of vessels, all in compiled code (one call, no GIL, a thread's whole run).

    Each control step: the wave heads at its middle (`wave_spectra`, `heads_from_spectra_numba`
    into the buffers spectra (B, C, N, N//2+1) and heads (B, C, N, N)), then `control_steps`.
    time: the simulated time at the first step, s, wrapped into the repeat period `period`.
    """
    for k in range(steps):
        t = (time + k * control_dt) % period + 0.5 * control_dt
        wave_spectra(h0, h0_neg_conj, cycles, decay, (t % period) / period, spectra)
        heads_from_spectra_numba(spectra, twiddle, rev, heads)
        control_steps(mj_step, model, addresses, sizes, hull_id, legs, integral, leg_target, heads, tiles, wind_xy,
                      vertices, faces, params, hp, dt, substeps, control_dt)


def mujoco_library() -> str:
    """The libmujoco shared library the `mujoco` package loaded (its wheel ships it beside the bindings)."""
    folder = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        found = sorted(glob.glob(os.path.join(folder, pattern)))
        if found:
            return found[0]
    raise FileNotFoundError(f"no libmujoco in {folder}")


def mj_step_address() -> int:
    """The address of libmujoco's `mj_step` (the same library, so the same function, the Python binding calls)."""
    return ctypes.cast(ctypes.CDLL(mujoco_library()).mj_step, ctypes.c_void_p).value


def data_addresses(datas: list) -> np.ndarray:
    """(B, 5) int64 of `control_steps`: each MjData's address and those of its qpos, qvel, ctrl, xfrc_applied."""
    return np.array([[d._address, d.qpos.ctypes.data, d.qvel.ctypes.data, d.ctrl.ctypes.data,
                      d.xfrc_applied.ctypes.data] for d in datas], np.int64)


__all__ = [
    "control_steps", "data_addresses", "run_chunk", "heads_from_spectra", "hold_params", "hull_params", "hull_wrench",
    "hydrostatic_wrench", "leg_driver_step", "mj_step_address", "position_hold", "prepare_substep", "wave_spectra",
]
