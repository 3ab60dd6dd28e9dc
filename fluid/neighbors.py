"""Cell-linked neighbour search (O(N), Numba, parallel) and a Verlet list.

Particles are binned into cubic cells of half the list radius, counting-sorted by
cell (so that neighbours lie close in memory), and each particle that needs
neighbours gets a CSR row of all particles within the list radius
``r_list = r_e,max + skin``. Kernels compute actual distances and skip pairs
beyond their own r_e, so one list serves every operator until some particle has
moved half the skin.

Rows are built only where they are used, by the row rule of each kind (the
boundary parts' :class:`fluid.boundaries.KindTable`): DUMMY, INFLOW and
dormant particles never get their own neighbours, FLUID always, and WALL/BODY
only when an awake particle of a water kind (FLUID, INFLOW) lies in their cell
of edge r_list or one of its 26 neighbours. That test is made on cells of the
list radius, not on the finer scan cells, because a row decides a boundary
particle's role in the PPE (:func:`fluid.kernels.classify`: without one it
imposes p = 0, with one and no water within r_e it is left out): the physics
must not depend on how the search is binned.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .args import Rows
from .pointwise import CPU as at

#: cells per list radius of the binning: a particle scans (2·2 + 1)³ cells of
#: r/2, a volume of 15.6 r³ instead of the 27 r³ of cells of edge r
CELLS_PER_RADIUS = 2


class CellGrid(NamedTuple):
    """Particles binned into cubic cells of half the list radius.

    Attributes:
        origin: lower corner of the grid (m), shape (3,).
        radius: the list radius (m) the grid serves.
        size: cell edge (m), ``radius / CELLS_PER_RADIUS``.
        dims: cells per axis, shape (3,), int64.
        cell_start: CSR offsets of particles per cell, shape (C + 1,); the
            particles of cell c are ``order[cell_start[c]:cell_start[c + 1]]``.
        order: particle indices sorted by cell, shape (N,).
        coarse_dims: cells of edge ``radius`` per axis, shape (3,), int64.
        water_near: (C_coarse,) bool, whether an awake particle of a water
            kind (FLUID, INFLOW) lies in the coarse cell or one of its 26
            neighbours: the boundary particles of such a cell get their own
            neighbour row.
        awake: (N,) bool, the particles that may get a row (a dormant one
            is only ever a neighbour).
    """

    origin: np.ndarray
    radius: float
    size: float
    dims: np.ndarray
    cell_start: np.ndarray
    order: np.ndarray
    coarse_dims: np.ndarray
    water_near: np.ndarray
    awake: np.ndarray


@dataclass
class NeighborList:
    """Verlet neighbour list in CSR form.

    Attributes:
        start: row offsets, shape (N + 1,), int64.
        index: neighbour indices, shape (start[-1],), int32.
        radius: list radius (m) including the skin.
        capacity: the row slots of the one-scan search (0: none, two scans).
        overflow: rows that held more neighbours than ``capacity`` (the
            search then counted and filled in two scans); 0 without capacity.
        near: the same rows cut to a shorter radius (:func:`fluid.neighbors.cut`), for the
            operators of the smaller r_e; None when there is none.
    """

    start: np.ndarray
    index: np.ndarray
    radius: float
    capacity: int = 0
    overflow: int = 0
    near: "NeighborList | None" = None

    def within(self) -> "NeighborList":
        """The list for the operators of the smaller r_e: ``near``, or this one."""
        return self if self.near is None else self.near

    @property
    def rows(self) -> Rows:
        """The CSR rows for the kernels."""
        return Rows(self.start, self.index)


@njit(cache=True)
def cell_index(position, origin, size, dims):
    """(N,) int64 cell of each particle in the grid ``dims`` of edge ``size`` (m)
    from ``origin`` (positions outside are clamped to the edge cells)."""
    n = position.shape[0]
    cell = np.empty(n, dtype=np.int64)
    for i in range(n):
        cell[i] = at.cell_of(position, i, origin, size, dims)[3]
    return cell


@njit(cache=True)
def _counting_sort(cell, n_cells):
    """Stable counting sort of particles by cell: (cell_start, order)."""
    n = cell.shape[0]
    count = np.zeros(n_cells + 1, dtype=np.int64)
    for i in range(n):
        count[cell[i] + 1] += 1
    for c in range(n_cells):
        count[c + 1] += count[c]
    fill = count[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    return count, order


@njit(cache=True, parallel=True)
def dilate(marked, dims):
    """(C,) bool: the cells of the grid ``dims`` (3,) that are marked or have a
    marked one among their 26 neighbours."""
    near = np.empty(marked.shape[0], dtype=np.bool_)
    for c in prange(marked.shape[0]):
        near[c] = at.dilated_at(marked, dims, c)
    return near


@njit(cache=True)
def _water_near(cell, kind, awake, water, dims):
    """Whether each cell or one of its 26 neighbours holds an awake particle of
    a ``water`` kind ((K,) bool)."""
    wet = np.zeros(dims[0] * dims[1] * dims[2], dtype=np.bool_)
    for i in range(cell.shape[0]):
        if awake[i] and water[kind[i]]:
            wet[cell[i]] = True
    return dilate(wet, dims)


@njit(cache=True)
def bounds(position):
    """(lower, upper) corner of the particles' bounding box, each (3,)."""
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for i in range(position.shape[0]):
        for a in range(3):
            lo[a] = min(lo[a], position[i, a])
            hi[a] = max(hi[a], position[i, a])
    return lo, hi


def bin_particles(position: np.ndarray, kind: np.ndarray, radius: float, water: np.ndarray,
                  awake: np.ndarray | None = None) -> CellGrid:
    """Bin particles (N, 3) for a neighbour list of ``radius`` (m); ``water``
    (K,) bool says which kinds count as water (:class:`fluid.boundaries.KindTable`),
    ``awake`` (N,) bool (default all) which particles take part (dormancy)."""
    if awake is None:
        awake = np.ones(position.shape[0], dtype=np.bool_)
    lo, hi = bounds(position)
    lo -= 1e-9
    hi += 1e-9
    size = radius / CELLS_PER_RADIUS
    dims = np.maximum(np.ceil((hi - lo) / size).astype(np.int64), 1)
    cell_start, order = _counting_sort(cell_index(position, lo, size, dims), int(np.prod(dims)))
    coarse_dims = np.maximum(np.ceil((hi - lo) / radius).astype(np.int64), 1)
    near = _water_near(cell_index(position, lo, radius, coarse_dims), kind, awake, water,
                       coarse_dims)
    return CellGrid(lo, radius, size, dims, cell_start, order, coarse_dims, near, awake)


@njit(cache=True, parallel=True)
def _rows_needed(position, kind, grid, row_rule):
    """(N,) bool: which particles get a row (see module docstring); ``row_rule``
    (K,) int8 is the kind table's ``row``."""
    awake, origin, radius = grid.awake, grid.origin, grid.radius
    coarse_dims, water_near = grid.coarse_dims, grid.water_near
    need = np.empty(position.shape[0], dtype=np.bool_)
    for i in prange(position.shape[0]):
        need[i] = at.needs_row_at(position, kind, awake, row_rule, i, origin, radius, coarse_dims,
                                  water_near)
    return need


@njit(cache=True, parallel=True)
def _scan_cells(position, need, grid, base, limit, out, count):
    """The neighbours within ``grid.radius`` of every particle that needs a
    row: the first ``limit`` into ``out[base[i]:]``, and how many there are
    into ``count[i]``."""
    origin, size, dims = grid.origin, grid.size, grid.dims
    cell_start, order = grid.cell_start, grid.order
    radius2 = grid.radius * grid.radius
    for i in prange(position.shape[0]):
        count[i] = 0 if not need[i] else at.scan_cells_at(
            position, i, origin, size, dims, cell_start, order, radius2, CELLS_PER_RADIUS, out,
            base[i], limit)


@njit(cache=True, parallel=True)
def compact_slots(buf, base, start, out):
    """Copy row i from its slot ``buf[base[i]:]`` to ``out[start[i]:start[i + 1]]``:
    rows written into fixed slots, made one CSR array."""
    for i in prange(start.shape[0] - 1):
        b = base[i]
        for k in range(start[i + 1] - start[i]):
            out[start[i] + k] = buf[b + k]


def neighbor_list(position: np.ndarray, kind: np.ndarray, radius: float, table,
                  grid: CellGrid | None = None, awake: np.ndarray | None = None,
                  capacity: int = 0, near_radius: float | None = None) -> NeighborList:
    """All pairs closer than ``radius`` (m) for the particles that need them.

    Args:
        position: (N, 3) positions (m).
        kind: (N,) int8 :class:`fluid.Kind` values.
        radius: list radius (m).
        table: the :class:`fluid.boundaries.KindTable` (which kinds get rows,
            which count as water).
        grid: a binning of these positions for this radius and ``awake``
            (:func:`bin_particles`); made here when not given.
        awake: (N,) bool, the particles that may get rows (default all).
        capacity: neighbours a row is expected to hold at most. With it the
            cells are scanned once, into slots of that size; a row that holds
            more (compressed fluid) makes the search count and fill in two
            scans instead, as it does without it (the list says how many rows
            overflowed). The list is the same.
        near_radius: also cut the list to this radius (m) into ``near``
            (:func:`cut`), for the operators of a smaller r_e.
    """
    if grid is None or grid.radius != radius:
        grid = bin_particles(position, kind, radius, table.water, awake)
    n = position.shape[0]
    need = _rows_needed(position, kind, grid, table.row)
    count = np.empty(n, dtype=np.int64)
    start = np.zeros(n + 1, dtype=np.int64)
    overflow = 0
    if capacity > 0:
        base = (np.cumsum(need) - 1) * capacity
        buf = np.empty(int(need.sum()) * capacity, dtype=np.int32)
        _scan_cells(position, need, grid, base, capacity, buf, count)
        np.cumsum(count, out=start[1:])
        if n and count.max() > capacity:
            overflow = int(np.count_nonzero(count > capacity))
    fits = capacity > 0 and overflow == 0
    if capacity <= 0:
        _scan_cells(position, need, grid, start[:-1], 0, np.empty(0, dtype=np.int32), count)
        np.cumsum(count, out=start[1:])
    index = np.empty(start[-1], dtype=np.int32)
    if fits:
        compact_slots(buf, base, start, index)
    else:
        _scan_cells(position, need, grid, start[:-1], np.iinfo(np.int64).max, index, count)
    nl = NeighborList(start, index, radius, max(capacity, 0), overflow)
    if near_radius is not None:
        nl.near = cut(nl, position, near_radius)
    return nl


@njit(cache=True, parallel=True)
def _cut_rows(position, rows, radius2, base, limit, out, count):
    """The entries of each row closer than √radius2: the first ``limit`` into
    ``out[base[i]:]``, how many into ``count[i]``."""
    start, index = rows.start, rows.index
    for i in prange(start.shape[0] - 1):
        count[i] = at.cut_row_at(position, start, index, i, radius2, out, base[i], limit)


def cut(nl: NeighborList, position: np.ndarray, radius: float) -> NeighborList:
    """The entries of ``nl`` closer than ``radius`` (m) at ``position`` (the
    positions ``nl`` was built at, so that it stays valid as long as ``nl``):
    the same rows, in the same order. Operators of a smaller r_e than the
    list's (number density, gradient, collisions when the Laplacian reaches
    further) walk it instead of the whole list."""
    n = nl.start.shape[0] - 1
    count = np.empty(n, dtype=np.int64)
    _cut_rows(position, nl.rows, radius * radius, nl.start[:-1], 0, np.empty(0, dtype=np.int32),
              count)
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(count, out=start[1:])
    index = np.empty(start[-1], dtype=np.int32)
    _cut_rows(position, nl.rows, radius * radius, start[:-1], np.iinfo(np.int64).max, index,
              count)
    return NeighborList(start, index, radius)


@njit(cache=True, parallel=True)
def max_displacement(position, reference):
    """Largest |position − reference| over all particles (m); both (N, 3)."""
    n = position.shape[0]
    best = np.zeros(n)
    for i in prange(n):
        best[i] = at.displacement2_at(position, reference, i)
    return np.sqrt(best.max()) if n > 0 else 0.0
