"""One MPS step (Koshizuka & Oka 1996; SPEC §2) and Courant-limited advance.

A step k → k+1:
 1. u* = u + Δt(ν∇²u + g) for FLUID (walls and bodies enter the Laplacian with
    their own velocity: non-slip); r* = r + Δt u*; optional collision model.
 2. n* at r*; free surface where n* < β n0; p = 0 there.
 3. PPE over the unknowns with the standard or mixed (Tanaka & Masunaga 2010)
    source and the compressibility term; PCG warm-started from the last p.
 4. negative pressure clamped; u' = −(Δt/ρ)∇p for FLUID; u = u* + u';
    r = r* + Δt u'.
 5. inflow slabs, removal of fluid that left through open faces, and a check
    that nothing is NaN or leaked through a closed wall.

:meth:`Solver.step` does no I/O; :meth:`Solver.advance` splits a step into
substeps when the Courant number would exceed its cap.
"""

from __future__ import annotations

import functools
import importlib
import math
import time
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from . import kernels
from .bodies import BodyFrames, body_wrenches
from .geometry import Domain
from .inflow import Inflow
from .kinds import Kind
from .neighbors import NeighborList, bin_particles, max_displacement, neighbor_list
from .operators import (divergence, gradient, kind_mask, laplacian, lattice_constants,
                        lattice_neighbor_count, local_minimum, number_density)
from .ppe import assemble, pcg
from .settings import Settings
from .state import ParticleState

STAGES = ("neighbors", "explicit", "assembly", "solve", "correction")
_ALL = kind_mask(Kind.FLUID, Kind.WALL, Kind.DUMMY, Kind.BODY, Kind.INFLOW)
_NON_DUMMY = kind_mask(Kind.FLUID, Kind.WALL, Kind.BODY, Kind.INFLOW)


class SimulationError(RuntimeError):
    """The run cannot go on: a NaN, or fluid through a closed wall.

    Attributes: step, time (s), particle (its tag), position (m, (3,)).
    """

    def __init__(self, problem: str, step: int, time_s: float, particle: int,
                 position: np.ndarray):
        self.step = step
        self.time = time_s
        self.particle = particle
        self.position = np.asarray(position)
        super().__init__(f"{problem} at step {step}, t = {time_s:.6g} s: particle {particle} "
                         f"at {np.array2string(self.position, precision=4)}")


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


@functools.cache
def blas_on_one_thread() -> None:
    """Limit BLAS (NumPy's OpenBLAS) to one thread, for the whole process (once:
    every Solver calls it, the limit outlives them).

    Idle OpenBLAS workers spin for a while after every call — the rotation of a
    block's particles is one — and take the cores from Numba's threads: beside
    them the PPE solve of a 50k-particle dam break took 3.5× longer on 2 cores
    (docs/fluid.md). The solver's own parallelism is Numba's. SciPy's OpenBLAS,
    which Numba calls for ``np.dot`` in compiled code, is loaded first so that
    the limit reaches it too.
    """
    importlib.import_module("scipy.linalg")
    threadpool_limits(limits=1, user_api="blas")


class Solver:
    """The MPS solver for one particle system.

    Args:
        settings: numerical and physical settings.
        domain: where fluid may be (closed walls, open faces, wall top).
        inflow: an optional inflow plane.
        outflow_x: optional plane x (m) beyond which fluid is removed.
    """

    def __init__(self, settings: Settings, domain: Domain, inflow: Inflow | None = None,
                 outflow_x: float | None = None):
        blas_on_one_thread()
        self.settings = settings
        self.domain = domain
        self.inflow = inflow
        self.outflow_x = outflow_x
        s = settings
        l0 = s.spacing
        self.re_n = s.radius_density * l0
        self.re_lap = s.laplacian_radius * l0
        self.n0, _ = lattice_constants(s.radius_density, s.dimension)
        self.n0_lap, lam = lattice_constants(s.laplacian_radius, s.dimension)
        self.lam_lap = lam * l0 * l0
        self.list_radius = (s.max_radius + s.neighbor_skin) * l0
        full = lattice_neighbor_count(s.radius_density, s.dimension)
        ratio = s.surface_neighbor_ratio
        self.min_count = 0 if ratio is None else int(math.ceil(ratio * full))
        self.asymmetry_n0 = (s.surface_asymmetry or 0.0) * self.n0
        self._lo = np.asarray(domain.lo, dtype=np.float64)
        self._hi = np.asarray(domain.hi, dtype=np.float64)
        if outflow_x is not None:
            self._hi[0] = min(self._hi[0], outflow_x)
        closed = list(domain.closed)
        if outflow_x is not None:
            closed[1] = False
        self._closed = np.asarray(closed, dtype=np.bool_)
        self._gravity = np.asarray(s.gravity, dtype=np.float64)
        self._neighbors: NeighborList | None = None
        self._token = None

    # ----------------------------------------------------------------- neighbours
    def _token_of(self, state: ParticleState):
        return (id(state), state.size, state.step)

    def neighbors(self, state: ParticleState) -> NeighborList:
        """A neighbour list valid at the current positions (rebuilt when needed)."""
        self._refresh(state, reorder=True)
        return self._neighbors

    def _refresh(self, state: ParticleState, reorder: bool) -> int:
        """Make the list valid at the current positions; return rebuilds done (0/1).

        A list is a pure function of ``state.build_position`` and the storage
        order, so a restored state rebuilds exactly the list it had.
        """
        if self._token != self._token_of(state) or self._neighbors is None:
            if not np.isnan(state.build_position).any():
                self._neighbors = neighbor_list(state.build_position, state.kind,
                                                self.list_radius)
            else:
                self._neighbors = None
        stale = self._neighbors is None
        if not stale:
            moved = max_displacement(state.position, state.build_position)
            stale = 2.0 * moved >= self.settings.neighbor_skin * self.settings.spacing
        if stale:
            grid = bin_particles(state.position, state.kind, self.list_radius)
            if reorder:
                state.take(grid.order)
                grid = bin_particles(state.position, state.kind, self.list_radius)
            self._neighbors = neighbor_list(state.position, state.kind, self.list_radius, grid)
            state.build_position = state.position.copy()
        self._token = self._token_of(state)
        return int(stale)

    # ----------------------------------------------------------------------- step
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

        Body particles stay where the caller placed them; the returned wrench
        is the time average over the substeps. ``stop``, a callable asked after
        every substep but the last, ends the advance early when it returns true
        (a stop request): :attr:`AdvanceInfo.dt` then says how far it went.
        """
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"time step dt must be a finite number > 0 (got {dt!r})")
        n = self.substeps(state, dt)
        steps = []
        for k in range(n):
            steps.append(self.step(state, dt / n, bodies))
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
        s = self.settings
        info = StepInfo(dt=dt)
        clock = time.perf_counter()

        def lap(stage):
            nonlocal clock
            now = time.perf_counter()
            info.seconds[stage] += now - clock
            clock = now

        info.rebuilt = self._refresh(state, reorder=True)
        nl = self._neighbors
        fluid = np.flatnonzero(state.kind == Kind.FLUID)
        lap("neighbors")

        n_k = self._explicit(state, nl, fluid, dt)
        lap("explicit")
        info.rebuilt += self._refresh(state, reorder=False)
        nl = self._neighbors
        lap("neighbors")

        system = self._pressure_system(state, nl, dt, n_k)
        info.unknowns = system[5].size
        info.surface = int(np.count_nonzero(state.free_surface))
        lap("assembly")

        self._solve(state, system, info)
        lap("solve")

        grad_p = np.zeros_like(state.position)
        p_min = np.empty(state.size)
        local_minimum(state.position, nl.start, nl.index, state.kind, _NON_DUMMY,
                      state.pressure, self.re_n, p_min)
        gradient(state.position, nl.start, nl.index, state.kind, _NON_DUMMY, state.pressure,
                 p_min, self.re_n, self.n0, s.dimension, fluid, grad_p,
                 float(s.gradient_correction))
        if bodies is not None:
            info.force, info.torque = body_wrenches(state, nl, bodies, s.spacing, self.re_n,
                                                    s.dimension)
        kernels.correct(state.position, state.velocity, grad_p, dt, s.density, fluid)
        if s.dimension == 2:
            # nothing restores y in 2D: round-off from the bodies' poses would grow
            # exponentially (pressure pushes apart along y) and tear the plane up
            state.position[fluid, 1] = 0.0
            state.velocity[fluid, 1] = 0.0
        lap("correction")

        info.added, converted = self._feed_inflow(state, dt)
        info.removed = self._check_domain(state)
        state.time += dt
        state.step += 1
        if info.added or info.removed or converted:
            self._token = None
        else:
            self._token = self._token_of(state)
        lap("correction")
        return info

    def _explicit(self, state, nl, fluid, dt):
        """Viscosity and gravity, r*, collisions; returns n^k for the mixed source."""
        s = self.settings
        n_k = None
        if s.pressure_source == "mixed":
            n_k = np.zeros(state.size)
            number_density(state.position, nl.start, nl.index, self.re_n, n_k)
        lap_u = np.empty((0, 3))
        if s.viscosity > 0:
            lap_u = np.zeros_like(state.velocity)
            laplacian(state.position, nl.start, nl.index, state.kind, _ALL, state.velocity,
                      self.re_lap, self.n0_lap, self.lam_lap, s.dimension, fluid, lap_u)
        kernels.add_gravity_and_viscosity(state.velocity, lap_u, s.kinematic_viscosity,
                                          self._gravity, dt, fluid)
        kernels.move_fluid(state.position, state.velocity, state.kind, dt)
        if self.inflow is not None:
            state.inflow_last_x += dt * self.inflow.velocity
        if s.collision:
            kernels.collide(state.position, state.velocity, nl.start, nl.index, state.kind,
                            s.collision_distance * s.spacing, s.restitution, dt, fluid)
        return n_k

    def _known_pressure(self, state):
        """Pressure of the particles that are not unknowns: 0, or hydrostatic in the inflow."""
        known = np.zeros(state.size)
        if self.inflow is not None:
            buf = np.flatnonzero(state.kind == Kind.INFLOW)
            known[buf] = self.inflow.pressure(state.position[buf, 2], self.settings.density,
                                              abs(self._gravity[2]))
        return known

    def _pressure_system(self, state, nl, dt, n_k):
        s = self.settings
        n_star = state.number_density
        number_density(state.position, nl.start, nl.index, self.re_n, n_star)
        unknown = np.empty(state.size, dtype=np.bool_)
        imposed = np.empty(state.size, dtype=np.bool_)
        kernels.classify(state.position, nl.start, nl.index, state.kind, n_star,
                         s.surface_beta * self.n0, self.re_n, self.re_lap, self.min_count,
                         self.asymmetry_n0, unknown, state.free_surface, imposed)
        gamma = s.relaxation
        if s.pressure_source == "standard":
            source = gamma * s.density / dt ** 2 * (n_star - self.n0) / self.n0
        else:
            div = np.zeros(state.size)
            rows = np.flatnonzero(unknown)
            divergence(state.position, nl.start, nl.index, state.kind, _ALL, state.velocity,
                       self.re_n, self.n0, s.dimension, rows, div)
            source = (-(1.0 - gamma) * s.density / dt * div
                      + gamma * s.density / dt ** 2 * (n_k - self.n0) / self.n0)
        coef = 2.0 * s.dimension / (self.lam_lap * self.n0_lap)
        shift = s.density * s.compressibility / dt ** 2
        known = self._known_pressure(state)
        system = assemble(state.position, nl.start, nl.index, unknown, imposed, known,
                          self.re_lap, coef, shift, source[unknown])
        return system + (known,)

    def _solve(self, state, system, info):
        s = self.settings
        indptr, cols, vals, b, diag, particle, known = system
        x = np.ascontiguousarray(state.pressure[particle])
        inv = 1.0 / diag if s.preconditioner == "jacobi" else np.ones_like(diag)
        it, res = pcg(indptr, cols, vals, b, inv, x, s.solver_tolerance, s.max_iterations)
        info.iterations, info.residual = int(it), float(res)
        info.converged = res <= s.solver_tolerance
        p = known
        p[particle] = x
        if s.clamp_negative_pressure:
            np.maximum(p, 0.0, out=p)
        state.pressure = p

    # ---------------------------------------------------------- inflow / domain
    def _feed_inflow(self, state, dt) -> tuple[int, int]:
        """Turn buffer particles past the plane into FLUID; add slabs behind.

        Returns (particles added, particles turned into FLUID)."""
        if self.inflow is None:
            return 0, 0
        inf = self.inflow
        l0 = self.settings.spacing
        crossed = (state.kind == Kind.INFLOW) & (state.position[:, 0] >= inf.x)
        state.kind[crossed] = Kind.FLUID
        converted = int(np.count_nonzero(crossed))
        first = inf.first_slab_x(l0, self.settings.max_radius)
        added = 0
        while state.inflow_last_x - l0 >= first - 1e-9 * l0:
            state.inflow_last_x -= l0
            slab = inf.slab(state.inflow_last_x, l0, self.settings.dimension)
            state.append(slab)
            added += slab.size
        return added, converted

    def _check_domain(self, state) -> int:
        """Remove fluid that left through open faces; raise on NaN or leaks."""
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
