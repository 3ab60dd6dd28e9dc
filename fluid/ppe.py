"""The pressure Poisson equation: CSR assembly and preconditioned CG (Numba).

Discretised as in Koshizuka & Oka (1996) with a compressibility term on the
diagonal (MPS-Basic):

    (2d/(λ n0)) Σ_j (p_j − p_i) w_ij − (ρ κ/Δt²) p_i = RHS_i

over the unknown particles (non-surface FLUID, WALL, BODY). Neighbours whose
pressure is imposed (free-surface FLUID and boundary particles: 0; INFLOW:
hydrostatic) move to the right-hand side. DUMMY particles, and WALL/BODY
particles too far from any fluid to be unknowns, do not take part: as p = 0
they would drain the pressure out through the wall (in 3D at r_e = 2.1 l0 the
first step of still water kept a quarter of the hydrostatic pressure,
docs/fluid.md). Multiplying by −1 gives A p = b with A symmetric, diagonally
dominant and, thanks to the Dirichlet rows and κ > 0, positive definite, so
CG applies.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .operators import offset, weight


@njit(cache=True)
def unknown_numbering(unknown):
    """Row number of each unknown particle (−1 elsewhere) and the row→particle map."""
    n = unknown.shape[0]
    row = np.full(n, -1, dtype=np.int32)
    count = 0
    for i in range(n):
        if unknown[i]:
            row[i] = count
            count += 1
    particle = np.empty(count, dtype=np.int64)
    for i in range(n):
        if row[i] >= 0:
            particle[row[i]] = i
    return row, particle


@njit(cache=True, parallel=True)
def _row_lengths(position, start, index, row, particle, re, length):
    for q in prange(particle.shape[0]):
        i = particle[q]
        m = 1
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if row[j] < 0:
                continue
            dx, dy, dz, r2 = offset(position, i, j)
            if 0.0 < r2 < re * re:
                m += 1
        length[q + 1] = m


@njit(cache=True, parallel=True)
def _fill_rows(position, start, index, row, particle, imposed, known_pressure, re, coef,
               shift, source, indptr, cols, vals, rhs, diag):
    for q in prange(particle.shape[0]):
        i = particle[q]
        m = indptr[q] + 1
        d = shift
        b = source[q]
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if row[j] < 0 and not imposed[j]:
                continue
            dx, dy, dz, r2 = offset(position, i, j)
            if not 0.0 < r2 < re * re:
                continue
            a = coef * weight(math.sqrt(r2), re)
            d += a
            if row[j] >= 0:
                cols[m] = row[j]
                vals[m] = -a
                m += 1
            else:
                b += a * known_pressure[j]
        cols[indptr[q]] = q
        vals[indptr[q]] = d
        diag[q] = d
        rhs[q] = b


def assemble(position, start, index, unknown, imposed, known_pressure, re, coef, shift, source):
    """Assemble A p = b in CSR.

    Args:
        position: (N, 3) positions (m) at which the PPE is posed.
        start, index: the neighbour list (CSR).
        unknown: (N,) bool, which particles are unknowns.
        imposed: (N,) bool, which other particles impose ``known_pressure`` on
            their unknown neighbours (the rest are left out).
        known_pressure: (N,) the pressure of the imposed particles (Pa).
        re: Laplacian radius (m).
        coef: 2d/(λ n0) (1/m²).
        shift: ρκ/Δt² (1/m²) added to the diagonal.
        source: (U,) −RHS_i of the unknowns, in particle order of ``unknown``.

    Returns:
        (indptr, cols, vals, b, diag, particle): the matrix in CSR with the
        diagonal first in each row, the right-hand side, the diagonal, and
        the particle index of each row.
    """
    row, particle = unknown_numbering(unknown)
    length = np.zeros(particle.shape[0] + 1, dtype=np.int64)
    _row_lengths(position, start, index, row, particle, re, length)
    indptr = np.cumsum(length)
    cols = np.empty(indptr[-1], dtype=np.int32)
    vals = np.empty(indptr[-1], dtype=np.float64)
    b = np.empty(particle.shape[0])
    diag = np.empty(particle.shape[0])
    _fill_rows(position, start, index, row, particle, imposed, known_pressure, re, coef, shift,
               source, indptr, cols, vals, b, diag)
    return indptr, cols, vals, b, diag, particle


@njit(cache=True, parallel=True)
def _spmv_dot(indptr, cols, vals, x, y):
    """y = A x and return x·y."""
    s = 0.0
    for q in prange(x.shape[0]):
        acc = 0.0
        for k in range(indptr[q], indptr[q + 1]):
            acc += vals[k] * x[cols[k]]
        y[q] = acc
        s += acc * x[q]
    return s


@njit(cache=True, parallel=True)
def _update(x, r, z, p, q, alpha, inv_diag):
    """x += αp; r −= αq; z = M⁻¹r; return (r·z, r·r)."""
    rz = 0.0
    rr = 0.0
    for k in prange(x.shape[0]):
        x[k] += alpha * p[k]
        r[k] -= alpha * q[k]
        z[k] = inv_diag[k] * r[k]
        rz += r[k] * z[k]
        rr += r[k] * r[k]
    return rz, rr


@njit(cache=True, parallel=True)
def _direction(p, z, beta):
    for k in prange(p.shape[0]):
        p[k] = z[k] + beta * p[k]


@njit(cache=True)
def pcg(indptr, cols, vals, b, inv_diag, x, tol, max_iter):
    """Preconditioned conjugate gradients, in place on the warm start x.

    Args:
        indptr, cols, vals: A in CSR (symmetric positive definite).
        b: (U,) right-hand side.
        inv_diag: (U,) the preconditioner M⁻¹ as a diagonal (ones: plain CG).
        x: (U,) initial guess, overwritten with the solution.
        tol: stop when ‖r‖₂ ≤ tol·‖b‖₂.
        max_iter: iteration cap.

    Returns:
        (iterations, relative residual ‖r‖₂/‖b‖₂).
    """
    n = b.shape[0]
    bnorm = math.sqrt(np.dot(b, b))
    if n == 0 or bnorm == 0.0:
        x[:] = 0.0
        return 0, 0.0
    r = np.empty(n)
    q = np.empty(n)
    _spmv_dot(indptr, cols, vals, x, q)
    r[:] = b - q
    z = inv_diag * r
    p = z.copy()
    rz = np.dot(r, z)
    rr = np.dot(r, r)
    it = 0
    while math.sqrt(rr) > tol * bnorm and it < max_iter:
        pq = _spmv_dot(indptr, cols, vals, p, q)
        alpha = rz / pq
        rz_new, rr = _update(x, r, z, p, q, alpha, inv_diag)
        _direction(p, z, rz_new / rz)
        rz = rz_new
        it += 1
    return it, math.sqrt(rr) / bnorm
