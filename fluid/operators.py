"""MPS weight, lattice constants and particle operators (Koshizuka & Oka 1996).

With r_ij = r_j − r_i and sums over neighbours j ≠ i closer than r_e:

- weight            w(r) = r_e/r − 1 for 0 < r < r_e, else 0
- number density    n_i = Σ w_ij
- gradient          ⟨∇φ⟩_i = (d/n0) Σ (φ_j − φ̂_i) r_ij w_ij / |r_ij|²,
                    φ̂_i = min of φ over i and its neighbours; optionally
                    multiplied by the inverse moment matrix (corrected gradient)
- Laplacian         ⟨∇²φ⟩_i = (2d/(λ n0)) Σ (φ_j − φ_i) w_ij
- divergence        ⟨∇·u⟩_i = (d/n0) Σ (u_j − u_i)·r_ij w_ij / |r_ij|²

n0 and λ come from a full lattice of spacing l0 (:func:`lattice_constants`).
Every kernel runs over the CSR rows (:class:`fluid.args.Rows`) of a
:class:`fluid.neighbors.NeighborList`, takes its weight with the lattice
constants as one :class:`fluid.args.Weight`, and the kernels that look at
kinds take a per-kind mask ``use_kind`` (:func:`fluid.kinds.kind_mask`) of the
neighbours that take part. Radii are in metres.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def weight_of(r, re):
    """MPS weight w(r) = r_e/r − 1 inside r_e, 0 outside (r > 0)."""
    if r >= re:
        return 0.0
    return re / r - 1.0


@njit(cache=True, inline="always")
def offset(position, i, j):
    """r_ij = r_j − r_i as (dx, dy, dz) and |r_ij|², for rows i, j of position (N, 3)."""
    dx = position[j, 0] - position[i, 0]
    dy = position[j, 1] - position[i, 1]
    dz = position[j, 2] - position[i, 2]
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


def lattice_constants(radius: float, dimension: int) -> tuple[float, float]:
    """n0 and λ/l0² of a full square/cubic lattice for r_e = radius·l0.

    Returns:
        (n0, lam): n0 = Σ w over lattice points, lam = Σ |r|² w / Σ w in units
        of l0² (multiply by l0² for λ in m²).
    """
    reach = int(math.ceil(radius))
    n0 = 0.0
    second = 0.0
    for offset in itertools.product(range(-reach, reach + 1), repeat=dimension):
        r = math.sqrt(sum(o * o for o in offset))
        if 0 < r < radius:
            w = radius / r - 1.0
            n0 += w
            second += r * r * w
    return n0, second / n0


@njit(cache=True, parallel=True)
def number_density(position, rows, weight, out):
    """n_i = Σ_j w(|r_ij|) over every listed neighbour. position (N, 3); out (N,)."""
    start, index = rows.start, rows.index
    re = weight.re
    for i in prange(position.shape[0]):
        s = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            dx, dy, dz, r2 = offset(position, i, j)
            r = math.sqrt(r2)
            if 0.0 < r < re:
                s += weight_of(r, re)
        out[i] = s


@njit(cache=True, parallel=True)
def local_minimum(particles, rows, use_kind, phi, weight, out):
    """φ̂_i = min of φ over i and its used neighbours within r_e, for every row."""
    position, kind = particles.position, particles.kind
    start, index = rows.start, rows.index
    re = weight.re
    for i in prange(position.shape[0]):
        phi_min = phi[i]
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if not use_kind[kind[j]]:
                continue
            dx, dy, dz, r2 = offset(position, i, j)
            if 0.0 < r2 < re * re and phi[j] < phi_min:
                phi_min = phi[j]
        out[i] = phi_min


#: (wall_sum, wall_moment) of :func:`gradient` without surface walls
NO_WALL = (np.zeros((0, 3)), np.zeros((0, 3, 3)))


@njit(cache=True, parallel=True)
def gradient(particles, rows, use_kind, phi, phi_min, weight, targets, out, correction,
             wall_sum, wall_moment):
    """MPS gradient of a scalar φ (N,) at the particles ``targets`` (R,) into out (N, 3).

    φ̂ = ``phi_min`` (N,) is the local minimum (:func:`local_minimum`), which
    keeps pressure forces repulsive; pass φ itself for the plain gradient.

    ``correction`` > 0 multiplies the gradient by the inverse of the moment
    matrix C_i = (d/n0) Σ w_ij r̂_ij ⊗ r̂_ij (Khayyer & Gotoh 2011), which makes
    it exact for linear fields on any neighbourhood — but only where det C_i
    exceeds ``correction`` (C = I on a full lattice), so that the sparse,
    one-sided neighbourhoods of the free surface keep the plain form.

    ``wall_sum`` (N, 3) and ``wall_moment`` (N, 3, 3), where they have rows (pass
    :data:`NO_WALL` for none), are
    the surface walls' shares of Σ (φ_j − φ̂_i) r_ij w_ij/|r_ij|² (1/m times φ)
    and of Σ w_ij r̂_ij ⊗ r̂_ij, added before the scaling.
    """
    position, kind = particles.position, particles.kind
    start, index = rows.start, rows.index
    re = weight.re
    dim = weight.dim
    scale = dim / weight.n0
    for q in prange(targets.shape[0]):
        i = targets[q]
        gx = gy = gz = 0.0
        cxx = cxy = cxz = cyy = cyz = czz = 0.0
        if wall_sum.shape[0] > 0:
            gx, gy, gz = wall_sum[i, 0], wall_sum[i, 1], wall_sum[i, 2]
            cxx, cxy, cxz = wall_moment[i, 0, 0], wall_moment[i, 0, 1], wall_moment[i, 0, 2]
            cyy, cyz, czz = wall_moment[i, 1, 1], wall_moment[i, 1, 2], wall_moment[i, 2, 2]
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if not use_kind[kind[j]]:
                continue
            dx, dy, dz, r2 = offset(position, i, j)
            if 0.0 < r2 < re * re:
                w = weight_of(math.sqrt(r2), re) / r2
                c = (phi[j] - phi_min[i]) * w
                gx += c * dx
                gy += c * dy
                gz += c * dz
                cxx += w * dx * dx
                cxy += w * dx * dy
                cxz += w * dx * dz
                cyy += w * dy * dy
                cyz += w * dy * dz
                czz += w * dz * dz
        gx *= scale
        gy *= scale
        gz *= scale
        if correction > 0.0:
            cxx *= scale
            cxz *= scale
            czz *= scale
            if dim == 2:
                det = cxx * czz - cxz * cxz
                if det > correction:
                    gx, gz = (czz * gx - cxz * gz) / det, (cxx * gz - cxz * gx) / det
            else:
                cxy *= scale
                cyy *= scale
                cyz *= scale
                m00 = cyy * czz - cyz * cyz
                m01 = cxz * cyz - cxy * czz
                m02 = cxy * cyz - cxz * cyy
                det = cxx * m00 + cxy * m01 + cxz * m02
                if det > correction:
                    m11 = cxx * czz - cxz * cxz
                    m12 = cxy * cxz - cxx * cyz
                    m22 = cxx * cyy - cxy * cxy
                    gx, gy, gz = ((m00 * gx + m01 * gy + m02 * gz) / det,
                                  (m01 * gx + m11 * gy + m12 * gz) / det,
                                  (m02 * gx + m12 * gy + m22 * gz) / det)
        out[i, 0] = gx
        out[i, 1] = gy
        out[i, 2] = gz


@njit(cache=True, parallel=True)
def laplacian(particles, rows, use_kind, phi, weight, targets, out):
    """MPS Laplacian of a field φ (N, m) at the particles ``targets`` into out (N, m)."""
    position, kind = particles.position, particles.kind
    start, index = rows.start, rows.index
    re = weight.re
    m = phi.shape[1]
    scale = 2.0 * weight.dim / (weight.lam * weight.n0)
    for q in prange(targets.shape[0]):
        i = targets[q]
        acc = np.zeros(m)
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if not use_kind[kind[j]]:
                continue
            dx, dy, dz, r2 = offset(position, i, j)
            r = math.sqrt(r2)
            if 0.0 < r < re:
                w = weight_of(r, re)
                for c in range(m):
                    acc[c] += (phi[j, c] - phi[i, c]) * w
        for c in range(m):
            out[i, c] = scale * acc[c]


@njit(cache=True, parallel=True)
def divergence(particles, rows, use_kind, u, weight, targets, out):
    """MPS divergence of a vector field u (N, 3) at the particles ``targets`` into out (N,)."""
    position, kind = particles.position, particles.kind
    start, index = rows.start, rows.index
    re = weight.re
    scale = weight.dim / weight.n0
    for q in prange(targets.shape[0]):
        i = targets[q]
        s = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if not use_kind[kind[j]]:
                continue
            dx, dy, dz, r2 = offset(position, i, j)
            if 0.0 < r2 < re * re:
                du = ((u[j, 0] - u[i, 0]) * dx + (u[j, 1] - u[i, 1]) * dy
                      + (u[j, 2] - u[i, 2]) * dz)
                s += du * weight_of(math.sqrt(r2), re) / r2
        out[i] = scale * s
