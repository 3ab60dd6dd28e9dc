"""The MPS step on a GPU (experimental): the stages of :class:`fluid.Solver`
with every particle array on the device.

:class:`CudaSolver` runs the same chain as :meth:`fluid.Solver.step` — the
Verlet list (cells by a stable bin sort, re-sorted by cell at each rebuild),
the explicit stage, the free surface, the PPE, Jacobi-PCG, the correction,
the domain check and the Courant substeps — through the kernels of
:mod:`fluid.gpu.kernels`, which are the loops around the same formulas
(:mod:`fluid.pointwise`) as the CPU's. Particles stay on the device
(:class:`DeviceState`); only a few numbers per step come back (list sizes,
the CG scalars, the domain check's worst code), and the whole state when
:meth:`CudaSolver.download` asks for it.

What it runs: fluid with wall particles or surface walls (the tables
uploaded once; a fixed box's wrench read from the fluid around it, which
alone comes back), bodies of particles (placed at the poses the caller
gives, their pressure wrench summed on the device), an inflow plane (its
slabs made on the host and appended), dormant regions, the standard and
mixed sources, Jacobi or no preconditioner. What it refuses, with a
one-line error naming the setting: deflation (docs/explanation/gpu.md).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numba import cuda

from .. import pointwise
from ..boundaries import BodyFrames
from ..geometry import Domain
from ..boundaries.surfaces import WALL_PARTICLES_REFUSED, WORLD
from ..kinds import ALL_KINDS
from ..neighbors import CELLS_PER_RADIUS
from ..ppe import coarse_factors, coarse_solve
from ..settings import Settings
from ..solver import (AdvanceInfo, Solver, StageClock, StepInfo, advance_in_substeps,
                      courant_substeps)
from ..state import PARTICLE_ARRAYS, ParticleState, SimulationError
from . import kernels as k

class UnsupportedOnDevice(ValueError):
    """No CUDA GPU (nor its simulator) to run the GPU step on (one line)."""


class DeviceSurfaces:
    """The surface walls of a :class:`fluid.boundaries.surfaces.SurfaceWallPart`
    on the device: its faces, boxes and tables uploaded once; their sums at
    the particles and the guard as the CPU's part has them (the boxes'
    wrenches are the part's own, from the fluid the device gives it).

    Args:
        part: the CPU reference solver's surface-wall part.
    """

    def __init__(self, part):
        self.part = part
        near = part.near
        self.faces = cuda.to_device(near.face_array)
        self.boxes = cuda.to_device(near.box_array)
        self.axes = cuda.to_device(near.axes)
        self.spacing = near.spacing
        self._near = self._upload(near)
        self._lap = self._near if part.lap is near else self._upload(part.lap)

    @staticmethod
    def _upload(walls) -> tuple:
        """(radius, v1, v2, v3, grid) of one radius's tables, on the device."""
        return (walls.radius, *(cuda.to_device(np.ascontiguousarray(t)) for t in walls.tables()))

    def _sums(self, position, tables):
        """(N, WORLD) sums at ``position`` from one radius's ``tables``."""
        n = position.shape[0]
        out = _empty((n, WORLD))
        radius, v1, v2, v3, grid = tables
        if n:
            k.launch(k.wall_sums, n)(position, self.faces, self.boxes, self.spacing, radius,
                                     self.axes, v1, v2, v3, grid, out)
        return out

    def at(self, position) -> tuple:
        """(density-radius sums, Laplacian-radius sums), each (N, WORLD) on the
        device (:meth:`fluid.boundaries.surfaces.SurfaceWallPart.at`)."""
        near = self._sums(position, self._near)
        return near, (near if self._lap is self._near else self._sums(position, self._lap))

    @staticmethod
    def asymmetry(sums):
        """The walls' Σ w r/‖r‖ (N, 3): a view of ``sums``."""
        return sums[:, 1:4]

    @staticmethod
    def begin_step(state) -> None:
        """Refuse wall particles, as the CPU's part does."""
        n = state.size
        if n:
            walls = _empty(n, np.bool_)
            k.launch(k.of_kind, n)(state.kind, k.WALL, walls)
            if k.exclusive_scan(walls)[1]:
                raise ValueError(WALL_PARTICLES_REFUSED)

    def after_move(self, state) -> None:
        """The fluid closer to a face or a box than the guard turned back."""
        n = state.size
        if n:
            k.launch(k.guard, n)(state.position, state.velocity, state.kind, state.awake,
                                 self.faces, self.boxes, self.axes, self.part.guard,
                                 self.part.restitution)



def check_device() -> None:
    """Raise :class:`UnsupportedOnDevice` when numba-cuda sees no CUDA GPU
    (nor its simulator)."""
    if not cuda.is_available():
        raise UnsupportedOnDevice("device 'cuda': numba-cuda finds no CUDA GPU on this machine")


@dataclass
class DeviceList:
    """A CSR neighbour list on the device: ``start`` (N + 1,) int64, ``index``
    int32, and the rows cut to the smaller r_e (``near``, or None: the list
    itself serves them)."""

    start: object
    index: object
    near: "DeviceList | None" = None

    def within(self) -> "DeviceList":
        """The list for the operators of the smaller r_e."""
        return self if self.near is None else self.near


@dataclass
class DeviceState:
    """A :class:`fluid.ParticleState` whose particle arrays live on the device.

    Attributes:
        arrays: each of ``fluid.state.PARTICLE_ARRAYS`` by name, as a
            device array of the host array's shape and dtype (also readable
            as attributes: ``state.position``).
        time: simulated time (s); ``step``, ``next_tag``, ``removed`` and
            ``boundary`` as in :class:`fluid.ParticleState`.
        neighbors: the :class:`DeviceList` built at ``build_position``, or None.
    """

    arrays: dict
    time: float = 0.0
    step: int = 0
    next_tag: int = 0
    removed: int = 0
    boundary: dict = field(default_factory=dict)
    neighbors: DeviceList | None = None

    @property
    def size(self) -> int:
        """Number of particles N."""
        return self.arrays["position"].shape[0]

    def __getattr__(self, name):
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def append(self, other: ParticleState) -> None:
        """Append the host particles ``other`` with fresh tags (as
        :meth:`fluid.ParticleState.append`)."""
        n, m = self.size, other.size
        other = other.copy()
        other.tag = np.arange(self.next_tag, self.next_tag + m, dtype=np.int64)
        self.next_tag += m
        for name, a in self.arrays.items():
            out = cuda.device_array((n + m,) + a.shape[1:], dtype=a.dtype)
            out[:n].copy_to_device(a)
            out[n:].copy_to_device(np.ascontiguousarray(getattr(other, name), dtype=a.dtype))
            self.arrays[name] = out
        self.neighbors = None

    def take(self, index) -> None:
        """Keep the particles ``index`` (a device int64 array), in that order."""
        for name, a in self.arrays.items():
            out = cuda.device_array((index.shape[0],) + a.shape[1:], dtype=a.dtype)
            kernel = k.gather if a.ndim == 1 else k.gather_rows
            k.launch(kernel, index.shape[0])(a, index, out)
            self.arrays[name] = out
        self.neighbors = None


def upload(state: ParticleState) -> DeviceState:
    """A device copy of ``state`` (its neighbour list is rebuilt on the device)."""
    arrays = {name: cuda.to_device(np.ascontiguousarray(getattr(state, name)))
              for name in PARTICLE_ARRAYS}
    return DeviceState(arrays, state.time, state.step, state.next_tag, state.removed,
                       {name: dict(part) for name, part in state.boundary.items()})


def download(device: DeviceState) -> ParticleState:
    """The host :class:`fluid.ParticleState` of ``device`` (without a neighbour list)."""
    arrays = {name: a.copy_to_host() for name, a in device.arrays.items()}
    return ParticleState(**arrays, time=device.time, step=device.step,
                         next_tag=device.next_tag, removed=device.removed,
                         boundary={name: dict(part) for name, part in device.boundary.items()})


def _empty(shape, dtype=np.float64):
    return cuda.device_array(shape, dtype=dtype)


def _zeros(shape, dtype=np.float64):
    """A device array of zeros, filled on the device (nothing crosses)."""
    shape = tuple(int(d) for d in np.atleast_1d(shape))
    out = cuda.device_array(math.prod(shape), dtype=dtype)
    if out.size:
        k.launch(k.zero, out.size)(out)
    return out.reshape(shape)


class CudaSolver:
    """The MPS solver on a CUDA GPU, for one particle system (experimental).

    Args:
        settings: as for :class:`fluid.Solver`.
        domain: where fluid may be.
        inflow: an optional inflow plane (a :class:`fluid.Inflow`).

    Attributes:
        reference: the CPU :class:`fluid.Solver` of the same settings and
            domain, whose constants (weights, radii, kind table, surface
            test, domain faces) this one uses, so that the two cannot differ
            in anything but where the loops run.
    """

    def __init__(self, settings: Settings, domain: Domain, inflow=None, fixed_boxes=()):
        check_device()
        self.settings = settings
        self.reference = Solver(dataclasses.replace(settings, device="cpu"), domain, inflow,
                                fixed_boxes)
        ref = self.reference
        #: the inflow part (its slabs and the newest slab's x are the CPU's), or None
        self.inflow = ref.inflow
        self.faces = next(part.faces for part in ref.boundaries if part.name == "domain")
        kinds = ref.kinds
        self._table = {name: cuda.to_device(getattr(kinds, name))
                       for name in ("row", "pressure", "water", "moves", "contained", "sleeps",
                                    "disturbs")}
        #: the dormancy part (when the regions are chosen is the CPU's), or None
        self.dormancy = next((p for p in ref.boundaries if p.name == "dormancy"), None)
        self._pressure_kinds = cuda.to_device(ref.pressure_kinds)
        self._all_kinds = cuda.to_device(ALL_KINDS)
        self._gravity = cuda.to_device(ref._gravity)
        self._lo = cuda.to_device(self.faces.lo)
        self._hi = cuda.to_device(self.faces.hi)
        self._closed = cuda.to_device(self.faces.closed)
        self._no_wall = _zeros((0, 3))
        self._no_moment = _zeros((0, 3, 3))
        self._no_sums = _zeros((0, WORLD))
        #: the surface walls on the device (``walls = "surfaces"``), or None
        self.surfaces = None if ref.surfaces is None else DeviceSurfaces(ref.surfaces)
        #: their sums at the positions of the PPE (free_surface to correct)
        self._walls = None

    upload = staticmethod(upload)
    download = staticmethod(download)
    #: a host state made this solver's (:meth:`fluid.Solver.resident`): uploaded
    resident = staticmethod(upload)
    #: the state as host arrays (:meth:`fluid.Solver.host`): downloaded
    host = staticmethod(download)

    @staticmethod
    def fluid_in_box(state: DeviceState, lo, hi) -> tuple[np.ndarray, np.ndarray]:
        """(positions (M, 3), pressures (M,)) of the FLUID inside the box
        (:meth:`fluid.Solver.fluid_in_box`): picked on the device, only they
        cross to the host."""
        n = state.size
        flags = _empty(n, np.bool_)
        k.launch(k.fluid_in_box, n)(state.position, state.kind,
                                    cuda.to_device(np.asarray(lo, dtype=np.float64)),
                                    cuda.to_device(np.asarray(hi, dtype=np.float64)), flags)
        offsets, count = k.exclusive_scan(flags)
        if count == 0:
            return np.zeros((0, 3)), np.zeros(0)
        index = _empty(count, np.int64)
        k.launch(k.kept_index, n)(flags, offsets, index)
        position, pressure = _empty((count, 3)), _empty(count)
        k.launch(k.gather_rows, count)(state.position, index, position)
        k.launch(k.gather, count)(state.pressure, index, pressure)
        return position.copy_to_host(), pressure.copy_to_host()

    # ----------------------------------------------------------------- stepping
    def substeps(self, state: DeviceState, dt: float) -> int:
        """Substeps needed so that u_max·Δt/l0 stays below the Courant cap
        (:func:`fluid.solver.courant_substeps`)."""
        speed2 = _empty(state.size)
        k.launch(k.moving_speed2, state.size)(state.velocity, state.kind, speed2)
        speed = math.sqrt(k.max_of(speed2)) if state.size else 0.0
        return courant_substeps(speed, dt, self.reference._gravity, self.settings)

    def advance(self, state: DeviceState, dt: float, bodies: BodyFrames | None = None,
                stop=None) -> AdvanceInfo:
        """Advance by ``dt`` (s) in as many equal substeps as the Courant cap
        needs, moving bodies on between them (:meth:`fluid.Solver.advance`)."""
        return advance_in_substeps(self, state, dt, bodies, stop)

    def place_bodies(self, state: DeviceState, frames: BodyFrames) -> None:
        """Every body particle at its body's pose (:func:`fluid.place_bodies`)."""
        n = state.size
        k.launch(k.place, n)(state.body_id, state.body_local, cuda.to_device(frames.center),
                             cuda.to_device(frames.rotation), cuda.to_device(frames.velocity),
                             cuda.to_device(frames.angular_velocity), state.position,
                             state.velocity)

    def wrenches(self, state: DeviceState, frames: BodyFrames) -> tuple[np.ndarray, np.ndarray]:
        """(force, torque), each (B, 3), of the pressure on the bodies
        (:func:`fluid.body_wrenches`): summed on the device, 6 B numbers back."""
        b = frames.count
        force, torque = np.zeros((b, 3)), np.zeros((b, 3))
        n = state.size
        if b == 0 or n == 0:
            return force, torque
        flags = _empty(n, np.bool_)
        k.launch(k.feels_force, n)(state.kind, state.body_id, state.body_area,
                                   cuda.to_device(np.ascontiguousarray(frames.needs_force,
                                                                       dtype=np.bool_)), flags)
        offsets, count = k.exclusive_scan(flags)
        if count == 0:
            return force, torque
        targets = _empty(count, np.int64)
        k.launch(k.kept_index, n)(flags, offsets, targets)
        dry = (np.zeros((b, 6), dtype=np.bool_) if frames.dry_faces is None
               else np.ascontiguousarray(frames.dry_faces, dtype=np.bool_))
        near = state.neighbors.within()
        f, t = _empty((count, 3)), _empty((count, 3))
        k.launch(k.surface_forces, count)(
            state.position, state.kind, state.pressure, near.start, near.index,
            self._pressure_kinds, state.body_id, state.body_area, cuda.to_device(frames.rotation),
            cuda.to_device(dry), cuda.to_device(frames.center), targets,
            self.reference.weight_n.re, 0.5 * self.settings.spacing, self.settings.dimension,
            self._no_wall, self._no_moment, f, t)
        sums = _empty((b, 6))
        k.launch(k.body_sums, 6 * b)(targets, state.body_id, f, t, sums)
        both = sums.copy_to_host()
        return both[:, :3].copy(), both[:, 3:].copy()

    def step(self, state: DeviceState, dt: float, bodies: BodyFrames | None = None) -> StepInfo:
        """One MPS step of length ``dt`` (s), in place on the device state;
        with ``bodies``, their pressure wrench into the StepInfo.

        Raises:
            SimulationError: a NaN appeared or fluid passed through a closed wall.
        """
        info = StepInfo(dt=dt)
        # each stage's time includes the device's work: the clock synchronises
        clock = StageClock(info.seconds, cuda.synchronize)
        with clock("dormancy"):
            if self.surfaces is not None:
                self.surfaces.begin_step(state)
            info.woken = self.begin_step(state)
        with clock("neighbors"):
            info.rebuilt += self.update_neighbors(state, reorder=True)
        with clock("explicit"):
            n_k = self.explicit(state, dt)
        with clock("neighbors"):
            info.rebuilt += self.update_neighbors(state, reorder=False)
        with clock("free_surface"):
            roles = self.free_surface(state)
            info.surface = k.exclusive_scan(state.free_surface)[1]
        with clock("assembly"):
            system = self.pressure_system(state, dt, n_k, roles)
            info.unknowns = system["particle"].shape[0]
        with clock("solve"):
            self.solve(state, system, info)
        with clock("bodies"):
            if bodies is not None:
                info.force, info.torque = self.wrenches(state, bodies)
                if self.surfaces is not None:
                    # only the fluid around the boxes comes to the host
                    self.surfaces.part.add_wrenches(functools.partial(self.fluid_in_box, state),
                                                    info.force, info.torque, bodies.needs_force)
        with clock("correction"):
            self.correct(state, dt)
        with clock("inflow"):
            info.added = self.feed(state)
        with clock("domain"):
            info.removed = self.check_domain(state)
        state.time += dt
        state.step += 1
        return info

    # ------------------------------------------------------------------- stages
    def begin_step(self, state: DeviceState) -> int:
        """Dormancy's start of a step (:meth:`fluid.boundaries.Dormancy.begin_step`):
        the regions chosen once, then what a disturbance comes near woken;
        returns the particles that changed."""
        start = None if self.dormancy is None else self.dormancy.due(state)
        n = state.size
        if start is None or n == 0:
            return 0
        if not start and k.exclusive_scan(state.awake)[1] == n:
            return 0
        margin = self.dormancy.margin
        origin, top = _bounds(state.position)
        dims = np.floor((top - origin) / margin).astype(np.int64) + 1
        d_dims = cuda.to_device(dims)
        n_cells = int(np.prod(dims))
        cell = _empty(n, np.int64)
        k.launch(k.cells, n)(state.position, cuda.to_device(origin), margin, d_dims, cell)
        source = _zeros(n_cells, np.bool_)
        speed = self.dormancy.speed
        k.launch(k.mark_disturbed, n)(cell, state.velocity, state.kind, state.awake,
                                      self._table["disturbs"], speed * speed, source)
        near = _empty(n_cells, np.bool_)
        k.launch(k.dilate, n_cells)(source, d_dims, near)
        changed = _empty(n, np.int64)
        k.launch(k.settle, n)(cell, state.velocity, state.kind, state.awake,
                              self._table["sleeps"], near, start, changed)
        count = k.exclusive_scan(changed)[1]
        if count:
            state.neighbors = None
        return count

    def update_neighbors(self, state: DeviceState, reorder: bool = True) -> int:
        """Make ``state.neighbors`` valid at the current positions (as
        :meth:`fluid.Solver.update_neighbors`: a state without a list first
        gets the list of its ``build_position``); returns the rebuilds (0 or 1)."""
        n = state.size
        if state.neighbors is None and n and not _any_nan(state.build_position):
            state.neighbors = self._neighbor_list(state, self._bin(state, state.build_position),
                                                  state.build_position)
        stale = state.neighbors is None
        if not stale:
            moved2 = _empty(n)
            k.launch(k.displacement2, n)(state.position, state.build_position, moved2)
            moved = math.sqrt(k.max_of(moved2)) if n else 0.0
            stale = 2.0 * moved >= self.settings.neighbor_skin * self.settings.spacing
        if not stale:
            return 0
        grid = self._bin(state, state.position)
        if reorder:
            state.take(grid["order"])
            grid = self._bin(state, state.position)
        state.neighbors = self._neighbor_list(state, grid, state.position)
        state.arrays["build_position"] = _copy(state.position)
        return 1

    def _bin(self, state: DeviceState, position) -> dict:
        """The cell grid of :func:`fluid.neighbors.bin_particles` at ``position``
        (N, 3), on the device."""
        n = state.size
        radius = self.reference.list_radius
        lo, hi = _bounds(position)
        lo -= 1e-9
        hi += 1e-9
        size = radius / CELLS_PER_RADIUS
        dims = np.maximum(np.ceil((hi - lo) / size).astype(np.int64), 1)
        coarse_dims = np.maximum(np.ceil((hi - lo) / radius).astype(np.int64), 1)
        origin = cuda.to_device(lo)
        d_dims = cuda.to_device(dims)
        n_cells = int(np.prod(dims))
        cell = _empty(n, np.int64)
        k.launch(k.cells, n)(position, origin, size, d_dims, cell)
        cell_start, order = _sort_by(cell, n_cells)
        d_coarse = cuda.to_device(coarse_dims)
        n_coarse = int(np.prod(coarse_dims))
        coarse = _empty(n, np.int64)
        k.launch(k.cells, n)(position, origin, radius, d_coarse, coarse)
        wet = _zeros(n_coarse, np.bool_)
        k.launch(k.mark_wet, n)(coarse, state.kind, state.awake, self._table["water"], wet)
        near = _empty(n_coarse, np.bool_)
        k.launch(k.dilate, n_coarse)(wet, d_coarse, near)
        return {"origin": origin, "size": size, "dims": d_dims, "cell_start": cell_start,
                "order": order, "coarse_dims": d_coarse, "water_near": near}

    def _neighbor_list(self, state: DeviceState, grid: dict, position) -> DeviceList:
        """The Verlet list of :func:`fluid.neighbors.neighbor_list` at
        ``position`` (N, 3): a count scan, its offsets, a fill scan; then the
        cut rows."""
        n = state.size
        ref = self.reference
        need = _empty(n, np.bool_)
        k.launch(k.rows_needed, n)(position, state.kind, state.awake, self._table["row"],
                                   grid["origin"], ref.list_radius, grid["coarse_dims"],
                                   grid["water_near"], need)
        count = _empty(n, np.int64)
        radius2 = ref.list_radius * ref.list_radius

        def scan(out, base, limit):
            k.launch(k.scan_cells, n)(position, need, grid["origin"], grid["size"],
                                      grid["dims"], grid["cell_start"], grid["order"], radius2,
                                      CELLS_PER_RADIUS, out, base, limit, count)

        scan(_empty(0, np.int32), _zeros(n, np.int64), 0)
        start, total = k.exclusive_scan(count)
        index = _empty(max(total, 1), np.int32)[:total]
        scan(index, start, total + 1)
        rows = DeviceList(start, index)
        if ref.near_radius is not None:
            rows.near = self._cut(position, rows, ref.near_radius)
        return rows

    @staticmethod
    def _cut(position, rows: DeviceList, radius: float) -> DeviceList:
        """The rows of ``rows`` closer than ``radius`` (m) at ``position``."""
        n = position.shape[0]
        count = _empty(n, np.int64)
        r2 = radius * radius
        k.launch(k.cut_rows, n)(position, rows.start, rows.index, r2, _empty(0, np.int32),
                                _zeros(n, np.int64), 0, count)
        start, total = k.exclusive_scan(count)
        index = _empty(max(total, 1), np.int32)[:total]
        k.launch(k.cut_rows, n)(position, rows.start, rows.index, r2, index, start,
                                total + 1, count)
        return DeviceList(start, index)

    def explicit(self, state: DeviceState, dt: float):
        """Viscosity and gravity, r*, collisions (:meth:`fluid.Solver.explicit`);
        returns n^k for the mixed source (None for the standard one)."""
        s = self.settings
        ref = self.reference
        n = state.size
        nl = state.neighbors
        near = nl.within()
        n_k = None
        walls = None if self.surfaces is None else self.surfaces.at(state.position)
        if s.pressure_source == "mixed":
            n_k = _empty(n)
            k.launch(k.number_density, n)(state.position, near.start, near.index,
                                          ref.weight_n.re, state.awake, False, n_k)
            if walls is not None:
                k.launch(k.add_wall_density, n)(walls[0], state.awake, False, n_k)
        viscous = s.viscosity > 0
        lap_u = _empty((n, 3) if viscous else (0, 3))
        if viscous:
            lap = ref.weight_lap
            scale = 2.0 * lap.dim / (lap.lam * lap.n0)
            k.launch(k.viscous_laplacian, n)(state.position, state.kind, state.awake, nl.start,
                                             nl.index, self._all_kinds, state.velocity, lap.re,
                                             scale, lap_u)
            if walls is not None:
                k.launch(k.add_wall_viscous, n)(walls[1], state.velocity, state.kind,
                                                state.awake, scale, lap_u)
        k.launch(k.accelerate, n)(state.velocity, lap_u, state.kind, state.awake,
                                  s.kinematic_viscosity, self._gravity, dt, viscous)
        k.launch(k.move, n)(state.position, state.velocity, state.kind, state.awake,
                            self._table["moves"], dt)
        if s.collision:
            new_v = _empty((n, 3))
            d = s.collision_distance * s.spacing
            k.launch(k.collide, n)(state.position, state.velocity, state.kind, state.awake,
                                   near.start, near.index, d * d, s.restitution, new_v)
            k.launch(k.shift_velocity, n)(state.position, state.velocity, state.kind,
                                          state.awake, new_v, dt)
        if self.surfaces is not None:
            self.surfaces.after_move(state)
        if self.inflow is not None:
            self.inflow.after_move(state, dt)
        return n_k

    def free_surface(self, state: DeviceState) -> dict:
        """n* into ``state.number_density``, the free surface, each particle's
        role in the PPE (:meth:`fluid.Solver.free_surface`)."""
        ref = self.reference
        n = state.size
        nl = state.neighbors
        near = nl.within()
        k.launch(k.number_density, n)(state.position, near.start, near.index, ref.weight_n.re,
                                      state.awake, True, state.number_density)
        asymmetry = self._no_wall
        self._walls = None
        if self.surfaces is not None:
            self._walls = self.surfaces.at(state.position)
            k.launch(k.add_wall_density, n)(self._walls[0], state.awake, True,
                                            state.number_density)
            asymmetry = self.surfaces.asymmetry(self._walls[0])
        roles = {"unknown": _empty(n, np.bool_), "imposed": _empty(n, np.bool_)}
        test = ref.surface_test
        k.launch(k.classify, n)(state.position, state.kind, state.awake, nl.start, nl.index,
                                state.number_density, self._table["pressure"],
                                self._table["water"], test.beta_n0, test.re_n, test.re_lap,
                                test.asymmetry_n0, asymmetry, roles["unknown"],
                                state.free_surface, roles["imposed"])
        return roles

    def pressure_system(self, state: DeviceState, dt: float, n_k, roles: dict) -> dict:
        """The PPE of this step in CSR on the device (:meth:`fluid.Solver.pressure_system`):
        ``indptr``, ``cols``, ``vals``, ``rhs``, ``diag``, ``particle`` (M,)."""
        s = self.settings
        ref = self.reference
        n = state.size
        nl = state.neighbors
        n0 = ref.weight_n.n0
        gamma = s.relaxation
        source = _empty(n)
        if s.pressure_source == "standard":
            k.launch(k.standard_source, n)(state.number_density, n0,
                                           gamma * s.density / dt ** 2, source)
        else:
            near = nl.within()
            k.launch(k.mixed_source, n)(state.position, state.kind, roles["unknown"], near.start,
                                        near.index, self._all_kinds, state.velocity,
                                        ref.weight_n.re, s.dimension / n0, n_k, n0,
                                        -(1.0 - gamma) * s.density / dt,
                                        gamma * s.density / dt ** 2,
                                        self._no_sums if self._walls is None else self._walls[0],
                                        s.dimension / n0 / s.spacing, source)
        offsets, m = k.exclusive_scan(roles["unknown"])
        row = _empty(n, np.int32)
        particle = _empty(max(m, 1), np.int64)[:m]
        k.launch(k.number_rows, n)(roles["unknown"], offsets, row, particle)
        room = _empty(m, np.int64)
        rhs_source = _empty(m)
        k.launch(k.row_room, m)(nl.start, particle, source, room, rhs_source)
        lap = ref.weight_lap
        coef = 2.0 * s.dimension / (lap.lam * lap.n0)
        if self._walls is not None and m:
            k.launch(k.add_wall_lever, m)(self._walls[1], particle, s.spacing, self._gravity,
                                          coef * s.density, rhs_source)
        base, slots = k.exclusive_scan(room)
        buf_cols = _empty(max(slots, 1), np.int32)
        buf_vals = _empty(max(slots, 1))
        length = _empty(m, np.int64)
        diag = _empty(m)
        rhs = _empty(m)
        known = _zeros(n)
        if self.inflow is not None:
            k.launch(k.buffer_pressure, n)(state.kind, state.position, s.density,
                                           self.inflow.gravity, self.inflow.inflow.top, known)
        if self.dormancy is not None:
            k.launch(k.frozen_pressure, n)(state.awake, state.pressure, known)
        k.launch(k.fill_rows, m)(state.position, nl.start, nl.index, row, roles["imposed"],
                                 known, particle, lap.re, coef,
                                 s.density * s.compressibility / dt ** 2, rhs_source, buf_cols,
                                 buf_vals, base, length, diag, rhs)
        indptr, nnz = k.exclusive_scan(length)
        cols = _empty(max(nnz, 1), np.int32)
        vals = _empty(max(nnz, 1))
        k.launch(k.compact, m)(buf_cols, base, indptr, cols)
        k.launch(k.compact, m)(buf_vals, base, indptr, vals)
        return {"indptr": indptr, "cols": cols, "vals": vals, "rhs": rhs, "diag": diag,
                "particle": particle, "known": known, "nnz": nnz}

    def solve(self, state: DeviceState, system: dict, info: StepInfo) -> None:
        """Jacobi-PCG (or plain CG, or Jacobi-PCG deflated by the subdomains'
        constants) warm-started from the last pressure (:func:`fluid.ppe.pcg`,
        :func:`fluid.ppe.deflated_pcg`: the same iterations); the result,
        negatives clamped, into ``state.pressure``."""
        s = self.settings
        particle, b = system["particle"], system["rhs"]
        m = particle.shape[0]
        x = _empty(m)
        if m:
            k.launch(k.gather, m)(state.pressure, particle, x)
        inv = _empty(m)
        k.launch(k.inverse_or_one, m)(system["diag"], s.preconditioner != "none", inv)
        coarse = self._coarse(state, system) if s.preconditioner == "deflation" and m else None
        it, res = self._pcg(system, b, inv, x, coarse)
        info.iterations, info.residual = it, res
        info.converged = res <= s.solver_tolerance
        pressure = system["known"]
        if m:
            k.launch(k.set_pressure, m)(x, particle, s.clamp_negative_pressure, pressure)
        state.arrays["pressure"] = pressure

    def _pcg(self, system: dict, b, inv, x, coarse: dict | None = None) -> tuple[int, float]:
        """CG on A x = b in place on x, preconditioned by ``inv`` and, given a
        ``coarse`` space (:meth:`_coarse`), deflated by it (:func:`fluid.ppe.pcg`,
        :func:`fluid.ppe.deflated_pcg`: the same iterations); (iterations, ‖r‖₂/‖b‖₂)."""
        s = self.settings
        m = b.shape[0]
        launch = k.launch
        bnorm = math.sqrt(_dot(b, b, _empty(m))) if m else 0.0
        if m == 0 or bnorm == 0.0:
            if m:
                k.launch(k.zero, m)(x)
            return 0, 0.0
        q, r, z, p, t1, t2 = (_empty(m) for _ in range(6))
        indptr, cols, vals = system["indptr"], system["cols"], system["vals"]
        launch(k.spmv, m)(indptr, cols, vals, x, q, t1)
        launch(k.residual, m)(b, q, inv, r, z, p, t1, t2)
        if coarse is not None:
            # the start's residual cleared of the coarse space, the first
            # direction kept A-orthogonal to it
            g = _empty(coarse["k"])
            launch(k.restrict, coarse["k"])(coarse["z_start"], coarse["z_order"], r, g)
            launch(k.prolong_add, m)(x, self._coarse_inverse(coarse, g), coarse["agg"], 1.0)
            launch(k.spmv, m)(indptr, cols, vals, x, q, t1)
            launch(k.residual, m)(b, q, inv, r, z, p, t1, t2)
            launch(k.prolong_add, m)(p, self._coarse_solve(coarse, z), coarse["agg"], -1.0)
        rz = k.sum_of(t1)
        rr = k.sum_of(t2)
        it = 0
        while math.sqrt(rr) > s.solver_tolerance * bnorm and it < s.max_iterations:
            launch(k.spmv, m)(indptr, cols, vals, p, q, t1)
            alpha = rz / k.sum_of(t1)
            launch(k.cg_update, m)(x, r, z, p, q, alpha, inv, t1, t2)
            rz_new = k.sum_of(t1)
            rr = k.sum_of(t2)
            if coarse is None:
                launch(k.cg_direction, m)(p, z, rz_new / rz)
            else:
                launch(k.deflated_direction, m)(p, z, rz_new / rz,
                                                self._coarse_solve(coarse, z), coarse["agg"])
            rz = rz_new
            it += 1
        return it, math.sqrt(rr) / bnorm

    def _coarse(self, state: DeviceState, system: dict) -> dict:
        """The coarse space of :class:`fluid.ppe.Deflation` for ``system``:
        the rows' subdomains (cubes of ``deflation_cell``, numbered in order of
        their first row, :func:`fluid.ppe.aggregate_rows`), Wᵀ = (A Z)ᵀ in CSR
        and the subdomains' rows, on the device; E = Zᵀ A Z, whose entries
        (a few per subdomain) come to the host to be factorised there."""
        s = self.settings
        particle = system["particle"]
        m = particle.shape[0]
        rows = _empty((m, 3))
        k.launch(k.gather_rows, m)(state.position, particle, rows)
        agg = _zeros(m, np.int32)
        n_sub = 1
        if not _any_nan(rows):  # else one subdomain: the domain check names the particle
            lo, hi = _bounds(rows)
            size = s.deflation_cell * s.spacing
            dims = np.floor((hi - lo) / size).astype(np.int64) + 1
            cell = _empty(m, np.int64)
            k.launch(k.cells, m)(rows, cuda.to_device(lo), size, cuda.to_device(dims), cell)
            first = cuda.to_device(np.full(int(np.prod(dims)), m, dtype=np.int64))
            k.launch(k.first_row, m)(cell, first)
            opens = _empty(m, np.bool_)
            k.launch(k.opens_cell, m)(cell, first, opens)
            offsets, n_sub = k.exclusive_scan(opens)
            k.launch(k.number_subdomains, m)(cell, first, offsets, agg)
        indptr, cols, vals = system["indptr"], system["cols"], system["vals"]
        nnz = system["nnz"]
        w_cols, w_vals, w_len = _empty(max(nnz, 1), np.int32), _empty(max(nnz, 1)), \
            _empty(m, np.int64)
        k.launch(k.coarse_rows, m)(indptr, cols, vals, agg, w_cols, w_vals, w_len)
        bucket, slot_row = _empty(nnz, np.int64), _empty(nnz, np.int32)
        k.launch(k.slot_subdomains, m)(indptr, w_cols, w_len, n_sub, bucket, slot_row)
        t_ptr, order = _sort_by(bucket, n_sub + 1)
        t_cols, t_vals = _empty(max(nnz, 1), np.int32), _empty(max(nnz, 1))
        k.launch(k.transpose_entries, nnz)(order, slot_row, w_vals, t_cols, t_vals)
        e_cols, e_vals, count = _empty(max(nnz, 1), np.int32), _empty(max(nnz, 1)), \
            _empty(n_sub, np.int64)
        k.launch(k.coarse_entries, n_sub)(t_ptr, t_cols, t_vals, agg, e_cols, e_vals, count)
        e_start, entries = k.exclusive_scan(count)
        out = [_empty(entries, np.int32), _empty(entries, np.int32), _empty(entries)]
        k.launch(k.gather_coarse, n_sub)(t_ptr, e_cols, e_vals, count, e_start, *out)
        factors = coarse_factors(*(a.copy_to_host() for a in out), n_sub)
        z_start, z_order = _sort_by(agg, n_sub)
        return {"agg": agg, "k": n_sub, "wt": (t_ptr[:n_sub + 1], t_cols, t_vals),
                "factors": factors, "z_start": z_start, "z_order": z_order}

    @staticmethod
    def _coarse_inverse(coarse: dict, g):
        """E⁻¹ g for a device vector g (k,): its k numbers solved on the host."""
        return cuda.to_device(coarse_solve(coarse["factors"], g.copy_to_host()))

    def _coarse_solve(self, coarse: dict, z):
        """E⁻¹ Wᵀ z on the device: Wᵀ z there, E⁻¹ on the host."""
        g = _empty(coarse["k"])
        k.launch(k.csr_apply, coarse["k"])(*coarse["wt"], z, g)
        return self._coarse_inverse(coarse, g)

    def correct(self, state: DeviceState, dt: float) -> None:
        """u' = −(Δt/ρ)∇p for FLUID (:meth:`fluid.Solver.correct`)."""
        s = self.settings
        ref = self.reference
        n = state.size
        near = state.neighbors.within()
        w = ref.weight_n
        p_min = _empty(n)
        k.launch(k.local_minimum, n)(state.position, state.kind, near.start, near.index,
                                     self._pressure_kinds, state.pressure, w.re, p_min)
        wall_sum, wall_moment = self._no_wall, self._no_moment
        if self._walls is not None:
            wall_sum, wall_moment = _empty((n, 3)), _empty((n, 3, 3))
            held = _empty(n)
            k.launch(k.wall_pressure, n)(state.position, state.kind, near.start, near.index,
                                         self._pressure_kinds, state.pressure, self._walls[0],
                                         w.re, s.spacing, s.density, self._gravity, held)
            k.launch(k.wall_gradient, n)(self._walls[0], held, p_min, s.spacing,
                                         s.density, self._gravity, wall_sum, wall_moment)
        grad = _empty((n, 3))
        k.launch(k.pressure_gradient, n)(state.position, state.kind, state.awake, near.start,
                                         near.index, self._pressure_kinds, state.pressure, p_min,
                                         w.re, w.dim / w.n0, w.dim, float(s.gradient_correction),
                                         wall_sum, wall_moment, grad)
        k.launch(k.correct, n)(state.position, state.velocity, state.kind, state.awake, grad, dt,
                               s.density, s.dimension == 2)

    def feed(self, state: DeviceState) -> int:
        """The inflow's end of a step (:meth:`fluid.boundaries.inflow.InflowBoundary.end_step`):
        the buffer past the plane becomes FLUID, new slabs come in behind;
        returns the particles added."""
        if self.inflow is None:
            return 0
        n = state.size
        crossed = _empty(n, np.int8)
        k.launch(k.cross_plane, n)(state.kind, state.position, self.inflow.inflow.x, crossed)
        if n and k.max_of(crossed):
            state.neighbors = None  # a list's rows depend on the kinds
        added = 0
        for slab in self.inflow.due_slabs(state):
            state.append(slab)
            added += slab.size
        return added

    def check_domain(self, state: DeviceState) -> int:
        """Raise SimulationError on a NaN or a leak (as
        :class:`fluid.boundaries.DomainFaces`); remove what left; returns
        the particles removed."""
        n = state.size
        f = self.faces
        status = _empty(n, np.int8)
        k.launch(k.domain_codes, n)(state.position, state.velocity, state.pressure, state.kind,
                                    self._table["contained"], self._lo, self._hi, f.wall_top,
                                    self._closed, f.tolerance, f.dimension, status)
        worst = int(k.max_of(status)) if n else pointwise.OK
        if worst >= pointwise.LEAKED:
            self._raise(state, status.copy_to_host())
        if worst != pointwise.LEFT:
            return 0
        keep = _empty(n, np.int8)
        k.launch(k.keep_flags, n)(status, pointwise.LEFT, keep)
        offsets, kept = k.exclusive_scan(keep)
        index = _empty(kept, np.int64)
        k.launch(k.kept_index, n)(keep, offsets, index)
        state.take(index)
        state.removed += n - kept
        return n - kept

    @staticmethod
    def _raise(state: DeviceState, status: np.ndarray) -> None:
        for code, problem in ((pointwise.NOT_FINITE, "non-finite value"),
                              (pointwise.LEAKED, "fluid leaked through a closed wall")):
            bad = np.flatnonzero(status == code)
            if bad.size:
                i = bad[0]
                raise SimulationError(f"{problem} ({bad.size} particles)", state.step + 1,
                                      state.time + 0.0, int(state.tag.copy_to_host()[i]),
                                      state.position.copy_to_host()[i])


def _copy(a):
    """A device copy of a device array."""
    out = cuda.device_array(a.shape, dtype=a.dtype)
    out.copy_to_device(a)
    return out


def _sort_by(bucket, n_buckets: int) -> tuple:
    """(start (n_buckets + 1,), order): the entries of ``bucket`` (n,) int64
    sorted by bucket, stably (the CPU's counting sort), on the device."""
    n = bucket.shape[0]
    count = _zeros(n_buckets, np.int64)
    k.launch(k.count_cells, n)(bucket, count)
    start, _ = k.exclusive_scan(count)
    fill = _copy(start[:n_buckets])
    order = _empty(n, np.int64)
    k.launch(k.fill_cells, n)(bucket, fill, order)
    k.launch(k.sort_cells, n_buckets)(start, order)
    return start, order


def _bounds(position) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) corner of the particles' bounding box, host (3,) each."""
    n = position.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    axis = _empty(n)
    for a in range(3):
        k.launch(k.component, n)(position, a, axis)
        lo[a] = k.min_of(axis, init=np.inf)
        hi[a] = k.max_of(axis, init=-np.inf)
    return lo, hi


def _any_nan(position) -> bool:
    """Whether some entry of a device (N, 3) array is NaN."""
    flags = _empty(position.shape[0], np.int8)
    k.launch(k.nan_flags, position.shape[0])(position, flags)
    return bool(k.max_of(flags))


def _dot(a, b, scratch) -> float:
    """a·b of two device vectors, through ``scratch`` (same length)."""
    k.launch(k.product, a.shape[0])(a, b, scratch)
    return k.sum_of(scratch)
