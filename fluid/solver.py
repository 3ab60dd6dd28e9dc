"""One MPS step (Koshizuka & Oka 1996; docs/method.md) and Courant-limited advance.

:meth:`Solver.step` is a chain of public stages over the particle state, in
this order:

 0. :meth:`~Solver.update_dormancy` — with ``Settings.dormancy``, still water
    far from every disturbance sleeps until one comes near (:mod:`fluid.dormancy`);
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
 7. inflow slabs (:func:`fluid.inflow.feed`), removal of fluid that left
    through open faces, and a check that nothing is NaN or leaked through a
    closed wall (:meth:`~Solver.check_domain`).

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
from .bodies import BodyFrames, body_wrenches, place_bodies
from .dormancy import update_dormancy
from .geometry import Domain
from .inflow import Inflow, feed
from .kinds import ALL_KINDS, PRESSURE_KINDS, Kind
from .neighbors import bin_particles, max_displacement, neighbor_list
from .operators import (divergence, gradient, laplacian, lattice_constants, local_minimum,
                        number_density)
from .ppe import Deflation, aggregate_rows, assemble, deflated_pcg, pcg
from .settings import Settings
from .state import ParticleState, SimulationError

#: the stages of a step, as :attr:`StepInfo.seconds` names them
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
        added, removed: particles added by the inflow, removed at open faces.
        woken: particles that woke or fell asleep (:mod:`fluid.dormancy`).
        seconds: wall time per stage (keys :data:`STAGES`).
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
    """The PPE A p = b over the unknown particles (docs/method.md).

    Attributes:
        indptr, cols, vals: A in CSR, M rows, the diagonal first in each row.
        source: b, shape (M,).
        diagonal: A's diagonal, shape (M,).
        unknowns: (M,) particle index of each row.
        known: (N,) pressure (Pa) of the particles that are not unknowns.
        imposed: (N,) bool, the particles whose known pressure enters A p = b.
    """

    indptr: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    source: np.ndarray
    diagonal: np.ndarray
    unknowns: np.ndarray
    known: np.ndarray
    imposed: np.ndarray

    def matrix(self) -> scipy.sparse.csr_matrix:
        """A as a SciPy CSR matrix (M, M)."""
        m = self.source.size
        return scipy.sparse.csr_matrix((self.vals, self.cols, self.indptr), shape=(m, m))


@functools.cache
def blas_on_one_thread() -> None:
    """Limit BLAS (NumPy's OpenBLAS) to one thread, for the whole process (once:
    every Solver calls it, the limit outlives them).

    Idle OpenBLAS workers spin after every call and take the cores from Numba's
    threads (docs/fluid.md). The solver's own parallelism is Numba's. SciPy's
    OpenBLAS, which Numba calls for ``np.dot`` in compiled code, is loaded
    first so that the limit reaches it too.
    """
    importlib.import_module("scipy.linalg")
    threadpool_limits(limits=1, user_api="blas")


class _StageClock:
    """Adds the wall time of ``with clock(stage):`` blocks to a StepInfo's seconds."""

    def __init__(self, seconds: dict):
        self.seconds = seconds

    @contextlib.contextmanager
    def __call__(self, stage: str):
        started = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[stage] += time.perf_counter() - started


class Solver:
    """The MPS solver for one particle system.

    Args:
        settings: numerical and physical settings.
        domain: where fluid may be (closed walls, open faces, wall top).
        inflow: an optional inflow plane.
    """

    def __init__(self, settings: Settings, domain: Domain, inflow: Inflow | None = None):
        blas_on_one_thread()
        self.settings = settings
        self.lattice = settings.lattice
        self.domain = domain
        self.inflow = inflow
        s = settings
        l0 = s.spacing
        self.re_n = s.radius_density * l0
        self.re_lap = s.laplacian_radius * l0
        self.n0, _ = lattice_constants(s.radius_density, s.dimension)
        self.n0_lap, lam = lattice_constants(s.laplacian_radius, s.dimension)
        self.lam_lap = lam * l0 * l0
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
        self.asymmetry_n0 = (s.surface_asymmetry or 0.0) * self.n0
        self._lo = np.asarray(domain.lo, dtype=np.float64)
        self._hi = np.asarray(domain.hi, dtype=np.float64)
        self._closed = np.asarray(domain.closed, dtype=np.bool_)
        self._gravity = np.asarray(s.gravity, dtype=np.float64)

    # ----------------------------------------------------------------- stepping
    def substeps(self, state: ParticleState, dt: float) -> int:
        """Substeps needed so that u_max·Δt/l0 stays below the Courant cap."""
        moving = state.kind != Kind.WALL
        speed = float(np.sqrt((state.velocity[moving] ** 2).sum(axis=1)).max()) \
            if moving.any() else 0.0
        speed += float(np.linalg.norm(self._gravity)) * dt
        limit = self.settings.courant * self.settings.spacing
        return max(1, math.ceil(speed * dt / limit - 1e-12))

    def advance(self, state: ParticleState, dt: float, bodies: BodyFrames | None = None,
                stop=None) -> AdvanceInfo:
        """Advance by ``dt`` (s), in as many equal substeps as the Courant cap needs.

        Body particles start where the caller placed them (``bodies``' poses)
        and move on with the bodies' velocities: substep k sees each body
        where it is k·dt/n later (:meth:`BodyFrames.advanced`), so that the
        fluid meets a moving body as it moves, not held for dt and then
        displaced by v·dt at once (which alternated the pressure on a sliding
        block between substeps, docs/method.md). The returned wrench is the
        time average over the substeps. ``stop``, a callable asked after
        every substep but the last, ends the advance early when it returns true
        (a stop request): :attr:`AdvanceInfo.dt` then says how far it went.
        """
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"time step dt must be a finite number > 0 (got {dt!r})")
        n = self.substeps(state, dt)
        moving = bodies is not None and bodies.moving()
        steps = []
        for k in range(n):
            frames = bodies
            if moving and k > 0:
                frames = bodies.advanced(k * dt / n)
                place_bodies(state, frames)
            steps.append(self.step(state, dt / n, frames))
            if k < n - 1 and stop is not None and stop():
                break
        b = 0 if bodies is None else bodies.count
        m = len(steps)
        force = sum((s.force for s in steps), np.zeros((b, 3))) / m
        torque = sum((s.torque for s in steps), np.zeros((b, 3))) / m
        return AdvanceInfo(steps, force, torque, dt if m == n else m * (dt / n))

    def step(self, state: ParticleState, dt: float,
             bodies: BodyFrames | None = None) -> StepInfo:
        """One MPS step of length ``dt`` (s), in place on ``state``.

        Raises:
            SimulationError: a NaN appeared or fluid passed through a closed wall.
        """
        info = StepInfo(dt=dt)
        clock = _StageClock(info.seconds)
        with clock("dormancy"):
            info.woken = self.update_dormancy(state)
        with clock("neighbors"):
            info.rebuilt = self.update_neighbors(state, reorder=True)
        with clock("explicit"):
            n_k = self.explicit(state, dt)
        with clock("neighbors"):
            info.rebuilt += self.update_neighbors(state, reorder=False)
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
                info.force, info.torque = body_wrenches(state, state.neighbors.within(), bodies,
                                                        self.settings.spacing, self.re_n,
                                                        self.settings.dimension)
        with clock("correction"):
            self.correct(state, dt)
        with clock("inflow"):
            if self.inflow is not None:
                info.added = feed(self.inflow, state, self.lattice)
        with clock("domain"):
            info.removed = self.check_domain(state)
        state.time += dt
        state.step += 1
        return info

    # ------------------------------------------------------------------- stages
    def update_dormancy(self, state: ParticleState) -> int:
        """Choose the dormant regions once (at ``dormancy_after``), then wake what
        a disturbance comes near (:mod:`fluid.dormancy`); returns the particles
        that changed. Nothing with ``dormancy`` off."""
        s = self.settings
        if not s.dormancy:
            return 0
        # not before one whole step: the sleepers keep the pressure it gave them
        start = (not state.dormancy_started and state.step >= 1
                 and state.time >= s.dormancy_after - 1e-12)
        if not (start or state.dormancy_started):
            return 0
        state.dormancy_started = True
        return update_dormancy(state, s.dormancy_margin * s.spacing, s.dormancy_speed, start)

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
                                            self.list_radius, awake=state.awake,
                                            capacity=self.list_capacity,
                                            near_radius=self.near_radius)
        stale = state.neighbors is None
        if not stale:
            moved = max_displacement(state.position, state.build_position)
            stale = 2.0 * moved >= self.settings.neighbor_skin * self.settings.spacing
        if stale:
            grid = bin_particles(state.position, state.kind, self.list_radius, state.awake)
            if reorder:
                state.take(grid.order)
                grid = bin_particles(state.position, state.kind, self.list_radius, state.awake)
            state.neighbors = neighbor_list(state.position, state.kind, self.list_radius, grid,
                                            capacity=self.list_capacity,
                                            near_radius=self.near_radius)
            state.build_position = state.position.copy()
        return int(stale)

    def explicit(self, state: ParticleState, dt: float) -> np.ndarray | None:
        """Viscosity and gravity, r*, collisions; returns n^k (N,) for the mixed
        source (None for the standard one)."""
        s = self.settings
        nl = state.neighbors
        near = nl.within()
        fluid = self.moving_fluid(state)
        n_k = None
        if s.pressure_source == "mixed":
            n_k = np.zeros(state.size)
            number_density(state.position, near.start, near.index, self.re_n, n_k)
        lap_u = np.empty((0, 3))
        if s.viscosity > 0:
            lap_u = np.zeros_like(state.velocity)
            laplacian(state.position, nl.start, nl.index, state.kind, ALL_KINDS, state.velocity,
                      self.re_lap, self.n0_lap, self.lam_lap, s.dimension, fluid, lap_u)
        kernels.add_gravity_and_viscosity(state.velocity, lap_u, s.kinematic_viscosity,
                                          self._gravity, dt, fluid)
        kernels.move_fluid(state.position, state.velocity, state.kind, state.awake, dt)
        if self.inflow is not None:
            state.inflow_last_x += dt * self.inflow.velocity
        if s.collision:
            kernels.collide(state.position, state.velocity, near.start, near.index, state.kind,
                            s.collision_distance * s.spacing, s.restitution, dt, fluid)
        return n_k

    @staticmethod
    def moving_fluid(state: ParticleState) -> np.ndarray:
        """Indices of the awake FLUID particles: the ones the step moves."""
        return np.flatnonzero((state.kind == Kind.FLUID) & state.awake)

    def free_surface(self, state: ParticleState) -> PressureRoles:
        """n* at the current positions (into ``state.number_density``), the free
        surface (``state.free_surface``) and each particle's role in the PPE."""
        nl = state.neighbors
        near = nl.within()
        n_star = state.number_density
        asleep = np.flatnonzero(~state.awake)
        frozen = n_star[asleep]
        number_density(state.position, near.start, near.index, self.re_n, n_star)
        n_star[asleep] = frozen
        roles = PressureRoles(np.empty(state.size, dtype=np.bool_),
                              np.empty(state.size, dtype=np.bool_))
        kernels.classify(state.position, nl.start, nl.index, state.kind, state.awake, n_star,
                         self.settings.surface_beta * self.n0, self.re_n, self.re_lap,
                         self.asymmetry_n0, roles.unknown, state.free_surface, roles.imposed)
        return roles

    def pose_pressure_system(self, state: ParticleState, dt: float) -> PressureSystem:
        """The first half of a step, for looking at its PPE: the neighbour
        list, the explicit part (in place on ``state``), the free surface, and
        the system the step would solve next."""
        self.update_dormancy(state)
        self.update_neighbors(state)
        n_k = self.explicit(state, dt)
        self.update_neighbors(state, reorder=False)
        return self.pressure_system(state, dt, n_k, self.free_surface(state))

    def known_pressure(self, state: ParticleState) -> np.ndarray:
        """(N,) pressure (Pa) of the particles that are not unknowns: 0,
        hydrostatic in the inflow buffer, frozen where dormant."""
        known = np.where(state.awake, 0.0, state.pressure)
        if self.inflow is not None:
            buf = np.flatnonzero(state.kind == Kind.INFLOW)
            known[buf] = self.inflow.pressure(state.position[buf, 2], self.settings.density,
                                              abs(self._gravity[2]))
        return known

    def pressure_system(self, state: ParticleState, dt: float, n_k: np.ndarray | None,
                        roles: PressureRoles) -> PressureSystem:
        """The PPE of this step (after :meth:`free_surface`)."""
        s = self.settings
        nl = state.neighbors
        n_star = state.number_density
        gamma = s.relaxation
        if s.pressure_source == "standard":
            source = gamma * s.density / dt ** 2 * (n_star - self.n0) / self.n0
        else:
            div = np.zeros(state.size)
            rows = np.flatnonzero(roles.unknown)
            near = nl.within()
            divergence(state.position, near.start, near.index, state.kind, ALL_KINDS,
                       state.velocity, self.re_n, self.n0, s.dimension, rows, div)
            source = (-(1.0 - gamma) * s.density / dt * div
                      + gamma * s.density / dt ** 2 * (n_k - self.n0) / self.n0)
        coef = 2.0 * s.dimension / (self.lam_lap * self.n0_lap)
        shift = s.density * s.compressibility / dt ** 2
        known = self.known_pressure(state)
        indptr, cols, vals, b, diag, unknowns = assemble(
            state.position, nl.start, nl.index, roles.unknown, roles.imposed, known,
            self.re_lap, coef, shift, source[roles.unknown])
        return PressureSystem(indptr, cols, vals, b, diag, unknowns, known, roles.imposed)

    def solve(self, state: ParticleState, system: PressureSystem, info: StepInfo) -> None:
        """PCG on the system, warm-started from ``state.pressure``; the result
        (known pressures elsewhere, negatives clamped) into ``state.pressure``."""
        s = self.settings
        x = np.ascontiguousarray(state.pressure[system.unknowns])
        diag = system.diagonal
        inv = np.ones_like(diag) if s.preconditioner == "none" else 1.0 / diag
        matrix = (system.indptr, system.cols, system.vals)
        if s.preconditioner == "deflation":
            agg = aggregate_rows(state.position, system.unknowns, s.deflation_cell * s.spacing)
            it, res = deflated_pcg(*matrix, system.source, inv, x, s.solver_tolerance,
                                   s.max_iterations, Deflation(*matrix, agg))
        else:
            it, res = pcg(*matrix, system.source, inv, x, s.solver_tolerance, s.max_iterations)
        info.iterations, info.residual = int(it), float(res)
        info.converged = res <= s.solver_tolerance
        p = system.known
        p[system.unknowns] = x
        if s.clamp_negative_pressure:
            np.maximum(p, 0.0, out=p)
        state.pressure = p

    def correct(self, state: ParticleState, dt: float) -> None:
        """u' = −(Δt/ρ)∇p for FLUID (DUMMY left out of the gradient); u += u';
        r += Δt u'."""
        s = self.settings
        nl = state.neighbors.within()
        fluid = self.moving_fluid(state)
        grad_p = np.zeros_like(state.position)
        p_min = np.empty(state.size)
        local_minimum(state.position, nl.start, nl.index, state.kind, PRESSURE_KINDS,
                      state.pressure, self.re_n, p_min)
        gradient(state.position, nl.start, nl.index, state.kind, PRESSURE_KINDS,
                 state.pressure, p_min, self.re_n, self.n0, s.dimension, fluid, grad_p,
                 float(s.gradient_correction))
        kernels.correct(state.position, state.velocity, grad_p, dt, s.density, fluid)
        if s.dimension == 2:
            # nothing restores y in 2D: round-off from the bodies' poses would grow
            # exponentially (pressure pushes apart along y) and tear the plane up
            state.position[fluid, 1] = 0.0
            state.velocity[fluid, 1] = 0.0

    def check_domain(self, state: ParticleState) -> int:
        """Remove fluid that left through open faces (returns how many); raise
        SimulationError on NaN or on fluid leaked through a closed wall."""
        d = self.domain
        status = np.empty(state.size, dtype=np.int8)
        kernels.check_domain(state.position, state.velocity, state.pressure, state.kind,
                             self._lo, self._hi, d.wall_top, self._closed, d.leak_tolerance,
                             d.dimension, status)
        for code, problem in ((kernels.NOT_FINITE, "non-finite value"),
                              (kernels.LEAKED, "fluid leaked through a closed wall")):
            bad = np.flatnonzero(status == code)
            if bad.size:
                i = bad[0]
                raise SimulationError(f"{problem} ({bad.size} particles)", state.step + 1,
                                      state.time + 0.0, int(state.tag[i]), state.position[i])
        gone = status == kernels.LEFT
        n_gone = int(np.count_nonzero(gone))
        if n_gone:
            state.take(np.flatnonzero(~gone))
            state.removed += n_gone
        return n_gone
