"""Particle geometry: fluid boxes, open-top tanks, solid boxes, and the domain.

Every particle sits at a lattice-cell centre, (i + ½)·l0 from the origin, so
that fluid, walls and bodies share one lattice: a 0.1 m film at l0 = 0.1 m is
one layer, and wall particles lie outside the wall plane. In 2D the lattice is
the x–z plane and every y is 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .kinds import Kind
from .state import ParticleState, make_state


def dummy_layers(max_radius: float) -> int:
    """DUMMY layers behind the PPE layers so that a boundary particle has a full
    neighbourhood: every lattice distance below r_e = ``max_radius``·l0."""
    return max(int(math.ceil(max_radius)) - 1, 1)


def _axes(dimension: int) -> tuple[int, ...]:
    return (0, 2) if dimension == 2 else (0, 1, 2)


def lattice_indices(lo, hi, spacing: float, dimension: int) -> list[tuple[int, int]]:
    """Per axis, the (first, last) cell index i whose centre (i + ½)·l0 lies in
    [lo, hi] (m); last < first when none does; y is (0, 0) in 2D."""
    out = []
    for axis in range(3):
        if axis == 1 and dimension == 2:
            out.append((0, 0))
            continue
        out.append((math.ceil(lo[axis] / spacing - 0.5 - 1e-9),
                    math.floor(hi[axis] / spacing - 0.5 + 1e-9)))
    return out


def lattice_count(lo, hi, spacing: float, dimension: int) -> int:
    """How many points :func:`lattice_points` gives, without making them."""
    return math.prod(max(last - first + 1, 0)
                     for first, last in lattice_indices(lo, hi, spacing, dimension))


def lattice_points(lo, hi, spacing: float, dimension: int) -> np.ndarray:
    """Cell centres (i + ½)·l0 inside the box [lo, hi] (m); shape (M, 3)."""
    ranges = []
    for axis, (first, last) in enumerate(lattice_indices(lo, hi, spacing, dimension)):
        if axis == 1 and dimension == 2:
            ranges.append(np.zeros(1))
        else:
            ranges.append((np.arange(first, last + 1) + 0.5) * spacing)
    grid = np.meshgrid(*ranges, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


def fill_box(lo, hi, spacing: float, dimension: int, velocity=(0.0, 0.0, 0.0)) -> ParticleState:
    """FLUID particles on the lattice cells inside [lo, hi], all with one velocity."""
    pos = lattice_points(lo, hi, spacing, dimension)
    vel = np.tile(np.asarray(velocity, dtype=np.float64), (pos.shape[0], 1))
    if dimension == 2:
        vel[:, 1] = 0.0
    return make_state(pos, np.full(pos.shape[0], Kind.FLUID), velocity=vel)


@dataclass(frozen=True)
class Domain:
    """Where fluid may be. A fluid particle beyond a closed face by more than
    ``leak_tolerance`` has leaked (an error); one beyond an open face, or outside
    the walls above ``wall_top``, has left and is removed.

    Attributes:
        lo, hi: the fluid region's corners (m), shape (3,) each.
        wall_top: height of the walls (m).
        closed: which faces are walls: (x_lo, x_hi, y_lo, y_hi, floor).
        leak_tolerance: how far past a closed face counts as leaked (m).
        dimension: 2 ignores the y faces.
    """

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    wall_top: float
    closed: tuple[bool, bool, bool, bool, bool]
    leak_tolerance: float
    dimension: int


def _tank_box(lo, hi, wall_height, spacing, wall_layers, max_radius, open_ends):
    """The outer corners (m) of a tank's walls around the fluid region [lo, hi]."""
    pad = (wall_layers + dummy_layers(max_radius)) * spacing
    outer_lo = np.asarray(lo, dtype=np.float64) - pad
    outer_hi = np.asarray(hi, dtype=np.float64) + pad
    outer_hi[2] = lo[2] + wall_height
    if open_ends[0]:
        outer_lo[0] = lo[0]
    if open_ends[1]:
        outer_hi[0] = hi[0]
    return outer_lo, outer_hi


def tank_count(lo, hi, wall_height: float, spacing: float, dimension: int, wall_layers: int,
               max_radius: float, open_ends: tuple[bool, bool] = (False, False)) -> int:
    """How many WALL and DUMMY particles :func:`tank` makes, without making them:
    the lattice of the outer box less that of the region inside the walls."""
    outer_lo, outer_hi = _tank_box(lo, hi, wall_height, spacing, wall_layers, max_radius,
                                   open_ends)
    inner_lo = np.maximum(np.asarray(lo, dtype=np.float64), outer_lo)
    inner_hi = np.array([hi[0], hi[1], outer_hi[2]], dtype=np.float64)
    inner_hi = np.minimum(inner_hi, outer_hi)
    return (lattice_count(outer_lo, outer_hi, spacing, dimension)
            - lattice_count(inner_lo, inner_hi, spacing, dimension))


def tank(lo, hi, wall_height: float, spacing: float, dimension: int, wall_layers: int,
         max_radius: float, open_ends: tuple[bool, bool] = (False, False)
         ) -> tuple[ParticleState, Domain]:
    """An open-top tank around the fluid region [lo, hi] (floor at lo[2]).

    Args:
        lo, hi: the inner corners (m); hi[2] is ignored (the walls are
            ``wall_height`` tall above lo[2]).
        wall_height: wall height above the floor (m).
        spacing: l0 (m).
        dimension: 2 or 3.
        wall_layers: WALL layers (PPE unknowns) next to the fluid.
        max_radius: the largest r_e in l0; sets the DUMMY layers behind.
        open_ends: whether the x_lo / x_hi ends have no end wall (inflow,
            outflow); the floor and side walls still span the region.

    Returns:
        The WALL and DUMMY particles, and the :class:`Domain` of the fluid.
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    outer_lo, outer_hi = _tank_box(lo, hi, wall_height, spacing, wall_layers, max_radius,
                                   open_ends)
    pos = lattice_points(outer_lo, outer_hi, spacing, dimension)
    layer = np.zeros(pos.shape[0], dtype=np.int64)
    for axis in _axes(dimension):
        below = np.ceil((lo[axis] - pos[:, axis]) / spacing - 1e-9)
        layer = np.maximum(layer, below.astype(np.int64))
        if axis != 2:
            above = np.ceil((pos[:, axis] - hi[axis]) / spacing - 1e-9)
            layer = np.maximum(layer, above.astype(np.int64))
    keep = layer > 0
    pos = pos[keep]
    kinds = np.where(layer[keep] <= wall_layers, Kind.WALL, Kind.DUMMY)
    closed = (not open_ends[0], not open_ends[1], dimension == 3, dimension == 3, True)
    domain = Domain(tuple(lo), tuple(hi), float(lo[2] + wall_height), closed,
                    0.5 * spacing, dimension)
    return make_state(pos, kinds), domain


def _box_counts(size, spacing: float, dimension: int) -> np.ndarray:
    """Particles along each axis of a solid box: round(size_k / l0), at least 1."""
    counts = np.ones(3, dtype=np.int64)
    for axis in _axes(dimension):
        counts[axis] = max(int(round(size[axis] / spacing)), 1)
    return counts


def solid_box_count(size, spacing: float, dimension: int) -> int:
    """How many particles :func:`solid_box` makes for a box of ``size`` (m)."""
    return int(np.prod(_box_counts(size, spacing, dimension)))


def solid_box(center, size, spacing: float, dimension: int, wall_layers: int, body_id: int,
              rotation: np.ndarray | None = None) -> ParticleState:
    """A rigid box as BODY surface layers around a DUMMY core.

    The box is ``n_k = round(size_k / l0)`` particles along each axis, at pitch
    size_k / n_k, so its faces are exactly ``size``. Outer-layer particles carry
    the outward area vector of the faces they lie on (body frame), so that
    Σ −p·area over them is the pressure force.

    Args:
        center: box centre (m), shape (3,).
        size: edge lengths (m), shape (3,); y ignored in 2D.
        rotation: body-to-world rotation matrix (3, 3); identity if None.
    """
    center = np.asarray(center, dtype=np.float64)
    size = np.asarray(size, dtype=np.float64)
    rotation = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    axes = _axes(dimension)
    counts = _box_counts(size, spacing, dimension)
    pitch = np.ones(3)
    for axis in axes:
        pitch[axis] = size[axis] / counts[axis]
    idx = np.stack([g.ravel() for g in np.meshgrid(*[np.arange(c) for c in counts],
                                                   indexing="ij")], axis=1)
    local = np.zeros(idx.shape, dtype=np.float64)
    area = np.zeros(idx.shape, dtype=np.float64)
    layer = np.full(idx.shape[0], np.iinfo(np.int64).max)
    for axis in axes:
        local[:, axis] = (idx[:, axis] + 0.5) * pitch[axis] - 0.5 * size[axis]
        depth = np.minimum(idx[:, axis], counts[axis] - 1 - idx[:, axis]) + 1
        layer = np.minimum(layer, depth)
        face = np.prod([pitch[a] for a in axes if a != axis])
        area[idx[:, axis] == counts[axis] - 1, axis] += face
        area[idx[:, axis] == 0, axis] -= face
    kinds = np.where(layer <= wall_layers, Kind.BODY, Kind.DUMMY)
    position = center + local @ rotation.T
    return make_state(position, kinds, body_id=np.full(idx.shape[0], body_id),
                      body_local=local, body_area=area)
