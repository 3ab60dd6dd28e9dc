"""Inflow: a plane x = x0 that keeps supplying water of a given depth and velocity.

Upstream of the plane lies a buffer of INFLOW particles, at least one
interaction radius long, that move kinematically at the inflow velocity with a
prescribed hydrostatic pressure; the fluid downstream sees them as more water.
A buffer particle that crosses x0 becomes FLUID, and each time the newest slab
has moved one spacing a new lattice slab is added behind it, so the plane
delivers depth × velocity × width per unit time (a tsunami bore's sustained
supply; docs/explanation/cases.md). The part keeps the newest slab's x in
``state.boundary["inflow"]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ..kinds import P_IMPOSED, ROW_NEVER, Kind
from ..lattice import Lattice
from ..pointwise import CPU as at
from ..pointwise import INFLOW_KIND
from ..state import ParticleState, make_state
from .base import Boundary, KindRole

#: buffer particles: water to their neighbours, moved at the inflow velocity,
#: kept in the domain, a disturbance that wakes dormant water; their pressure
#: is imposed (hydrostatic)
INFLOW_ROLE = KindRole(Kind.INFLOW, ROW_NEVER, P_IMPOSED, water=True, moves=True,
                       contained=True, disturbs=True)


@dataclass(frozen=True)
class Inflow:
    """An inflow plane.

    Attributes:
        x: the plane x = x0 (m); water enters in +x.
        depth: water depth supplied (m) above ``floor``.
        velocity: inflow speed (m/s), > 0.
        y_range: (y_lo, y_hi) (m) across the channel; ignored in 2D.
        floor: floor height (m).
    """

    x: float
    depth: float
    velocity: float
    y_range: tuple[float, float] = (0.0, 0.0)
    floor: float = 0.0

    def __post_init__(self) -> None:
        for name in ("depth", "velocity"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"inflow '{name}' must be a finite number > 0 (got {value!r})")

    def buffer_length(self, lattice: Lattice) -> float:
        """Length of the buffer upstream of x0 (m): whole slabs covering r_e."""
        return math.ceil(lattice.max_radius) * lattice.spacing

    def _slab_box(self, spacing: float):
        """The corners of one slab's cross-section, on a lattice column (x = l0/2)."""
        x = 0.5 * spacing
        return (x, self.y_range[0], self.floor), (x, self.y_range[1], self.floor + self.depth)

    def slab_count(self, lattice: Lattice) -> int:
        """Particles in one slab; the plane adds velocity/l0 slabs per second."""
        return lattice.count(*self._slab_box(lattice.spacing))

    def buffer_count(self, lattice: Lattice) -> int:
        """Particles in the buffer, as :func:`initial_buffer` makes it."""
        return self.buffer_slabs(lattice) * self.slab_count(lattice)

    def buffer_slabs(self, lattice: Lattice) -> int:
        """Slabs in the buffer: whole slabs covering r_e."""
        return int(round(self.buffer_length(lattice) / lattice.spacing))

    def slab(self, x: float, lattice: Lattice) -> ParticleState:
        """One lattice slab of INFLOW particles at x (m), moving at the inflow velocity."""
        pos = lattice.points(*self._slab_box(lattice.spacing))
        pos[:, 0] = x
        vel = np.zeros_like(pos)
        vel[:, 0] = self.velocity
        return make_state(pos, np.full(pos.shape[0], Kind.INFLOW), velocity=vel)

    def first_slab_x(self, lattice: Lattice) -> float:
        """x (m) of the upstream-most slab position of the buffer."""
        return self.x - self.buffer_length(lattice) + 0.5 * lattice.spacing

    @property
    def top(self) -> float:
        """The supplied water's surface (m): ``floor + depth``."""
        return self.floor + self.depth


def initial_buffer(inflow: Inflow, lattice: Lattice) -> ParticleState:
    """The full buffer at t = 0 (its newest, upstream-most slab at
    :meth:`fluid.Inflow.first_slab_x`)."""
    x_first = inflow.first_slab_x(lattice)
    slabs = [inflow.slab(x_first + k * lattice.spacing, lattice)
             for k in range(inflow.buffer_slabs(lattice))]
    buffer = slabs[0]
    for s in slabs[1:]:
        buffer.append(s)
    return buffer


class InflowBoundary(Boundary):
    """The inflow plane as a boundary part.

    Args:
        inflow: the plane.
        lattice: the particles' lattice (slabs are one spacing apart).
        density: the water's density (kg/m³), for the buffer's pressure.
        gravity: ``|g_z|`` (m/s²).
    """

    name = "inflow"
    roles = (INFLOW_ROLE,)

    def __init__(self, inflow: Inflow, lattice: Lattice, density: float, gravity: float):
        self.inflow = inflow
        self.lattice = lattice
        self.density = density
        self.gravity = gravity

    def newest(self, state: ParticleState) -> dict:
        """``{"last_x": x}``: the x (m) of the newest slab, the initial buffer's
        (:func:`initial_buffer`) at first."""
        return self.own(state, {"last_x": self.inflow.first_slab_x(self.lattice)})

    def after_move(self, state: ParticleState, dt: float) -> None:
        """The newest slab moved on with the buffer."""
        self.newest(state)["last_x"] += dt * self.inflow.velocity

    def known_pressure(self, state: ParticleState, known: np.ndarray) -> None:
        """The buffer's hydrostatic pressure (:func:`fluid.pointwise.hydrostatic_at`)."""
        _buffer_pressure(state.kind, state.position, self.density, self.gravity,
                         self.inflow.top, known)

    def due_slabs(self, state) -> list[ParticleState]:
        """The slabs to add behind the newest one, which has moved on (its x
        in ``state.boundary`` updated): one per spacing it moved."""
        spacing = self.lattice.spacing
        first = self.inflow.first_slab_x(self.lattice)
        newest = self.newest(state)
        slabs = []
        while newest["last_x"] - spacing >= first - 1e-9 * spacing:
            newest["last_x"] -= spacing
            slabs.append(self.inflow.slab(newest["last_x"], self.lattice))
        return slabs

    def end_step(self, state: ParticleState) -> tuple[int, int]:
        """Turn buffer particles past the plane into FLUID and add slabs behind
        the newest one as it moves on; returns (particles added, 0)."""
        crossed = np.empty(state.size, dtype=np.bool_)
        _crossed(state.kind, state.position, self.inflow.x, crossed)
        if crossed.any():
            state.kind[crossed] = Kind.FLUID
            state.neighbors = None  # a list's rows depend on the kinds
        added = 0
        for slab in self.due_slabs(state):
            state.append(slab)
            added += slab.size
        return added, 0


@njit(cache=True, parallel=True)
def _buffer_pressure(kind, position, density, gravity, top, known):
    """known[i] = the hydrostatic pressure at every INFLOW particle i."""
    for i in prange(kind.shape[0]):
        if kind[i] == INFLOW_KIND:
            known[i] = at.hydrostatic_at(position, i, density, gravity, top)


@njit(cache=True, parallel=True)
def _crossed(kind, position, x, out):
    """out[i]: INFLOW particle i is at or past the plane x (m)."""
    for i in prange(kind.shape[0]):
        out[i] = at.crossed_at(kind, position, i, x)
