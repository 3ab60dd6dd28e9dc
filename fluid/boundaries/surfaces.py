"""Walls without particles: the channel's faces and fixed boxes as analytic surfaces.

The geometry of the surface-wall model: which planes bound the wall region
within a particle's reach, and what that region adds to the particle's MPS
sums, read from the tables of :mod:`fluid.wall_weight` (in units of l0,
along the planes' normals) and turned into world axes.

- The channel's wall region is the union of the half-spaces beyond its
  closed faces (floor, end walls, side walls): one face within reach gives
  its table, an edge two faces less their overlap, a corner three by
  inclusion–exclusion. The faces are taken as infinite (a side wall's top
  is not an edge: fluid above it leaves the domain).
- A fixed box's region is the intersection of the half-spaces beyond its
  faces: the faces whose planes cut the particle's reach (one, two or three
  axes) give one table; a box thinner than the reach along an axis, seen
  from beside it, is the table of its near face less that of the sites past
  its far face.

Along the planes the lattice is taken as aligned on the particle, as on the
initial lattice: a particle moved along a wall by a fraction of a spacing
sees the sums of one on the lattice (tests/fluid/test_wall_weight.py bounds
the difference).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ..geometry import Domain
from ..kernels import fluid_in_box
from ..kinds import Kind
from ..pointwise import CPU as at
from ..wall_weight import width, wall_table
from .base import Boundary

#: world components of a particle's wall sums: Σ w; Σ w r/‖r‖ (3); Σ w r/‖r‖² (3);
#: Σ w r ⊗ r/‖r‖² (3 × 3, row-major); Σ w r (3) — in units of l0
WORLD = 1 + 3 + 3 + 9 + 3
#: where each of them lies in a row of :meth:`SurfaceWalls.sums`
DENSITY, ASYMMETRY, GRADIENT, MOMENT, LEVER = 0, slice(1, 4), slice(4, 7), slice(7, 16), \
    slice(16, 19)

#: why a state with WALL particles cannot step with surface walls
WALL_PARTICLES_REFUSED = ("walls = 'surfaces' takes no WALL particles: the domain's faces are "
                          "the walls (build the state without the tank's particles)")


@dataclass(frozen=True)
class Face:
    """One plane bounding a wall region.

    Attributes:
        axis: the world axis (0, 1, 2) the plane is normal to.
        position: where it crosses that axis (m).
        side: +1 when the wall lies at coordinates above ``position``, −1 below.
    """

    axis: int
    position: float
    side: int


@dataclass(frozen=True)
class Box:
    """A fixed axis-aligned box (a block that never moves).

    Attributes:
        center: its centre (m), (3,).
        size: its edge lengths (m), (3,).
    """

    center: tuple[float, float, float]
    size: tuple[float, float, float]


def channel_faces(domain: Domain) -> tuple[Face, ...]:
    """The closed faces of a domain as wall planes: the floor, and the end and
    side walls that are closed (2D: no side walls)."""
    faces = []
    names = ((0, 0, -1), (0, 1, +1), (1, 0, -1), (1, 1, +1))
    for closed, (axis, end, side) in zip(domain.closed[:4], names):
        if closed and (axis != 1 or domain.dimension == 3):
            bound = domain.hi[axis] if end else domain.lo[axis]
            faces.append(Face(axis, float(bound), side))
    if domain.closed[4]:
        faces.append(Face(2, float(domain.lo[2]), -1))
    return tuple(faces)


class SurfaceWalls:
    """The channel's faces and the fixed boxes of a scene, with their tables.

    Args:
        faces: the channel's wall planes (:func:`channel_faces`).
        boxes: the fixed boxes.
        spacing: l0 (m).
        radius: r_e in l0 of the sums wanted.
        dimension: 2 (the x–z plane) or 3.

    Raises:
        ValueError: two parallel channel faces closer than the reach (a
            particle would see both; the tables do not hold that).
    """

    def __init__(self, faces, boxes, spacing: float, radius: float, dimension: int):
        self.faces = tuple(faces)
        self.boxes = tuple(boxes)
        self.spacing = float(spacing)
        self.radius = float(radius)
        self.dimension = int(dimension)
        for a in self.faces:
            for b in self.faces:
                if a.axis == b.axis and a.side < b.side \
                        and abs(a.position - b.position) < 2 * self.radius * self.spacing:
                    raise ValueError(f"channel faces at {a.position} and {b.position} m on axis "
                                     f"{'xyz'[a.axis]} are closer than two interaction radii")
        tables = [wall_table(p, self.radius, self.dimension) for p in range(1, self.dimension + 1)]
        if self.dimension == 2:
            tables.append(None)
        self._tables = tables
        #: the world axes of the sums' slots (x, z in 2D)
        self.axes = np.array([0, 2] if self.dimension == 2 else [0, 1, 2], dtype=np.int64)
        #: (F, 3) axis, position, side of each face; (B, 6) centre and size of each box
        self.face_array = np.array([[f.axis, f.position, f.side] for f in self.faces],
                                   dtype=np.float64).reshape(-1, 3)
        self.box_array = np.array([[*b.center, *b.size] for b in self.boxes],
                                  dtype=np.float64).reshape(-1, 6)

    def tables(self) -> tuple:
        """(v1, v2, v3, grid): the one-, two- and three-plane tables' values
        (v1 with its offset axes, one of them of size 1 in 2D; v3 a stand-in in
        2D) and their grid (start, each one's step, the offsets' step), as
        :func:`fluid.pointwise.wall_sums_at` reads them."""
        t1, t2, t3 = self._tables
        v1 = t1.values if self.dimension == 3 else t1.values[:, :, None, :]
        v3 = t3.values if t3 is not None else np.zeros((1, 1, 1, width(self.dimension)))
        grid = np.array([t1.low, t1.step, t2.step, t3.step if t3 is not None else 1.0,
                         t1.lateral_step])
        return np.ascontiguousarray(v1), t2.values, v3, grid

    def sums(self, position: np.ndarray) -> np.ndarray:
        """The wall region's sums at each particle, in world axes.

        Args:
            position: (N, 3) m.

        Returns:
            (N, :data:`WORLD`) array: Σ w, Σ w r/‖r‖ (3), Σ w r/‖r‖² (3, 1/l0),
            Σ w r ⊗ r/‖r‖² (9), Σ w r (3, l0), r from the particle to the wall's
            sites in units of l0; y components zero in 2D.
        """
        out = np.empty((position.shape[0], WORLD))
        _sums(np.ascontiguousarray(position, dtype=np.float64), self.face_array, self.box_array,
              self.spacing, self.radius, self.axes, *self.tables(), out)
        return out


# ------------------------------------------------------------------ kernels
@njit(cache=True, parallel=True)
def _sums(position, faces, boxes, spacing, radius, world, v1, v2, v3, grid, out):
    """Every particle's sums (:func:`fluid.pointwise.wall_sums_at`), in chunks
    that share their scratch arrays."""
    nf = faces.shape[0]
    chunk = 256
    for first in prange((position.shape[0] + chunk - 1) // chunk):
        table = np.empty(v1.shape[-1])
        s = np.empty(3)
        normal = np.empty(3, dtype=np.int64)
        signs = np.ones(3)
        axes = np.empty(3, dtype=np.int64)
        near = np.empty(max(nf, 1), dtype=np.int64)
        thin = np.zeros(3)
        shifted = np.empty(3)
        slot = np.empty(3, dtype=np.int64)
        lateral = np.zeros(3)
        for i in range(first * chunk, min((first + 1) * chunk, position.shape[0])):
            at.wall_sums_at(i, position, faces, boxes, spacing, radius, world, v1, v2, v3, grid,
                            out, table, s, normal, signs, axes, near, thin, shifted, slot,
                            lateral)


@njit(cache=True, parallel=True)
def wall_pressure(particles, rows, use_kind, pressure, sums, re, spacing, density, gravity, out):
    """out (N,): the pressure each particle's walls hold
    (:func:`fluid.pointwise.wall_pressure_at`, Pa)."""
    position, kind = particles.position, particles.kind
    start, index = rows.start, rows.index
    for i in prange(out.shape[0]):
        out[i] = at.wall_pressure_at(position, kind, start, index, use_kind, pressure, sums, i,
                                     re, spacing, density, gravity)


@njit(cache=True, parallel=True)
def wall_gradient(sums, pressure, p_min, spacing, density, gravity, out):
    """out (N, 3): each particle's :func:`fluid.pointwise.wall_gradient_at` (Pa/m)."""
    for i in prange(out.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = at.wall_gradient_at(
            sums, i, pressure[i], p_min[i], spacing, density, gravity)


@njit(cache=True, parallel=True)
def add_wall_divergence(sums, velocity, rows, factor, div):
    """div[i] += factor · :func:`fluid.pointwise.wall_divergence_at` at the ``rows`` (M,)."""
    for q in prange(rows.shape[0]):
        i = rows[q]
        div[i] += factor * at.wall_divergence_at(sums, i, velocity)


@njit(cache=True, parallel=True)
def add_wall_viscous(sums, velocity, targets, scale, lap_u):
    """:func:`fluid.pointwise.add_wall_viscous_at` at the ``targets`` (M,)."""
    for q in prange(targets.shape[0]):
        at.add_wall_viscous_at(sums, targets[q], velocity, scale, lap_u)


@njit(cache=True, parallel=True)
def add_wall_lever(sums, rows, spacing, gravity, factor, rhs):
    """rhs[q] += factor · :func:`fluid.pointwise.wall_lever_at` of particle rows[q]."""
    for q in prange(rows.shape[0]):
        rhs[q] += factor * at.wall_lever_at(sums, rows[q], spacing, gravity)


class SurfaceWallPart(Boundary):
    """The domain's closed faces and the fixed boxes as surfaces: a boundary
    part with no particles.

    It gives the solver each particle's wall sums at the positions of the
    stage that asks (:meth:`at`) — at the density radius and, where it
    differs, the Laplacian's — after the explicit move turns back the fluid
    that comes closer to a face or a box than a wall particle's collision
    would let it (:meth:`after_move`), and adds each box's pressure force
    and torque to its body's (:meth:`add_wrenches`).

    Args:
        domain: the faces (:func:`channel_faces`).
        spacing: l0 (m).
        radius_density: r_e of the number density, gradient and divergence (l0).
        radius_laplacian: r_e of the Laplacians (l0).
        dimension: 2 or 3.
        collision_distance: pairs closer than this (l0) collide.
        restitution: the collision's restitution coefficient.
        boxes: (body id, :class:`Box`) of each fixed box; its wrench is that
            body's.
        density: the fluid's density (kg/m³), for the hydrostatic extension
            of the face pressures.
        gravity: (3,) m/s².
    """

    name = "surfaces"

    def __init__(self, domain: Domain, spacing: float, radius_density: float,
                 radius_laplacian: float, dimension: int, collision_distance: float,
                 restitution: float, boxes, density: float, gravity):
        faces = channel_faces(domain)
        self.spacing = spacing
        self.body_ids = np.array([k for k, _ in boxes], dtype=np.int64)
        shapes = [b for _, b in boxes]
        self.near = SurfaceWalls(faces, shapes, spacing, radius_density, dimension)
        self.lap = self.near if radius_laplacian == radius_density else \
            SurfaceWalls(faces, shapes, spacing, radius_laplacian, dimension)
        #: a particle this close to a face (m) meets its first row of wall
        #: sites, half a spacing beyond it, at the collision distance
        self.guard = max(0.0, collision_distance - 0.5) * spacing
        self.restitution = restitution
        self.probes = FaceProbes(self.near.box_array, spacing, radius_density * spacing,
                                 self.near.axes, density, gravity)

    def begin_step(self, state) -> int:
        """Refuse wall particles: with them the walls would count twice."""
        if np.any(state.kind == Kind.WALL):
            raise ValueError(WALL_PARTICLES_REFUSED)
        return 0

    def at(self, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(density-radius sums, Laplacian-radius sums), each (N, :data:`WORLD`)."""
        near = self.near.sums(position)
        return near, (near if self.lap is self.near else self.lap.sums(position))

    def after_move(self, state, dt: float) -> None:
        """Fluid closer to a face or a box than :attr:`guard` and moving into
        it rebounds off it with the collision's restitution."""
        fluid = np.flatnonzero((state.kind == Kind.FLUID) & state.awake)
        _guard(state.position, state.velocity, fluid, self.near.face_array, self.guard,
               self.restitution)
        if self.body_ids.size:
            _guard_boxes(state.position, state.velocity, fluid, self.near.box_array,
                         self.near.axes, self.guard, self.restitution)

    def add_wrenches(self, fluid_in_box, force: np.ndarray, torque: np.ndarray,
                     needs_force: np.ndarray) -> None:
        """Add each box's pressure force and torque about its centre (world
        axes, N or N/m in 2D) to its body's row of ``force`` and ``torque``
        (each (B, 3)), for the bodies ``needs_force`` (B,) names.
        ``fluid_in_box(lo, hi)`` gives the (positions, pressures) of the FLUID
        inside a box (a solver's ``fluid_in_box`` for its state: on a GPU only
        the fluid around the boxes crosses to the host)."""
        if not np.any(needs_force[self.body_ids]):
            return
        f, t = self.probes.wrenches_of(*fluid_in_box(*self.probes.window()))
        for q, k in enumerate(self.body_ids):
            if needs_force[k]:
                force[k] += f[q]
                torque[k] += t[q]


class FaceProbes:
    """The pressure on the faces of fixed boxes, from the fluid beside them.

    Each face is cut into patches one spacing across; a patch's pressure is
    the Shepard average, with the weight of r_e, of the FLUID pressures
    within r_e of its centre, each extended hydrostatically to the centre (as
    the surface walls extend a particle's pressure to their sites); a patch
    no fluid reaches is dry (zero). Force: −Σ p A n; torque about the box's
    centre.

    Args:
        boxes: (B, 6) centre (m) and size (m) of each box.
        spacing: l0 (m), the patches' pitch.
        radius: r_e (m) of the average.
        axes: the world axes of the scene (x, z in 2D: patches across them,
            forces per unit width).
        density: kg/m³.
        gravity: (3,) m/s².
    """

    def __init__(self, boxes: np.ndarray, spacing: float, radius: float, axes: np.ndarray,
                 density: float, gravity):
        self.boxes = boxes
        self.radius = radius
        self.density = density
        self.gravity = np.asarray(gravity, dtype=np.float64)
        self.axes = axes
        points, area, owner = [], [], []
        for b, row in enumerate(boxes):
            p, a = face_patches(row[:3], row[3:], spacing, axes)
            points.append(p)
            area.append(a)
            owner.append(np.full(len(p), b, dtype=np.int64))
        #: (P, 3) patch centres (m); (P, 3) outward area vectors (m², m in 2D); (P,) box
        self.points = np.concatenate(points) if points else np.zeros((0, 3))
        self.area = np.concatenate(area) if area else np.zeros((0, 3))
        self.owner = np.concatenate(owner) if owner else np.zeros(0, dtype=np.int64)

    def window(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi), (3,) each (m): the box around the patches and the reach of
        their averages (unbounded off the scene's axes)."""
        lo, hi = np.full(3, -np.inf), np.full(3, np.inf)
        lo[self.axes] = self.points[:, self.axes].min(axis=0) - self.radius
        hi[self.axes] = self.points[:, self.axes].max(axis=0) + self.radius
        return lo, hi

    def pressures(self, state) -> np.ndarray:
        """(P,) the patches' pressures (Pa) from the FLUID of ``state``."""
        return self.pressures_of(*_fluid_inside(state, *self.window()))

    def pressures_of(self, position: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """(P,) the patches' pressures (Pa) from FLUID ``position`` (M, 3) and
        ``pressure`` (M,), at least those inside :meth:`window`."""
        out = np.zeros(self.points.shape[0])
        _patch_pressures(self.points, position, pressure, self.axes, self.radius, self.density,
                         self.gravity, out)
        return out

    def wrenches(self, state) -> tuple[np.ndarray, np.ndarray]:
        """(force, torque), each (B, 3), world axes, torque about each box's centre."""
        return self.wrenches_of(*_fluid_inside(state, *self.window()))

    def wrenches_of(self, position: np.ndarray, pressure: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`wrenches` from the FLUID rows :meth:`pressures_of` takes."""
        f_patch = -self.pressures_of(position, pressure)[:, None] * self.area
        arm = self.points - self.boxes[self.owner, :3]
        t_patch = np.cross(arm, f_patch)
        n = self.boxes.shape[0]
        force = np.zeros((n, 3))
        torque = np.zeros((n, 3))
        for a in range(3):
            force[:, a] = np.bincount(self.owner, weights=f_patch[:, a], minlength=n)
            torque[:, a] = np.bincount(self.owner, weights=t_patch[:, a], minlength=n)
        return force, torque


def _fluid_inside(state, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """(positions, pressures) of the FLUID of ``state`` inside the box lo … hi."""
    inside = np.empty(state.size, dtype=np.bool_)
    fluid_in_box(state.position, state.kind, lo, hi, inside)
    return state.position[inside], state.pressure[inside]


def face_patches(center, size, spacing: float, axes) -> tuple[np.ndarray, np.ndarray]:
    """The patch centres (P, 3) (m) and outward area vectors (P, 3) of a box's
    faces normal to ``axes``, about one spacing across each (a face's edge is
    cut into round(edge / l0) equal parts, at least one); 2D (axes x, z): the
    four faces of the x–z section, areas per unit width (m)."""
    center = np.asarray(center, dtype=float)
    size = np.asarray(size, dtype=float)
    axes = [int(a) for a in axes]
    points, areas = [], []
    for normal in axes:
        along = [a for a in axes if a != normal]
        cuts = [max(1, int(round(size[a] / spacing))) for a in along]
        grids = np.meshgrid(*[(np.arange(c) + 0.5) / c - 0.5 for c in cuts], indexing="ij")
        patch = float(np.prod([size[a] / c for a, c in zip(along, cuts)]))
        for side in (-1.0, 1.0):
            p = np.tile(center, (grids[0].size, 1))
            p[:, normal] += side * 0.5 * size[normal]
            for a, g in zip(along, grids):
                p[:, a] += g.ravel() * size[a]
            n = np.zeros((p.shape[0], 3))
            n[:, normal] = side * patch
            points.append(p)
            areas.append(n)
    return np.concatenate(points), np.concatenate(areas)


@njit(cache=True, parallel=True)
def _patch_pressures(points, position, pressure, axes, radius, density, gravity, out):
    """Shepard average of the hydrostatically extended pressures within
    ``radius`` (along ``axes``) of each patch centre into out (P,); zero where
    none is."""
    for q in prange(points.shape[0]):
        total = 0.0
        weights = 0.0
        for j in range(position.shape[0]):
            r2 = 0.0
            lift = 0.0
            for a in axes:
                d = position[j, a] - points[q, a]
                r2 += d * d
                lift += gravity[a] * d
            if r2 >= radius * radius:
                continue
            r = math.sqrt(r2)
            w = radius / r - 1.0 if r > 1e-12 * radius else 1e12
            total += w * (pressure[j] - density * lift)
            weights += w
        out[q] = total / weights if weights > 0.0 else 0.0


@njit(cache=True)
def _guard(position, velocity, fluid, faces, guard, restitution):
    """:func:`fluid.pointwise.guard_faces_at` for the particles ``fluid`` (M,)."""
    for q in range(fluid.shape[0]):
        at.guard_faces_at(position, velocity, fluid[q], faces, guard, restitution)


@njit(cache=True, parallel=True)
def _guard_boxes(position, velocity, fluid, boxes, axes, guard, restitution):
    """:func:`fluid.pointwise.guard_boxes_at` for the particles ``fluid`` (M,)."""
    for q in prange(fluid.shape[0]):
        at.guard_boxes_at(position, velocity, fluid[q], boxes, axes, guard, restitution)
