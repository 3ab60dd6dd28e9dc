"""Cell-linked neighbour search (O(N), Numba, parallel) and a Verlet list.

Particles are binned into cubic cells of the list radius, counting-sorted by
cell (so that neighbours lie close in memory), and each particle that needs
neighbours gets a CSR row of all particles within the list radius
``r_list = r_e,max + skin``. Kernels compute actual distances and skip pairs
beyond their own r_e, so one list serves every operator until some particle has
moved half the skin.

Rows are built only where they are used: DUMMY particles never need their own
neighbours, and WALL/BODY particles need them only when fluid is nearby (a
boundary particle with no fluid within reach is left out of the pressure solve).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from .kinds import Kind

FLUID = np.int8(Kind.FLUID)
WALL = np.int8(Kind.WALL)
DUMMY = np.int8(Kind.DUMMY)
BODY = np.int8(Kind.BODY)
INFLOW = np.int8(Kind.INFLOW)


@dataclass
class CellGrid:
    """Particles binned into cubic cells.

    Attributes:
        origin: lower corner of the grid (m), shape (3,).
        size: cell edge (m).
        dims: cells per axis, shape (3,), int64.
        cell_start: CSR offsets of particles per cell, shape (C + 1,); the
            particles of cell c are ``order[cell_start[c]:cell_start[c + 1]]``.
        order: particle indices sorted by cell, shape (N,).
        fluid_count: FLUID and INFLOW particles per cell, shape (C,).
    """

    origin: np.ndarray
    size: float
    dims: np.ndarray
    cell_start: np.ndarray
    order: np.ndarray
    fluid_count: np.ndarray


@dataclass
class NeighborList:
    """Verlet neighbour list in CSR form.

    Attributes:
        start: row offsets, shape (N + 1,), int64.
        index: neighbour indices, shape (start[-1],), int32.
        radius: list radius (m) including the skin.
    """

    start: np.ndarray
    index: np.ndarray
    radius: float


@njit(cache=True)
def _cell_coords(position, origin, size, dims):
    n = position.shape[0]
    cell = np.empty(n, dtype=np.int64)
    for i in range(n):
        cx = min(max(int((position[i, 0] - origin[0]) / size), 0), dims[0] - 1)
        cy = min(max(int((position[i, 1] - origin[1]) / size), 0), dims[1] - 1)
        cz = min(max(int((position[i, 2] - origin[2]) / size), 0), dims[2] - 1)
        cell[i] = (cx * dims[1] + cy) * dims[2] + cz
    return cell


@njit(cache=True)
def _counting_sort(cell, n_cells, kind):
    """Stable counting sort of particles by cell; also counts fluid per cell."""
    n = cell.shape[0]
    count = np.zeros(n_cells + 1, dtype=np.int64)
    fluid = np.zeros(n_cells, dtype=np.int32)
    for i in range(n):
        count[cell[i] + 1] += 1
        if kind[i] == FLUID or kind[i] == INFLOW:
            fluid[cell[i]] += 1
    for c in range(n_cells):
        count[c + 1] += count[c]
    fill = count[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    return count, order, fluid


def bin_particles(position: np.ndarray, kind: np.ndarray, cell_size: float) -> CellGrid:
    """Bin particles (N, 3) into cells of edge ``cell_size`` (m)."""
    lo = position.min(axis=0) - 1e-9
    hi = position.max(axis=0) + 1e-9
    dims = np.maximum(np.ceil((hi - lo) / cell_size).astype(np.int64), 1)
    cell = _cell_coords(position, lo, cell_size, dims)
    n_cells = int(np.prod(dims))
    cell_start, order, fluid = _counting_sort(cell, n_cells, kind)
    return CellGrid(lo, cell_size, dims, cell_start, order, fluid)


@njit(cache=True, inline="always")
def _needs_row(i, kind, cx, cy, cz, dims, fluid_count):
    """Whether particle i needs its own neighbours (see module docstring)."""
    k = kind[i]
    if k == DUMMY or k == INFLOW:
        return False
    if k == FLUID:
        return True
    for ax in range(max(cx - 1, 0), min(cx + 2, dims[0])):
        for ay in range(max(cy - 1, 0), min(cy + 2, dims[1])):
            for az in range(max(cz - 1, 0), min(cz + 2, dims[2])):
                if fluid_count[(ax * dims[1] + ay) * dims[2] + az] > 0:
                    return True
    return False


@njit(cache=True, parallel=True)
def _scan_cells(position, kind, origin, size, dims, cell_start, order, fluid_count,
                radius2, start, index, fill):
    """Count (fill=False) or write (fill=True) the neighbours of every particle."""
    n = position.shape[0]
    for i in prange(n):
        cx = min(max(int((position[i, 0] - origin[0]) / size), 0), dims[0] - 1)
        cy = min(max(int((position[i, 1] - origin[1]) / size), 0), dims[1] - 1)
        cz = min(max(int((position[i, 2] - origin[2]) / size), 0), dims[2] - 1)
        if not _needs_row(i, kind, cx, cy, cz, dims, fluid_count):
            if not fill:
                start[i + 1] = 0
            continue
        xi = position[i, 0]
        yi = position[i, 1]
        zi = position[i, 2]
        m = start[i] if fill else 0
        for ax in range(max(cx - 1, 0), min(cx + 2, dims[0])):
            for ay in range(max(cy - 1, 0), min(cy + 2, dims[1])):
                base = (ax * dims[1] + ay) * dims[2]
                c0 = base + max(cz - 1, 0)
                c1 = base + min(cz + 2, dims[2])
                for s in range(cell_start[c0], cell_start[c1]):
                    j = order[s]
                    if j == i:
                        continue
                    dx = position[j, 0] - xi
                    dy = position[j, 1] - yi
                    dz = position[j, 2] - zi
                    if dx * dx + dy * dy + dz * dz < radius2:
                        if fill:
                            index[m] = j
                        m += 1
        if not fill:
            start[i + 1] = m


def neighbor_list(position: np.ndarray, kind: np.ndarray, radius: float,
                  grid: CellGrid | None = None) -> NeighborList:
    """All pairs closer than ``radius`` (m) for the particles that need them.

    Args:
        position: (N, 3) positions (m).
        kind: (N,) int8 :class:`fluid.Kind` values.
        radius: list radius (m).
        grid: a binning of these positions with cell size ≥ radius; made here
            when not given.
    """
    if grid is None or grid.size < radius:
        grid = bin_particles(position, kind, radius)
    n = position.shape[0]
    start = np.zeros(n + 1, dtype=np.int64)
    dummy = np.empty(0, dtype=np.int32)
    args = (position, kind, grid.origin, grid.size, grid.dims, grid.cell_start, grid.order,
            grid.fluid_count, radius * radius)
    _scan_cells(*args, start, dummy, False)
    np.cumsum(start, out=start)
    index = np.empty(start[-1], dtype=np.int32)
    _scan_cells(*args, start, index, True)
    return NeighborList(start, index, radius)


@njit(cache=True, parallel=True)
def max_displacement(position, reference):
    """Largest |position − reference| over all particles (m); both (N, 3)."""
    n = position.shape[0]
    best = np.zeros(n)
    for i in prange(n):
        dx = position[i, 0] - reference[i, 0]
        dy = position[i, 1] - reference[i, 1]
        dz = position[i, 2] - reference[i, 2]
        best[i] = dx * dx + dy * dy + dz * dz
    return np.sqrt(best.max()) if n > 0 else 0.0
