"""Wall weights: what a wall without particles adds to a particle's MPS sums.

A wall surface stands for the wall particles it replaces: the sites of the
fluid's lattice (spacing l0) beyond its plane, the first layer half a
spacing from the plane, where a wall of particles puts it. Its share of a
particle's sums (:data:`PARTS`) — the number density Σ w, the free-surface
test's Σ w r/‖r‖, the gradient's and the divergence's Σ w r/‖r‖², the
corrected gradient's Σ w r ⊗ r/‖r‖², and Σ w r, which a hydrostatic wall
pressure adds to the Laplacian — depends on the particle's signed distances
to the planes that bound the wall region and, along a plane, on where the
particle lies against the sites (every particle sits on one lattice,
(i + ½)·l0 from the origin). It is tabulated once per radius and
dimension, in units of l0, over the signed distance s (positive: the
particle is on the fluid side of the plane):

- a half-space beyond one plane (a floor, a wall, a block's face), over s
  and the particle's offset o ∈ [0, 1] from the sites along each of the
  plane's directions: the surface is as corrugated as the wall of particles
  it stands for, whose hollows hold the first fluid layer (a smooth one
  leaves still water restless: docs/results/stability.md);
- the region beyond two perpendicular planes (a quarter: a block's convex
  edge; with inclusion–exclusion, a channel's concave edge), over (s1, s2);
- in 3D the region beyond three (an octant: a block's corner; a channel's
  corner), over (s1, s2, s3).

The quarter in 3D takes the lattice as aligned on the particle along its
edge (an offset axis would make it twenty times larger); what that leaves
near a 3D edge is bounded in tests/fluid/test_wall_weight.py.

Axes of a table are the planes' normals, pointing from the fluid into the
wall, then the remaining directions in world order; a moment's components
are along them.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

#: the sums of a wall region, in the order a table holds them, with their
#: sizes in d dimensions (r in units of l0): Σ w; Σ w r/‖r‖; Σ w r/‖r‖²;
#: Σ w r ⊗ r/‖r‖² (row-major); Σ w r
PARTS = (("density", 0), ("asymmetry", 1), ("gradient", 1), ("moment", 2), ("lever", 1))


def width(dimension: int) -> int:
    """How many numbers a table holds per grid point: 1 + 3d + d²."""
    return 1 + 3 * dimension + dimension * dimension


def part(values: np.ndarray, name: str, dimension: int) -> np.ndarray:
    """The slice of ``values`` (…, width) holding one of :data:`PARTS`, shaped
    (…,), (…, d) or (…, d, d)."""
    start = 0
    for label, rank in PARTS:
        size = dimension ** rank
        if label == name:
            piece = values[..., start:start + size]
            if rank == 0:
                return piece[..., 0]
            return piece.reshape(values.shape[:-1] + (dimension,) * rank)
        start += size
    raise KeyError(name)


#: table steps in l0: fine for one plane, coarser where a table has more axes
STEP = {1: 0.01, 2: 0.025, 3: 0.1}
#: the half-space table's steps along a plane, and across it in 3D (l0), by
#: dimension: the 3D table has two offset axes
LATERAL_STEP = {2: 0.025, 3: 0.05}
PLANE_STEP_3D = 0.02


def region_sums(signed, radius: float, dimension: int, lateral=()) -> np.ndarray:
    """The wall region's sums for one particle, summed over the lattice's sites.

    Args:
        signed: the particle's signed distance (in l0) to each plane bounding
            the region (1, 2 or, in 3D, 3 planes), positive on the fluid side.
        radius: r_e in l0.
        dimension: 2 or 3.
        lateral: the particle's offset (in l0) from the sites along each of
            the remaining axes, in order (those not given 0: the lattice
            aligned on the particle); the sites lie at the integers less it.

    Returns:
        (:func:`width`,) array of the :data:`PARTS` (read them with :func:`part`),
        with axis k < len(signed) the k-th plane's normal (into the wall) and
        the rest along the planes.
    """
    signed = np.asarray(signed, dtype=np.float64)
    offsets = np.zeros(dimension - signed.shape[0])
    offsets[:len(lateral)] = lateral
    out = np.zeros(width(dimension))
    _region_sums(signed, offsets, float(radius), int(dimension), out)
    return out


@njit(cache=True)
def _region_sums(signed, lateral, radius, dimension, out):
    """Σ over the sites beyond every plane: along plane k's normal at
    s_k + 1/2, s_k + 3/2, …; along the planes at the integers less the
    ``lateral`` offsets (one per remaining axis)."""
    planes = signed.shape[0]
    reach = int(math.ceil(radius))
    first = np.empty(dimension)
    count = np.empty(dimension, dtype=np.int64)
    for k in range(dimension):
        if k < planes:
            first[k] = signed[k] + 0.5
            count[k] = max(0, int(math.ceil(radius - first[k])) + 1)
        else:
            first[k] = -reach - lateral[k - planes]
            count[k] = 2 * reach + 2
    total = 1
    for k in range(dimension):
        total *= count[k]
    r = np.empty(dimension)
    for flat in range(total):
        rest = flat
        r2 = 0.0
        for k in range(dimension):
            r[k] = first[k] + rest % count[k]
            rest //= count[k]
            r2 += r[k] * r[k]
        if r2 <= 0.0 or r2 >= radius * radius:
            continue
        length = math.sqrt(r2)
        w = radius / length - 1.0
        out[0] += w
        moment = 1 + 2 * dimension
        lever = moment + dimension * dimension
        for k in range(dimension):
            out[1 + k] += w * r[k] / length
            out[1 + dimension + k] += w * r[k] / r2
            out[lever + k] += w * r[k]
            for m in range(dimension):
                out[moment + k * dimension + m] += w * r[k] * r[m] / r2


@njit(cache=True, parallel=True)
def _tabulate(grid, planes, offsets, lateral, radius, dimension, values):
    """values[flat index] = the region's sums at the grid point, the flat
    index running over the ``planes`` signed distances (``grid``) and then
    the ``lateral`` offsets (``offsets``), the last axis fastest."""
    n, m = grid.shape[0], offsets.shape[0]
    for flat in prange(values.shape[0]):
        signed = np.empty(planes)
        shift = np.zeros(dimension - planes)
        rest = flat * 1  # a copy: the loop index itself must not change
        for k in range(lateral - 1, -1, -1):
            shift[k] = offsets[rest % m]
            rest //= m
        for k in range(planes - 1, -1, -1):
            signed[k] = grid[rest % n]
            rest //= n
        _region_sums(signed, shift, radius, dimension, values[flat])


def _cells(x, low, step, n):
    """Grid cells (int) and fractions of coordinates x (…) on a grid of n points."""
    position = np.clip((x - low) / step, 0.0, n - 1.0 - 1e-9)
    cell = np.floor(position).astype(np.int64)
    return cell, position - cell


@dataclass(frozen=True)
class WallTable:
    """The sums of one wall region on a regular grid of signed distances (and,
    for a half-space, of the offsets along it).

    Attributes:
        planes: how many planes bound the region (1, 2 or 3).
        dimension: 2 or 3.
        radius: r_e in l0.
        low: the grid's first signed distance (l0), the same on every axis.
        step: the signed distances' grid step (l0).
        lateral: how many offset axes the table has (d − 1 for a half-space, else 0).
        lateral_step: the offsets' grid step (l0), over [0, 1].
        values: (n, …, n, m, …, m, :func:`width`) sums at the grid points (one
            axis per plane, then one per offset).
    """

    planes: int
    dimension: int
    radius: float
    low: float
    step: float
    lateral: int
    lateral_step: float
    values: np.ndarray

    def __call__(self, signed, lateral=None) -> np.ndarray:
        """The sums at signed distances ``signed`` (…, planes) in l0 and offsets
        ``lateral`` (…, :attr:`lateral`) in l0 (taken modulo 1; None: 0),
        multilinear between the grid points; zero beyond r_e from any plane."""
        s = np.atleast_2d(np.asarray(signed, dtype=np.float64))
        o = np.zeros(s.shape[:-1] + (self.lateral,)) if lateral is None \
            else np.asarray(lateral, dtype=np.float64).reshape(s.shape[:-1] + (self.lateral,))
        o = o - np.floor(o)
        n, m = self.values.shape[0], self.values.shape[self.planes] if self.lateral else 1
        # a plane farther behind than the grid: whole spacings nearer leave the
        # sites within reach where they are (those skipped lie beyond r_e)
        s = np.where(s < self.low, s + np.ceil(self.low - s), s)
        outside = np.any(s >= self.radius, axis=-1)
        cells = [_cells(s[..., k], self.low, self.step, n) for k in range(self.planes)]
        cells += [_cells(o[..., k], 0.0, self.lateral_step, m) for k in range(self.lateral)]
        out = np.zeros(s.shape[:-1] + self.values.shape[-1:])
        for corner in itertools.product((0, 1), repeat=len(cells)):
            index = tuple(cell + c for (cell, _), c in zip(cells, corner))
            share = np.prod([frac if c else 1.0 - frac for (_, frac), c in zip(cells, corner)],
                            axis=0)
            out += share[..., None] * self.values[index]
        out[outside] = 0.0
        return out.reshape(np.shape(signed)[:-1] + self.values.shape[-1:]) \
            if np.ndim(signed) > 1 else out[0]


@functools.lru_cache(maxsize=32)
def wall_table(planes: int, radius: float, dimension: int, step: float | None = None
               ) -> WallTable:
    """Tabulate the sums of the region beyond ``planes`` perpendicular planes
    (once per arguments: the table is shared, and read-only).

    The grid runs from one spacing past r_e behind each plane (where the
    region covers the particle's whole reach along that axis) to r_e in front
    of it (where it is out of reach); a half-space's offsets over [0, 1].
    """
    if not 1 <= planes <= dimension:
        raise ValueError(f"planes must be 1 to {dimension} (got {planes})")
    if step is None:
        step = PLANE_STEP_3D if (planes, dimension) == (1, 3) else STEP[planes]
    lateral = dimension - 1 if planes == 1 else 0
    lateral_step = LATERAL_STEP[dimension]
    low = -(radius + 1.0)
    grid = np.arange(low, radius + step / 2, step)
    offsets = np.linspace(0.0, 1.0, int(round(1.0 / lateral_step)) + 1)
    shape = (len(grid),) * planes + (len(offsets),) * lateral + (width(dimension),)
    flat = np.zeros((math.prod(shape[:-1]), shape[-1]))
    _tabulate(grid, planes, offsets, lateral, float(radius), int(dimension), flat)
    values = np.ascontiguousarray(flat.reshape(shape))
    values.flags.writeable = False
    return WallTable(planes, dimension, radius, low, step, lateral, lateral_step, values)
