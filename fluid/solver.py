"""One MPS step (Koshizuka & Oka 1996; docs/explanation/method.md) and Courant-limited advance.

:meth:`Solver.step` is a chain of public stages over the particle state, in
this order:

 0. :meth:`~Solver.begin_step` — the boundary parts' start of a step: with
    ``Settings.dormancy``, still water far from every disturbance sleeps
    until one comes near (:mod:`fluid.boundaries.dormancy`);
 1. :meth:`~Solver.update_neighbors` — the Verlet list (``state.neighbors``),
    rebuilt and re-sorted by cell when some particle moved half the skin;
 2. :meth:`~Solver.explicit` — u* = u + Δt(ν∇²u + g) for FLUID (walls and
    bodies enter the Laplacian with their own velocity: non-slip);
    r* = r + Δt u*; the optional collision model;
 3. :meth:`~Solver.free_surface` — n* at r*; the free surface where
    n* < β n0; which particles are pressure unknowns, which impose theirs;
 4. :meth:`~Solver.pressure_system` — the PPE as a :class:`PressureSystem`
    (standard or mixed source, Tanaka & Masunaga 2010; compressibility);
 5. :meth:`~Solver.solve` — PCG warm-started from the last pressure; negative
    pressure clamped;
 6. :meth:`~Solver.correct` — u' = −(Δt/ρ)∇p for FLUID; u = u* + u';
    r = r* + Δt u'; the pressure wrench on the bodies;
 7. :meth:`~Solver.end_step` — the boundary parts' end of a step, in order:
    inflow slabs (:mod:`fluid.boundaries.inflow`), then a check that nothing
    is NaN or leaked through a closed wall and the removal of fluid that left
    through open faces (:mod:`fluid.boundaries.domain`).

Each boundary (walls, domain faces, inflow, bodies, dormancy) is a part of
:mod:`fluid.boundaries` with one interface; the roles of their particle kinds
are compiled into the :class:`fluid.boundaries.KindTable` the kernels read.

:meth:`Solver.step` does no I/O; :meth:`Solver.advance` splits a step into
substeps when the Courant number would exceed its cap.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse
from threadpoolctl import threadpool_limits

from . import kernels
from .args import make_weight
from .boundaries import (FLUID_ROLE, BodyFrames, BodyParticles, Boundary, DomainFaces, Dormancy,
                         Inflow, InflowBoundary, SurfaceWallPart, WallParticles, kind_table,
                         place_bodies)
from .boundaries.surfaces import (ASYMMETRY, DENSITY, MOMENT, add_wall_divergence, add_wall_lever,
                                  add_wall_viscous, wall_gradient, wall_pressure)
from .geometry import Domain
from .kinds import ALL_KINDS, Kind
from .neighbors import bin_particles, max_displacement, neighbor_list
from .operators import NO_WALL, divergence, gradient, laplacian, local_minimum, number_density
from .ppe import Csr, Deflation, Known, Poisson, Stop, aggregate_rows, assemble, deflated_pcg, pcg
from .settings import Settings
from .state import ParticleState

#: the stages of a step, as ``StepInfo.seconds`` names them
STAGES = ("dormancy", "neighbors", "explicit", "free_surface", "assembly", "solve", "correction",
          "bodies", "inflow", "domain")



@dataclass
class StepInfo:
    """What one step did.

    Attributes:
        dt: step length (s).
        iterations: PCG iterations.
        residual: final relative residual ‖r‖₂/‖b‖₂.
        converged: whether the residual met the tolerance.
        unknowns: PPE size.
        surface: FLUID particles on the free surface.
        rebuilt: neighbour-list rebuilds this step (0, 1 or 2).
        added: particles the inflow added.
        removed: particles removed at open faces.
        woken: particles that woke or fell asleep (:mod:`fluid.boundaries.dormancy`).
        list_capacity: row slots of the one-scan neighbour search.
        list_overflow: rows of the lists built this step that held more
            neighbours than ``list_capacity`` (each such build scanned twice).
        seconds: wall time per stage (keys :data:`fluid.solver.STAGES`).
        force, torque: (B, 3) pressure wrench on each body (zero without bodies).
    """

    dt: float
    iterations: int = 0
    residual: float = 0.0
    converged: bool = True
    unknowns: int = 0
    surface: int = 0
    rebuilt: int = 0
    added: int = 0
    removed: int = 0
    woken: int = 0
    list_capacity: int = 0
    list_overflow: int = 0
    seconds: dict = field(default_factory=lambda: dict.fromkeys(STAGES, 0.0))
    force: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    torque: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


@dataclass
class AdvanceInfo:
    """What :meth:`Solver.advance` did over one requested step.

    Attributes:
        steps: the substeps' :class:`StepInfo`.
        force, torque: (B, 3) time-averaged body wrench over the substeps.
        dt: time advanced (s): the requested step, or less when stopped early.
    """

    steps: list
    force: np.ndarray
    torque: np.ndarray
    dt: float

    @property
    def substeps(self) -> int:
        """Number of substeps taken."""
        return len(self.steps)


@dataclass
class PressureRoles:
    """What each particle is to the pressure solve (the free-surface stage).

    Attributes:
        unknown: (N,) bool, pressure unknowns: interior FLUID, wetted WALL/BODY.
        imposed: (N,) bool, particles whose known pressure enters their unknown
            neighbours' rows: free-surface FLUID and dry WALL/BODY (p = 0),
            INFLOW (hydrostatic). DUMMY, and boundary particles out of the
            fluid's reach, are neither.
    """

    unknown: np.ndarray
    imposed: np.ndarray


@dataclass
class PressureSystem:
    """The PPE A p = b over the unknown particles (docs/explanation/method.md).

    Attributes:
        csr: A (:class:`fluid.ppe.Csr`), M rows, the diagonal first in each row.
        source: b, shape (M,).
        diagonal: A's diagonal, shape (M,).
        unknowns: (M,) particle index of each row.
        known: (N,) pressure (Pa) of the particles that are not unknowns.
        imposed: (N,) bool, the particles whose known pressure enters A p = b.
    """

    csr: Csr
    source: np.ndarray
    diagonal: np.ndarray
    unknowns: np.ndarray
    known: np.ndarray
    imposed: np.ndarray

    def matrix(self) -> scipy.sparse.csr_matrix:
        """A as a SciPy CSR matrix (M, M)."""
        m = self.source.size
        return scipy.sparse.csr_matrix((self.csr.vals, self.csr.cols, self.csr.indptr),
                                       shape=(m, m))


@functools.cache
def blas_on_one_thread() -> None:
    """Limit BLAS (NumPy's OpenBLAS) to one thread, for the whole process (once:
    every Solver calls it, the limit outlives them).

    Idle OpenBLAS workers spin after every call and take the cores from Numba's
    threads (docs/results/performance.md). The solver's own parallelism is Numba's. SciPy's
    OpenBLAS, which Numba calls for ``np.dot`` in compiled code, is loaded
    first so that the limit reaches it too.
    """
    importlib.import_module("scipy.linalg")
    threadpool_limits(limits=1, user_api="blas")


def courant_substeps(speed: float, dt: float, gravity: np.ndarray, settings: Settings) -> int:
    """Substeps of a step ``dt`` (s) that keep u_max·Δt/l0 below the Courant
    cap, where u_max is the fastest particle's ``speed`` (m/s) plus what
    ``gravity`` (3,) adds over the step."""
    speed += float(np.linalg.norm(gravity)) * dt
    limit = settings.courant * settings.spacing
    return max(1, math.ceil(speed * dt / limit - 1e-12))


def make_solver(settings: Settings, domain: Domain, inflow: Inflow | None = None,
                fixed_boxes=()):
    """The solver of ``settings.device``: a :class:`Solver`, or on ``"cuda"`` a
    ``fluid.gpu.CudaSolver``. Both take and give a state through ``resident``
    and ``host``."""
    if settings.device == "cuda":
        from .gpu import CudaSolver
        return CudaSolver(settings, domain, inflow, fixed_boxes)
    return Solver(settings, domain, inflow, fixed_boxes)


def advance_in_substeps(solver, state, dt: float, bodies: BodyFrames | None = None,
                        stop=None) -> AdvanceInfo:
    """:meth:`Solver.advance` for any solver that has ``substeps(state, dt)``,
    ``step(state, dt, frames)`` and ``place_bodies(state, frames)`` (the CPU's
    and the GPU's)."""
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"time step dt must be a finite number > 0 (got {dt!r})")
    n = solver.substeps(state, dt)
    moving = bodies is not None and bodies.moving()
    steps = []
    for k in range(n):
        frames = bodies
        if moving and k > 0:
            frames = bodies.advanced(k * dt / n)
            solver.place_bodies(state, frames)
        steps.append(solver.step(state, dt / n, frames))
        if k < n - 1 and stop is not None and stop():
            break
    b = 0 if bodies is None else bodies.count
    m = len(steps)
    force = sum((s.force for s in steps), np.zeros((b, 3))) / m
    torque = sum((s.torque for s in steps), np.zeros((b, 3))) / m
    return AdvanceInfo(steps, force, torque, dt if m == n else m * (dt / n))


class StageClock:
    """Adds the wall time of ``with clock(stage):`` blocks to a StepInfo's
    seconds; ``sync``, where given, is called at the end of each block first
    (a device's ``synchronize``, so that its queued work counts)."""

    def __init__(self, seconds: dict, sync=None):
        self.seconds = seconds
        self.sync = sync

    @contextlib.contextmanager
    def __call__(self, stage: str):
        started = time.perf_counter()
        try:
            yield
        finally:
            if self.sync is not None:
                self.sync()
            self.seconds[stage] += time.perf_counter() - started


class Solver:
    """The MPS solver for one particle system.

    Args:
        settings: numerical and physical settings.
        domain: where fluid may be (closed walls, open faces, wall top).
        inflow: an optional inflow plane.
        fixed_boxes: (body id, :class:`fluid.boundaries.surfaces.Box`) of each
            fixed block that is a surface, not particles (``walls =
            "surfaces"`` only); its pressure wrench is that body's.

    Attributes:
        kinds: the :class:`fluid.boundaries.KindTable` of its parts.
        boundaries: its boundary parts, in the order their hooks run.
        bodies: the body part (its wrench, :meth:`fluid.boundaries.bodies.BodyParticles.wrenches`).
        inflow: the inflow part, or None.
    """

    def __init__(self, settings: Settings, domain: Domain, inflow: Inflow | None = None,
                 fixed_boxes=()):
        if settings.device != "cpu":
            raise ValueError(f"settings.device = {settings.device!r}: fluid.Solver runs on the "
                             "CPU; fluid.make_solver makes the solver of a device")
        blas_on_one_thread()
        if fixed_boxes and settings.walls != "surfaces":
            raise ValueError("fixed_boxes need walls = 'surfaces' (with particle walls a fixed "
                             "block is particles)")
        self.settings = settings
        self.lattice = settings.lattice
        self.domain = domain
        s = settings
        l0 = s.spacing
        #: the weight of number density, gradient, divergence and body faces
        self.weight_n = make_weight(s.radius_density, l0, s.dimension)
        #: the weight of the Laplacians (viscosity, PPE)
        self.weight_lap = make_weight(s.laplacian_radius, l0, s.dimension)
        self.list_radius = (s.max_radius + s.neighbor_skin) * l0
        #: the cut list for the operators of r_e = radius_density (None: the
        #: list itself serves them)
        near = (s.radius_density + s.neighbor_skin) * l0
        self.near_radius = near if near < self.list_radius - 1e-12 * l0 else None
        reach = s.max_radius + s.neighbor_skin
        lattice_count = (4.0 / 3.0 * math.pi * reach ** 3 if s.dimension == 3
                         else math.pi * reach ** 2)
        #: row slots of the one-scan neighbour search: room for 50 % compression
        self.list_capacity = int(1.5 * lattice_count) + 16
        self.surface_test = kernels.SurfaceTest(
            s.surface_beta * self.weight_n.n0, self.weight_n.re, self.weight_lap.re,
            (s.surface_asymmetry or 0.0) * self.weight_n.n0)
        self._gravity = np.asarray(s.gravity, dtype=np.float64)
        #: the surface walls' sums at the positions of the PPE (free_surface to correct)
        self._walls = None
        self.boundaries, self.kinds = self._parts(domain, inflow, tuple(fixed_boxes))

    def _parts(self, domain: Domain, inflow: Inflow | None, fixed_boxes: tuple):
        """(parts, kind table): walls, bodies, the inflow, the domain faces,
        dormancy — in the order their hooks run (inflow slabs are added before
        the domain check: they are part of the step's particles)."""
        s = self.settings
        kinds = kind_table([FLUID_ROLE, *WallParticles.roles, *BodyParticles.roles,
                            *(InflowBoundary.roles if inflow is not None else ())])
        #: the kinds that carry a pressure (the gradient's and the body faces' use_kind)
        self.pressure_kinds = kinds.in_pressure()
        self.bodies = BodyParticles(s.spacing, self.weight_n.re, s.dimension, self.pressure_kinds)
        self.inflow = None if inflow is None else InflowBoundary(
            inflow, self.lattice, s.density, abs(float(self._gravity[2])))
        parts: list[Boundary] = [WallParticles(), self.bodies]
        #: the domain's faces as surfaces (``walls = "surfaces"``), or None
        self.surfaces = None
        if s.walls == "surfaces":
            self.surfaces = SurfaceWallPart(domain, s.spacing, s.radius_density,
                                            s.laplacian_radius, s.dimension,
                                            s.collision_distance, s.restitution, fixed_boxes,
                                            s.density, self._gravity)
            parts.append(self.surfaces)
        if self.inflow is not None:
            parts.append(self.inflow)
        parts.append(DomainFaces(domain, kinds.contained))
        if s.dormancy:
            parts.append(Dormancy(s, kinds))
        return tuple(parts), kinds

    # ----------------------------------------------------------------- stepping
    def substeps(self, state: ParticleState, dt: float) -> int:
        """Substeps needed so that u_max·Δt/l0 stays below the Courant cap
        (:func:`fluid.solver.courant_substeps` of the fastest particle that is not WALL)."""
        moving = state.kind != Kind.WALL
        speed = float(np.sqrt((state.velocity[moving] ** 2).sum(axis=1)).max()) \
            if moving.any() else 0.0
        return courant_substeps(speed, dt, self._gravity, self.settings)

    def advance(self, state: ParticleState, dt: float, bodies: BodyFrames | None = None,
                stop=None) -> AdvanceInfo:
        """Advance by ``dt`` (s), in as many equal substeps as the Courant cap needs.

        Body particles start where the caller placed them (``bodies``' poses)
        and move on with the bodies' velocities: substep k sees each body
        where it is k·dt/n later (:meth:`fluid.BodyFrames.advanced`), so that the
        fluid meets a moving body as it moves, not held for dt and then
        displaced by v·dt at once (which alternated the pressure on a sliding
        block between substeps, docs/explanation/method.md). The returned wrench is the
        time average over the substeps. ``stop``, a callable asked after
        every substep but the last, ends the advance early when it returns true
        (a stop request): ``AdvanceInfo.dt`` then says how far it went.
        """
        return advance_in_substeps(self, state, dt, bodies, stop)

    place_bodies = staticmethod(place_bodies)

    @staticmethod
    def host(state: ParticleState) -> ParticleState:
        """The state as host arrays: ``state`` itself on the CPU."""
        return state

    @staticmethod
    def resident(state: ParticleState) -> ParticleState:
        """A host state made this solver's: ``state`` itself on the CPU."""
        return state

    @staticmethod
    def fluid_in_box(state: ParticleState, lo, hi) -> tuple[np.ndarray, np.ndarray]:
        """The positions (M, 3) (m) and pressures (M,) (Pa), as host arrays in
        particle order, of the FLUID particles inside the axis-aligned box
        ``lo`` … ``hi`` ((3,) each, m): what a reader of the fluid near one
        place needs, without the whole state (on a GPU only these cross)."""
        inside = np.empty(state.size, dtype=np.bool_)
        kernels.fluid_in_box(state.position, state.kind, np.asarray(lo, dtype=np.float64),
                             np.asarray(hi, dtype=np.float64), inside)
        return state.position[inside], state.pressure[inside]

    def step(self, state: ParticleState, dt: float,
             bodies: BodyFrames | None = None) -> StepInfo:
        """One MPS step of length ``dt`` (s), in place on ``state``.

        Raises:
            SimulationError: a NaN appeared or fluid passed through a closed wall.
        """
        info = StepInfo(dt=dt, list_capacity=self.list_capacity)
        clock = StageClock(info.seconds)
        with clock("dormancy"):
            info.woken = self.begin_step(state)
        with clock("neighbors"):
            self._count_rebuild(info, self.update_neighbors(state, reorder=True), state)
        with clock("explicit"):
            n_k = self.explicit(state, dt)
        with clock("neighbors"):
            self._count_rebuild(info, self.update_neighbors(state, reorder=False), state)
        with clock("free_surface"):
            roles = self.free_surface(state)
            info.surface = int(np.count_nonzero(state.free_surface))
        with clock("assembly"):
            system = self.pressure_system(state, dt, n_k, roles)
            info.unknowns = system.unknowns.size
        with clock("solve"):
            self.solve(state, system, info)
        with clock("bodies"):
            if bodies is not None:
                info.force, info.torque = self.bodies.wrenches(state, state.neighbors.within().rows,
                                                               bodies)
                if self.surfaces is not None:
                    self.surfaces.add_wrenches(functools.partial(self.fluid_in_box, state),
                                               info.force, info.torque, bodies.needs_force)
        with clock("correction"):
            self.correct(state, dt)
        self.end_step(state, info)
        state.time += dt
        state.step += 1
        return info

    @staticmethod
    def _count_rebuild(info: StepInfo, rebuilt: int, state: ParticleState) -> None:
        """Add a rebuild, and its list's overflowing rows, to ``info``."""
        info.rebuilt += rebuilt
        if rebuilt:
            info.list_overflow += state.neighbors.overflow

    # ------------------------------------------------------------------- stages
    def begin_step(self, state: ParticleState) -> int:
        """The boundary parts' start of a step (dormancy chooses the dormant
        regions once, at ``dormancy_after``, then wakes what a disturbance
        comes near); returns the particles that changed."""
        return sum(part.begin_step(state) for part in self.boundaries)

    def end_step(self, state: ParticleState, info: StepInfo) -> None:
        """The boundary parts' end of a step, in order: the inflow's slabs
        (timed as stage "inflow"), the domain check and what left the domain
        (stage "domain"); the particles added and removed into ``info``."""
        for part in self.boundaries:
            started = time.perf_counter()
            added, removed = part.end_step(state)
            stage = "inflow" if part is self.inflow else "domain"
            info.seconds[stage] += time.perf_counter() - started
            info.added += added
            info.removed += removed

    def update_neighbors(self, state: ParticleState, reorder: bool = True) -> int:
        """Make ``state.neighbors`` valid at the current positions; returns the
        rebuilds done (0 or 1).

        A state without a list (new, copied, reordered, grown or shrunk) gets
        the list of its ``build_position`` first, so that a restored state goes
        on with exactly the list it had. The list is rebuilt when some particle
        moved half the skin; ``reorder`` then also re-sorts the particles by cell.
        """
        if state.neighbors is None and not np.isnan(state.build_position).any():
            state.neighbors = neighbor_list(state.build_position, state.kind,
                                            self.list_radius, self.kinds, awake=state.awake,
                                            capacity=self.list_capacity,
                                            near_radius=self.near_radius)
        stale = state.neighbors is None
        if not stale:
            moved = max_displacement(state.position, state.build_position)
            stale = 2.0 * moved >= self.settings.neighbor_skin * self.settings.spacing
        if stale:
            water = self.kinds.water
            grid = bin_particles(state.position, state.kind, self.list_radius, water, state.awake)
            if reorder:
                state.take(grid.order)
                grid = bin_particles(state.position, state.kind, self.list_radius, water,
                                     state.awake)
            state.neighbors = neighbor_list(state.position, state.kind, self.list_radius,
                                            self.kinds, grid, capacity=self.list_capacity,
                                            near_radius=self.near_radius)
            state.build_position = state.position.copy()
        return int(stale)

    def explicit(self, state: ParticleState, dt: float) -> np.ndarray | None:
        """Viscosity and gravity, r*, collisions; returns n^k (N,) for the mixed
        source (None for the standard one)."""
        s = self.settings
        nl = state.neighbors
        near = nl.within().rows
        fluid = self.moving_fluid(state)
        particles = state.particles()
        n_k = None
        walls = self.surfaces.at(state.position) if self.surfaces is not None else None
        if s.pressure_source == "mixed":
            n_k = np.zeros(state.size)
            number_density(state.position, near, self.weight_n, n_k)
            if walls is not None:
                n_k += walls[0][:, DENSITY]
        lap_u = np.empty((0, 3))
        if s.viscosity > 0:
            lap_u = np.zeros_like(state.velocity)
            laplacian(particles, nl.rows, ALL_KINDS, state.velocity, self.weight_lap, fluid,
                      lap_u)
            if walls is not None:
                lap = self.weight_lap
                add_wall_viscous(walls[1], state.velocity, fluid,
                                 2.0 * s.dimension / (lap.lam * lap.n0), lap_u)
        kernels.add_gravity_and_viscosity(state.velocity, lap_u, s.kinematic_viscosity,
                                          self._gravity, dt, fluid)
        kernels.move_fluid(particles, self.kinds.moves, dt)
        if s.collision:
            kernels.collide(particles, near,
                            kernels.Collision(s.collision_distance * s.spacing, s.restitution),
                            dt, fluid)
        for part in self.boundaries:
            part.after_move(state, dt)
        return n_k

    @staticmethod
    def moving_fluid(state: ParticleState) -> np.ndarray:
        """Indices of the awake FLUID particles: the ones the step moves."""
        return np.flatnonzero((state.kind == Kind.FLUID) & state.awake)

    def free_surface(self, state: ParticleState) -> PressureRoles:
        """n* at the current positions (into ``state.number_density``), the free
        surface (``state.free_surface``) and each particle's role in the PPE."""
        nl = state.neighbors
        n_star = state.number_density
        asleep = np.flatnonzero(~state.awake)
        frozen = n_star[asleep]
        number_density(state.position, nl.within().rows, self.weight_n, n_star)
        asymmetry = np.zeros((0, 3))
        self._walls = None
        if self.surfaces is not None:
            self._walls = self.surfaces.at(state.position)
            n_star += self._walls[0][:, DENSITY]
            asymmetry = self._walls[0][:, ASYMMETRY]
        n_star[asleep] = frozen
        roles = PressureRoles(np.empty(state.size, dtype=np.bool_),
                              np.empty(state.size, dtype=np.bool_))
        kernels.classify(state.particles(), nl.rows, n_star, self.kinds, self.surface_test,
                         kernels.RoleArrays(roles.unknown, state.free_surface, roles.imposed),
                         np.ascontiguousarray(asymmetry))
        return roles

    def pose_pressure_system(self, state: ParticleState, dt: float) -> PressureSystem:
        """The first half of a step, for looking at its PPE: the neighbour
        list, the explicit part (in place on ``state``), the free surface, and
        the system the step would solve next."""
        self.begin_step(state)
        self.update_neighbors(state)
        n_k = self.explicit(state, dt)
        self.update_neighbors(state, reorder=False)
        return self.pressure_system(state, dt, n_k, self.free_surface(state))

    def known_pressure(self, state: ParticleState) -> np.ndarray:
        """(N,) pressure (Pa) of the particles that are not unknowns: 0, or
        what a boundary part imposes (hydrostatic in the inflow buffer, frozen
        where dormant)."""
        known = np.zeros(state.size)
        for part in self.boundaries:
            part.known_pressure(state, known)
        return known

    def pressure_system(self, state: ParticleState, dt: float, n_k: np.ndarray | None,
                        roles: PressureRoles) -> PressureSystem:
        """The PPE of this step (after :meth:`free_surface`)."""
        s = self.settings
        nl = state.neighbors
        n_star = state.number_density
        n0 = self.weight_n.n0
        gamma = s.relaxation
        if s.pressure_source == "standard":
            source = gamma * s.density / dt ** 2 * (n_star - n0) / n0
        else:
            div = np.zeros(state.size)
            rows = np.flatnonzero(roles.unknown)
            divergence(state.particles(), nl.within().rows, ALL_KINDS, state.velocity,
                       self.weight_n, rows, div)
            if self._walls is not None:
                add_wall_divergence(self._walls[0], state.velocity, rows,
                                    s.dimension / n0 / s.spacing, div)
            source = (-(1.0 - gamma) * s.density / dt * div
                      + gamma * s.density / dt ** 2 * (n_k - n0) / n0)
        lap = self.weight_lap
        poisson = Poisson(lap.re, 2.0 * s.dimension / (lap.lam * lap.n0),
                          s.density * s.compressibility / dt ** 2)
        known = self.known_pressure(state)
        rhs = source[roles.unknown]
        if self._walls is not None:
            # the wall sites' pressure, hydrostatic from the particle's
            # (p_w = p_i + ρ g·r_iw), leaves a known Σ_w (p_w − p_i) w_iw
            add_wall_lever(self._walls[1], np.flatnonzero(roles.unknown), s.spacing,
                           self._gravity, poisson.coef * s.density, rhs)
        matrix, b, diag, unknowns = assemble(state.position, nl.rows, roles.unknown,
                                             Known(roles.imposed, known), poisson, rhs)
        return PressureSystem(matrix, b, diag, unknowns, known, roles.imposed)

    def solve(self, state: ParticleState, system: PressureSystem, info: StepInfo) -> None:
        """PCG on the system, warm-started from ``state.pressure``; the result
        (known pressures elsewhere, negatives clamped) into ``state.pressure``."""
        s = self.settings
        x = np.ascontiguousarray(state.pressure[system.unknowns])
        diag = system.diagonal
        inv = np.ones_like(diag) if s.preconditioner == "none" else 1.0 / diag
        stop = Stop(s.solver_tolerance, s.max_iterations)
        if s.preconditioner == "deflation":
            agg = aggregate_rows(state.position, system.unknowns, s.deflation_cell * s.spacing)
            it, res = deflated_pcg(system.csr, system.source, inv, x, stop,
                                   Deflation(system.csr, agg))
        else:
            it, res = pcg(system.csr, system.source, inv, x, stop)
        info.iterations, info.residual = int(it), float(res)
        info.converged = res <= s.solver_tolerance
        p = system.known
        p[system.unknowns] = x
        if s.clamp_negative_pressure:
            np.maximum(p, 0.0, out=p)
        state.pressure = p

    def correct(self, state: ParticleState, dt: float) -> None:
        """u' = −(Δt/ρ)∇p for FLUID (kinds without a pressure left out of the
        gradient); u += u'; r += Δt u'."""
        s = self.settings
        near = state.neighbors.within().rows
        fluid = self.moving_fluid(state)
        grad_p = np.zeros_like(state.position)
        p_min = np.empty(state.size)
        particles = state.particles()
        local_minimum(particles, near, self.pressure_kinds, state.pressure, self.weight_n, p_min)
        wall = NO_WALL
        if self._walls is not None:
            sums = self._walls[0]
            wall_sum = np.empty_like(state.position)
            held = np.empty(state.size)
            wall_pressure(particles, near, self.pressure_kinds, state.pressure, sums,
                          self.weight_n.re, s.spacing, s.density, self._gravity, held)
            wall_gradient(sums, held, p_min, s.spacing, s.density, self._gravity, wall_sum)
            wall = (wall_sum, np.ascontiguousarray(sums[:, MOMENT].reshape(-1, 3, 3)))
        gradient(particles, near, self.pressure_kinds, state.pressure, p_min, self.weight_n, fluid,
                 grad_p, float(s.gradient_correction), *wall)
        kernels.correct(particles, grad_p, dt, s.density, fluid)
        if s.dimension == 2:
            # nothing restores y in 2D: round-off from the bodies' poses would grow
            # exponentially (pressure pushes apart along y) and tear the plane up
            state.position[fluid, 1] = 0.0
            state.velocity[fluid, 1] = 0.0
