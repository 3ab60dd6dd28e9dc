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
docs/explanation/solver.md). Multiplying by −1 gives A p = b with A symmetric, diagonally
dominant and, thanks to the Dirichlet rows and κ > 0, positive definite, so
CG applies.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.sparse
import scipy.sparse.linalg
from numba import njit, prange

from .neighbors import bounds, cell_index, compact_slots
from .pointwise import CPU as at


class Csr(NamedTuple):
    """A sparse matrix in CSR: ``indptr`` (M + 1,) int64, ``cols`` int32, ``vals`` float64."""

    indptr: np.ndarray
    cols: np.ndarray
    vals: np.ndarray


class Stop(NamedTuple):
    """When CG stops: at ‖r‖₂ ≤ ``tol`` · ‖b‖₂, or after ``max_iter`` iterations."""

    tol: float
    max_iter: int


class Known(NamedTuple):
    """The particles that are not unknowns but enter their neighbours' rows:
    ``imposed`` (N,) bool, and the ``pressure`` (N,) (Pa) they impose."""

    imposed: np.ndarray
    pressure: np.ndarray


class Poisson(NamedTuple):
    """The constants of the discrete PPE.

    Attributes:
        re: the Laplacian's r_e (m).
        coef: 2d/(λ n0) (1/m²).
        shift: ρκ/Δt² (1/m²), added to the diagonal.
    """

    re: float
    coef: float
    shift: float


class Numbering(NamedTuple):
    """``row`` (N,) int32: each unknown particle's row (−1 elsewhere);
    ``particle`` (M,) int64: each row's particle."""

    row: np.ndarray
    particle: np.ndarray


class Slots(NamedTuple):
    """Rows written into fixed slots before they are compacted: row q from
    ``base[q]`` in ``cols``/``vals``, its length into ``length[q + 1]``."""

    base: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    length: np.ndarray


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
def _fill_rows(position, rows, numbering, known, poisson, source, slots, rhs, diag):
    """Each row q into its slot (room for its list row and the diagonal), the
    diagonal first."""
    start, index = rows.start, rows.index
    row, particle = numbering.row, numbering.particle
    base, cols, vals, length = slots.base, slots.cols, slots.vals, slots.length
    imposed, known_pressure = known.imposed, known.pressure
    for q in prange(particle.shape[0]):
        length[q + 1], diag[q], rhs[q] = at.fill_row_at(
            position, start, index, row, imposed, known_pressure, particle[q], q, poisson.re,
            poisson.coef, poisson.shift, source[q], cols, vals, base[q])


def assemble(position, rows, unknown, known: Known, poisson: Poisson, source):
    """Assemble A p = b in CSR.

    Args:
        position: (N, 3) positions (m) at which the PPE is posed.
        rows: the neighbour list's rows (:class:`fluid.args.Rows`).
        unknown: (N,) bool, which particles are unknowns.
        known: the particles that impose their pressure on their unknown
            neighbours (the rest are left out).
        poisson: r_e, 2d/(λ n0) and the diagonal shift ρκ/Δt².
        source: (U,) −RHS_i of the unknowns, in particle order of ``unknown``.

    Returns:
        (matrix, b, diag, particle): A as a :class:`Csr` with the diagonal
        first in each row, the right-hand side, the diagonal, and the
        particle index of each row.
    """
    row, particle = unknown_numbering(unknown)
    m = particle.shape[0]
    # one pass over the list: each row into a slot as long as its list row
    # (+ the diagonal), then copied together
    start = rows.start
    room = start[particle + 1] - start[particle] + 1
    base = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(room, out=base[1:])
    slots = Slots(base, np.empty(base[-1], dtype=np.int32), np.empty(base[-1], dtype=np.float64),
                  np.zeros(m + 1, dtype=np.int64))
    b = np.empty(m)
    diag = np.empty(m)
    _fill_rows(position, rows, Numbering(row, particle), known, poisson, source, slots, b, diag)
    indptr = np.cumsum(slots.length)
    cols = np.empty(indptr[-1], dtype=np.int32)
    vals = np.empty(indptr[-1], dtype=np.float64)
    compact_slots(slots.cols, base, indptr, cols)
    compact_slots(slots.vals, base, indptr, vals)
    return Csr(indptr, cols, vals), b, diag, particle


@njit(cache=True, parallel=True)
def _spmv_dot(matrix, x, y):
    """y = A x and return x·y (A a :class:`Csr`)."""
    indptr, cols, vals = matrix.indptr, matrix.cols, matrix.vals
    s = 0.0
    for q in prange(x.shape[0]):
        acc = at.row_product_at(indptr, cols, vals, x, q)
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
def pcg(matrix, b, inv_diag, x, stop):
    """Preconditioned conjugate gradients, in place on the warm start x.

    Args:
        matrix: A as a :class:`Csr` (symmetric positive definite).
        b: (U,) right-hand side.
        inv_diag: (U,) the preconditioner M⁻¹ as a diagonal (ones: plain CG).
        x: (U,) initial guess, overwritten with the solution.
        stop: the tolerance (‖r‖₂ ≤ tol·‖b‖₂) and the iteration cap.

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
    _spmv_dot(matrix, x, q)
    r[:] = b - q
    z = inv_diag * r
    p = z.copy()
    rz = np.dot(r, z)
    rr = np.dot(r, r)
    it = 0
    while math.sqrt(rr) > stop.tol * bnorm and it < stop.max_iter:
        pq = _spmv_dot(matrix, p, q)
        alpha = rz / pq
        rz_new, rr = _update(x, r, z, p, q, alpha, inv_diag)
        _direction(p, z, rz_new / rz)
        rz = rz_new
        it += 1
    return it, math.sqrt(rr) / bnorm


# --------------------------------------------------------------------- deflation
@njit(cache=True)
def _first_appearance(cell, n_cells):
    """Number the cells that occur in ``cell`` (M,) in order of first appearance."""
    number = np.full(n_cells, -1, dtype=np.int32)
    agg = np.empty(cell.shape[0], dtype=np.int32)
    count = 0
    for q in range(cell.shape[0]):
        c = cell[q]
        if number[c] < 0:
            number[c] = count
            count += 1
        agg[q] = number[c]
    return agg


def aggregate_rows(position: np.ndarray, particle: np.ndarray, cell: float) -> np.ndarray:
    """Group the PPE rows into subdomains: the cubic cells of edge ``cell`` (m).

    Args:
        position: (N, 3) particle positions (m).
        particle: (M,) particle index of each row.

    Returns:
        (M,) int32 subdomain of each row, numbered 0..k−1 with no empty one.
    """
    if particle.size == 0:
        return np.zeros(0, dtype=np.int32)
    rows = position[particle]
    if not np.isfinite(rows).all():
        # one subdomain: the solve goes on and the domain check names the particle
        return np.zeros(particle.size, dtype=np.int32)
    origin, top = bounds(rows)
    dims = np.floor((top - origin) / cell).astype(np.int64) + 1
    return _first_appearance(cell_index(rows, origin, cell, dims), int(np.prod(dims)))


@njit(cache=True, parallel=True)
def _coarse_rows(matrix, agg, w_cols, w_vals, w_len):
    """W = A Z, padded to A's pattern: row q holds, in its first ``w_len[q]``
    slots of A's row, the sum of A_qj over each subdomain c it touches
    (:func:`fluid.pointwise.sum_by_subdomain_at`)."""
    indptr, cols, vals = matrix.indptr, matrix.cols, matrix.vals
    for q in prange(indptr.shape[0] - 1):
        w_len[q] = at.sum_by_subdomain_at(indptr[q], indptr[q + 1], cols, vals, agg, w_cols,
                                          w_vals, indptr[q])


@njit(cache=True)
def _transpose(indptr, w_cols, w_vals, w_len, k):
    """Wᵀ in CSR (k rows) from the padded W."""
    m = indptr.shape[0] - 1
    t_ptr = np.zeros(k + 1, dtype=np.int64)
    for q in range(m):
        for s in range(indptr[q], indptr[q] + w_len[q]):
            t_ptr[w_cols[s] + 1] += 1
    for c in range(k):
        t_ptr[c + 1] += t_ptr[c]
    fill = t_ptr[:-1].copy()
    t_cols = np.empty(t_ptr[-1], dtype=np.int32)
    t_vals = np.empty(t_ptr[-1])
    for q in range(m):
        for s in range(indptr[q], indptr[q] + w_len[q]):
            c = w_cols[s]
            t_cols[fill[c]] = q
            t_vals[fill[c]] = w_vals[s]
            fill[c] += 1
    return Csr(t_ptr, t_cols, t_vals)


@njit(cache=True)
def _coarse_matrix(wt, agg, k):
    """E = Zᵀ A Z = Wᵀ Z as COO triplets (duplicates summed per row); ``wt``
    is Wᵀ as a :class:`Csr`."""
    t_ptr, t_cols, t_vals = wt.indptr, wt.cols, wt.vals
    rows = np.empty(t_cols.shape[0], dtype=np.int32)
    cols = np.empty(t_cols.shape[0], dtype=np.int32)
    vals = np.empty(t_cols.shape[0])
    n = 0
    for c in range(k):
        count = at.sum_by_subdomain_at(t_ptr[c], t_ptr[c + 1], t_cols, t_vals, agg, cols,
                                       vals, n)
        rows[n:n + count] = c
        n += count
    return rows[:n], cols[:n], vals[:n]


class LuFactors(NamedTuple):
    """SuperLU's factors Pr E Pc = L U: L (unit lower) and U in CSC, and the
    row and column permutations."""

    l_ptr: np.ndarray
    l_idx: np.ndarray
    l_val: np.ndarray
    u_ptr: np.ndarray
    u_idx: np.ndarray
    u_val: np.ndarray
    perm_r: np.ndarray
    perm_c: np.ndarray


@njit(cache=True)
def _coarse_solve(factors, g, y):
    """E⁻¹ g from the :class:`LuFactors` of E; ``y`` (k,) is scratch."""
    l_ptr, l_idx, l_val = factors.l_ptr, factors.l_idx, factors.l_val
    u_ptr, u_idx, u_val = factors.u_ptr, factors.u_idx, factors.u_val
    perm_r, perm_c = factors.perm_r, factors.perm_c
    k = g.shape[0]
    for i in range(k):
        y[perm_r[i]] = g[i]
    for j in range(k):
        yj = y[j]
        for s in range(l_ptr[j], l_ptr[j + 1]):
            i = l_idx[s]
            if i > j:
                y[i] -= l_val[s] * yj
    for j in range(k - 1, -1, -1):
        diag = 0.0
        for s in range(u_ptr[j], u_ptr[j + 1]):
            if u_idx[s] == j:
                diag = u_val[s]
        y[j] /= diag
        yj = y[j]
        for s in range(u_ptr[j], u_ptr[j + 1]):
            i = u_idx[s]
            if i < j:
                y[i] -= u_val[s] * yj
    out = np.empty(k)
    for i in range(k):
        out[i] = y[perm_c[i]]
    return out


@njit(cache=True, parallel=True)
def _csr_apply(matrix, x, y):
    """y = A x for a :class:`Csr` matrix of any shape."""
    indptr, cols, vals = matrix.indptr, matrix.cols, matrix.vals
    for q in prange(indptr.shape[0] - 1):
        y[q] = at.row_product_at(indptr, cols, vals, x, q)


@njit(cache=True)
def _restrict(agg, r, k):
    """Zᵀ r: the (k,) sums of r over each subdomain."""
    g = np.zeros(k)
    for q in range(r.shape[0]):
        g[agg[q]] += r[q]
    return g


@njit(cache=True, parallel=True)
def _prolong_add(x, e, agg, scale):
    """x += scale · Z e."""
    for q in prange(x.shape[0]):
        at.prolong_add_at(x, e, agg, scale, q)


@njit(cache=True, parallel=True)
def _deflated_direction(p, z, beta, e, agg):
    """p = β p + z − Z e."""
    for q in prange(p.shape[0]):
        at.deflated_direction_at(p, z, beta, e, agg, q)


def coarse_factors(rows, cols, vals, k: int) -> LuFactors:
    """SuperLU's :class:`LuFactors` of the coarse matrix E (k, k) given as
    COO triplets (duplicates summed)."""
    coarse = scipy.sparse.csc_matrix((vals, (rows, cols)), shape=(k, k))
    # E is symmetric positive definite: no pivoting, a symmetric ordering
    lu = scipy.sparse.linalg.splu(coarse, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                  options={"SymmetricMode": True})
    low, up = lu.L.tocsc(), lu.U.tocsc()
    return LuFactors(low.indptr, low.indices, low.data, up.indptr, up.indices, up.data,
                     lu.perm_r.astype(np.int64), lu.perm_c.astype(np.int64))


def coarse_solve(factors: LuFactors, g: np.ndarray) -> np.ndarray:
    """E⁻¹ g (k,) from the :class:`LuFactors` of E."""
    return _coarse_solve(factors, g, np.empty(g.shape[0]))


class Coarse(NamedTuple):
    """A :class:`Deflation`'s coarse space for the kernels: ``agg`` (M,) the
    subdomain of each row, ``k`` their number, ``wt`` Wᵀ = (A Z)ᵀ, and the
    ``factors`` of E = Zᵀ A Z."""

    agg: np.ndarray
    k: int
    wt: Csr
    factors: LuFactors


class Deflation:
    """The coarse space of deflated CG: one constant per subdomain.

    With Z the (M, k) indicator of the subdomains, E = Zᵀ A Z (k, k) is
    factorised once per system (SuperLU); the solve then removes the k
    smoothest error components exactly every iteration, so that CG only sees
    what varies inside a subdomain. With subdomains of a fixed size in l0 the
    iterations no longer grow with refinement (docs/results/performance.md).

    Args:
        matrix: A as a :class:`Csr` (M rows).
        agg: (M,) int32 subdomain of each row (:func:`aggregate_rows`).
    """

    def __init__(self, matrix: Csr, agg):
        m = matrix.indptr.shape[0] - 1
        k = int(agg.max()) + 1 if m else 0
        w_cols = np.empty_like(matrix.cols)
        w_vals = np.empty_like(matrix.vals)
        w_len = np.empty(m, dtype=np.int64)
        _coarse_rows(matrix, agg, w_cols, w_vals, w_len)
        #: Wᵀ = (A Z)ᵀ in CSR: Zᵀ A z in one pass over z
        wt = _transpose(matrix.indptr, w_cols, w_vals, w_len, k)
        self.coarse = Coarse(agg, k, wt, coarse_factors(*_coarse_matrix(wt, agg, k), k))

    @property
    def k(self) -> int:
        """Number of subdomains."""
        return self.coarse.k

    def solve(self, g: np.ndarray) -> np.ndarray:
        """E⁻¹ g, shape (k,)."""
        return coarse_solve(self.coarse.factors, g)


@njit(cache=True)
def _deflated_pcg(matrix, b, inv_diag, x, stop, coarse):
    n = b.shape[0]
    bnorm = math.sqrt(np.dot(b, b))
    if n == 0 or bnorm == 0.0:
        x[:] = 0.0
        return 0, 0.0
    agg, k, wt, factors = coarse.agg, coarse.k, coarse.wt, coarse.factors
    y = np.empty(k)
    g = np.empty(k)
    q = np.empty(n)
    _spmv_dot(matrix, x, q)
    _prolong_add(x, _coarse_solve(factors, _restrict(agg, b - q, k), y), agg, 1.0)
    _spmv_dot(matrix, x, q)
    r = b - q
    z = inv_diag * r
    p = z.copy()
    _csr_apply(wt, z, g)
    _prolong_add(p, _coarse_solve(factors, g, y), agg, -1.0)
    rz = np.dot(r, z)
    rr = np.dot(r, r)
    it = 0
    while math.sqrt(rr) > stop.tol * bnorm and it < stop.max_iter:
        alpha = rz / _spmv_dot(matrix, p, q)
        rz_new, rr = _update(x, r, z, p, q, alpha, inv_diag)
        _csr_apply(wt, z, g)
        _deflated_direction(p, z, rz_new / rz, _coarse_solve(factors, g, y), agg)
        rz = rz_new
        it += 1
    return it, math.sqrt(rr) / bnorm


def deflated_pcg(matrix: Csr, b, inv_diag, x, stop: Stop, deflation: Deflation):
    """Deflated Jacobi-PCG (Saad, Yeung, Erhel & Guyomarc'h 2000), in place on
    the warm start x; the same arguments and stopping rule as :func:`pcg`.

    The start is corrected so that its residual has no component in the
    coarse space; every search direction is then kept A-orthogonal to it, and
    r stays the true residual b − A x.

    Returns:
        (iterations, relative residual ‖r‖₂/‖b‖₂).
    """
    return _deflated_pcg(matrix, b, inv_diag, x, stop, deflation.coarse)
