"""Inflow: a plane x = x0 that keeps supplying water of a given depth and velocity.

Upstream of the plane lies a buffer of INFLOW particles, at least one
interaction radius long, that move kinematically at the inflow velocity with a
prescribed hydrostatic pressure; the fluid downstream sees them as more water.
A buffer particle that crosses x0 becomes FLUID, and each time the newest slab
has moved one spacing a new lattice slab is added behind it, so the plane
delivers depth × velocity × width per unit time (a tsunami bore's sustained
supply; docs/cases.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import lattice_count, lattice_points
from .kinds import Kind
from .state import ParticleState, make_state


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

    def buffer_length(self, spacing: float, max_radius: float) -> float:
        """Length of the buffer upstream of x0 (m): whole slabs covering r_e."""
        return math.ceil(max_radius) * spacing

    def _slab_box(self, spacing: float):
        """The corners of one slab's cross-section, on a lattice column (x = l0/2)."""
        x = 0.5 * spacing
        return (x, self.y_range[0], self.floor), (x, self.y_range[1], self.floor + self.depth)

    def slab_count(self, spacing: float, dimension: int) -> int:
        """Particles in one slab; the plane adds velocity/l0 slabs per second."""
        return lattice_count(*self._slab_box(spacing), spacing, dimension)

    def buffer_count(self, spacing: float, dimension: int, max_radius: float) -> int:
        """Particles in the buffer, as :func:`initial_buffer` makes it."""
        return self.buffer_slabs(spacing, max_radius) * self.slab_count(spacing, dimension)

    def buffer_slabs(self, spacing: float, max_radius: float) -> int:
        """Slabs in the buffer: whole slabs covering r_e."""
        return int(round(self.buffer_length(spacing, max_radius) / spacing))

    def slab(self, x: float, spacing: float, dimension: int) -> ParticleState:
        """One lattice slab of INFLOW particles at x (m), moving at the inflow velocity."""
        pos = lattice_points(*self._slab_box(spacing), spacing, dimension)
        pos[:, 0] = x
        vel = np.zeros_like(pos)
        vel[:, 0] = self.velocity
        return make_state(pos, np.full(pos.shape[0], Kind.INFLOW), velocity=vel)

    def first_slab_x(self, spacing: float, max_radius: float) -> float:
        """x (m) of the upstream-most slab position of the buffer."""
        return self.x - self.buffer_length(spacing, max_radius) + 0.5 * spacing

    def pressure(self, z: np.ndarray, density: float, gravity: float) -> np.ndarray:
        """Hydrostatic pressure (Pa) at heights z (m); gravity is |g_z| (m/s²)."""
        return np.maximum(density * gravity * (self.floor + self.depth - z), 0.0)


def initial_buffer(inflow: Inflow, spacing: float, dimension: int,
                   max_radius: float) -> tuple[ParticleState, float]:
    """The full buffer at t = 0 and the x of its newest (upstream-most) slab."""
    x_first = inflow.first_slab_x(spacing, max_radius)
    slabs = [inflow.slab(x_first + k * spacing, spacing, dimension)
             for k in range(inflow.buffer_slabs(spacing, max_radius))]
    buffer = slabs[0]
    for s in slabs[1:]:
        buffer.append(s)
    return buffer, x_first


def feed(inflow: Inflow, state: ParticleState, spacing: float, max_radius: float,
         dimension: int) -> int:
    """Turn buffer particles past the plane into FLUID and add slabs behind the
    newest one as it moves on; returns the particles added."""
    crossed = (state.kind == Kind.INFLOW) & (state.position[:, 0] >= inflow.x)
    if crossed.any():
        state.kind[crossed] = Kind.FLUID
        state.neighbors = None  # a list's rows depend on the kinds
    first = inflow.first_slab_x(spacing, max_radius)
    added = 0
    while state.inflow_last_x - spacing >= first - 1e-9 * spacing:
        state.inflow_last_x -= spacing
        slab = inflow.slab(state.inflow_last_x, spacing, dimension)
        state.append(slab)
        added += slab.size
    return added
