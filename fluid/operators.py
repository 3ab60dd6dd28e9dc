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

from .pointwise import CPU as at


#: the weight and the pair offset, for the kernels of other modules that walk rows
weight_of = at.weight_of
offset = at.offset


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
    for i in prange(position.shape[0]):
        out[i] = at.number_density_at(position, start, index, i, weight.re)


@njit(cache=True, parallel=True)
def local_minimum(particles, rows, use_kind, phi, weight, out):
    """φ̂_i = min of φ over i and its used neighbours within r_e, for every row."""
    position, kind = particles.position, particles.kind
    start, index = rows.start, rows.index
    for i in prange(position.shape[0]):
        out[i] = at.local_minimum_at(position, kind, start, index, use_kind, phi, i, weight.re)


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
    scale = weight.dim / weight.n0
    for q in prange(targets.shape[0]):
        i = targets[q]
        gx, gy, gz, cxx, cxy, cxz, cyy, cyz, czz = at.gradient_sums_at(
            position, kind, start, index, use_kind, phi, phi_min[i], i, weight.re, wall_sum,
            wall_moment)
        out[i, 0], out[i, 1], out[i, 2] = at.scaled_gradient(
            gx, gy, gz, cxx, cxy, cxz, cyy, cyz, czz, scale, weight.dim, correction)


@njit(cache=True, parallel=True)
def laplacian(particles, rows, use_kind, phi, weight, targets, out):
    """MPS Laplacian of a vector field φ (N, 3) at the particles ``targets`` into out (N, 3)."""
    position, kind = particles.position, particles.kind
    start, index = rows.start, rows.index
    scale = 2.0 * weight.dim / (weight.lam * weight.n0)
    for q in prange(targets.shape[0]):
        i = targets[q]
        ax, ay, az = at.laplacian_at(position, kind, start, index, use_kind, phi, i, weight.re)
        out[i, 0] = scale * ax
        out[i, 1] = scale * ay
        out[i, 2] = scale * az


@njit(cache=True, parallel=True)
def divergence(particles, rows, use_kind, u, weight, targets, out):
    """MPS divergence of a vector field u (N, 3) at the particles ``targets`` into out (N,)."""
    position, kind = particles.position, particles.kind
    start, index = rows.start, rows.index
    scale = weight.dim / weight.n0
    for q in prange(targets.shape[0]):
        i = targets[q]
        out[i] = scale * at.divergence_at(position, kind, start, index, use_kind, u, i, weight.re)
