"""Particle geometry on a :class:`fluid.Lattice`: water boxes, open-top tanks,
solid boxes, and the domain; and how many particles each makes, without making
them (so that a scene's cost is known before it is built)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .kinds import Kind
from .lattice import Lattice
from .state import ParticleState, make_state


@dataclass(frozen=True)
class WaterBox:
    """A box of water: corners ``lo``, ``hi`` (m), all at ``velocity`` (m/s)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)


def fill_box(lo, hi, lattice: Lattice, velocity=(0.0, 0.0, 0.0)) -> ParticleState:
    """FLUID particles on the lattice cells inside [lo, hi], all with one velocity."""
    return fill_boxes([WaterBox(lo, hi, velocity)], lattice)


def fill_boxes(boxes, lattice: Lattice, holes=(), x_min: float = -math.inf) -> ParticleState:
    """FLUID on the cells of the union of ``boxes`` (:class:`WaterBox`, later
    boxes setting the velocity), less the cells whose centre lies strictly
    inside a ``holes`` box ((lo, hi) pairs, m) or upstream of ``x_min`` (m).
    Particles come in the order their cells first appear."""
    l0 = lattice.spacing
    keys, velocities = [], []
    for box in boxes:
        cells = np.floor(lattice.points(box.lo, box.hi) / l0).astype(np.int64)
        velocity = np.array(box.velocity, dtype=np.float64)
        if lattice.dimension == 2:
            velocity[1] = 0.0
        keys.append(cells)
        velocities.append(np.tile(velocity, (cells.shape[0], 1)))
    keys = np.concatenate(keys) if keys else np.zeros((0, 3), dtype=np.int64)
    if not keys.size:
        return make_state(np.zeros((0, 3)), np.zeros(0, dtype=np.int8))
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    last = np.zeros(first.size, dtype=np.int64)
    np.maximum.at(last, inverse, np.arange(keys.shape[0]))
    order = np.argsort(first, kind="stable")  # cells in the order they first appear
    pos = (keys[first[order]] + 0.5) * l0
    if lattice.dimension == 2:
        pos[:, 1] = 0.0
    vel = np.concatenate(velocities)[last[order]]  # the last box over a cell sets it
    keep = pos[:, 0] >= x_min
    axes = list(lattice.axes)
    for lo, hi in holes:
        lo, hi = np.asarray(lo), np.asarray(hi)
        keep &= ~np.all((pos[:, axes] > lo[axes]) & (pos[:, axes] < hi[axes]), axis=1)
    return make_state(pos[keep], np.full(int(keep.sum()), Kind.FLUID), velocity=vel[keep])


def fill_boxes_count(boxes, lattice: Lattice, holes=(), x_min: float = -math.inf) -> int:
    """How many particles :func:`fill_boxes` makes, without making them: the
    cells of the union counted on the breakpoints of all the boxes (exact, and
    cheap at any spacing)."""
    add = [lattice.indices(b.lo, b.hi) for b in boxes]
    add = [r for r in add if all(last >= first for first, last in r)]
    if not add:
        return 0
    big = 2 ** 62
    remove = [lattice.inside_indices(lo, hi) for lo, hi in holes]
    if math.isfinite(x_min):
        first_x = math.ceil(x_min / lattice.spacing - 0.5 - 1e-9)
        remove.append([(-big, first_x - 1), (-big, big), (-big, big)])
    cuts = [sorted({v for r in add + remove for v in (r[a][0], r[a][1] + 1)}) for a in range(3)]
    lows = np.meshgrid(*[np.array(c[:-1], dtype=np.int64) for c in cuts], indexing="ij")
    sizes = np.meshgrid(*[np.diff(np.array(c, dtype=np.int64)) for c in cuts], indexing="ij")

    def inside(ranges):
        return np.logical_and.reduce([(lows[a] >= ranges[a][0]) & (lows[a] <= ranges[a][1])
                                      for a in range(3)])

    wet = np.logical_or.reduce([inside(r) for r in add])
    for r in remove:
        wet &= ~inside(r)
    return int((sizes[0] * sizes[1] * sizes[2])[wet].sum())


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


def _tank_box(lo, hi, wall_height, lattice: Lattice, open_ends):
    """The outer corners (m) of a tank's walls around the fluid region [lo, hi]."""
    pad = lattice.wall_thickness
    outer_lo = np.asarray(lo, dtype=np.float64) - pad
    outer_hi = np.asarray(hi, dtype=np.float64) + pad
    outer_hi[2] = lo[2] + wall_height
    if open_ends[0]:
        outer_lo[0] = lo[0]
    if open_ends[1]:
        outer_hi[0] = hi[0]
    return outer_lo, outer_hi


def tank_count(lo, hi, wall_height: float, lattice: Lattice,
               open_ends: tuple[bool, bool] = (False, False)) -> int:
    """How many WALL and DUMMY particles :func:`tank` makes, without making them:
    the lattice of the outer box less that of the region inside the walls."""
    outer_lo, outer_hi = _tank_box(lo, hi, wall_height, lattice, open_ends)
    inner_lo = np.maximum(np.asarray(lo, dtype=np.float64), outer_lo)
    inner_hi = np.array([hi[0], hi[1], outer_hi[2]], dtype=np.float64)
    inner_hi = np.minimum(inner_hi, outer_hi)
    return lattice.count(outer_lo, outer_hi) - lattice.count(inner_lo, inner_hi)


def tank(lo, hi, wall_height: float, lattice: Lattice,
         open_ends: tuple[bool, bool] = (False, False)) -> tuple[ParticleState, Domain]:
    """An open-top tank around the fluid region [lo, hi] (floor at lo[2]).

    Args:
        lo, hi: the inner corners (m); hi[2] is ignored (the walls are
            ``wall_height`` tall above lo[2]).
        wall_height: wall height above the floor (m).
        lattice: l0, the dimension, the WALL layers (PPE unknowns) next to
            the fluid and the largest r_e (which sets the DUMMY layers behind).
        open_ends: whether the x_lo / x_hi ends have no end wall (inflow,
            outflow); the floor and side walls still span the region.

    Returns:
        The WALL and DUMMY particles, and the :class:`Domain` of the fluid.
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    spacing = lattice.spacing
    outer_lo, outer_hi = _tank_box(lo, hi, wall_height, lattice, open_ends)
    pos = lattice.points(outer_lo, outer_hi)
    layer = np.zeros(pos.shape[0], dtype=np.int64)
    for axis in lattice.axes:
        below = np.ceil((lo[axis] - pos[:, axis]) / spacing - 1e-9)
        layer = np.maximum(layer, below.astype(np.int64))
        if axis != 2:
            above = np.ceil((pos[:, axis] - hi[axis]) / spacing - 1e-9)
            layer = np.maximum(layer, above.astype(np.int64))
    keep = layer > 0
    pos = pos[keep]
    kinds = np.where(layer[keep] <= lattice.wall_layers, Kind.WALL, Kind.DUMMY)
    return make_state(pos, kinds), tank_domain(lo, hi, wall_height, lattice, open_ends)


def tank_domain(lo, hi, wall_height: float, lattice: Lattice,
                open_ends: tuple[bool, bool] = (False, False)) -> Domain:
    """The :class:`Domain` of :func:`tank`'s fluid region, without its particles
    (the walls of ``walls = "surfaces"``)."""
    closed = (not open_ends[0], not open_ends[1], lattice.dimension == 3,
              lattice.dimension == 3, True)
    return Domain(tuple(float(v) for v in lo), tuple(float(v) for v in hi),
                  float(lo[2] + wall_height), closed, 0.5 * lattice.spacing, lattice.dimension)


def _box_counts(size, lattice: Lattice) -> np.ndarray:
    """Particles along each axis of a solid box: round(size_k / l0), at least 1."""
    counts = np.ones(3, dtype=np.int64)
    for axis in lattice.axes:
        counts[axis] = max(int(round(size[axis] / lattice.spacing)), 1)
    return counts


def solid_box_count(size, lattice: Lattice) -> int:
    """How many particles :func:`solid_box` makes for a box of ``size`` (m)."""
    return int(np.prod(_box_counts(size, lattice)))


def solid_box(center, size, lattice: Lattice, body_id: int,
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
    axes = lattice.axes
    counts = _box_counts(size, lattice)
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
    kinds = np.where(layer <= lattice.wall_layers, Kind.BODY, Kind.DUMMY)
    position = center + local @ rotation.T
    return make_state(position, kinds, body_id=np.full(idx.shape[0], body_id),
                      body_local=local, body_area=area)
