"""Numba kernels of the MPS step that are not general operators: the explicit
update, the collision model, free-surface detection and the pressure
correction. Formulas: Koshizuka & Oka (1996), docs/explanation/method.md. The kinds each
kernel treats come from the boundary parts' :class:`fluid.boundaries.KindTable`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .pointwise import CPU as at


class Collision(NamedTuple):
    """The collision model's constants: pairs closer than ``distance`` (m)
    collide with restitution coefficient ``restitution``."""

    distance: float
    restitution: float


class SurfaceTest(NamedTuple):
    """How :func:`classify` finds the free surface and the wetted boundary.

    Attributes:
        beta_n0: β n0, the number density below which a particle is on the surface.
        re_n: r_e of the number density (m).
        re_lap: r_e of the Laplacian (m): a boundary particle with water this
            close is wetted.
        asymmetry_n0: the neighbour-asymmetry threshold times n0 (0: no test).
    """

    beta_n0: float
    re_n: float
    re_lap: float
    asymmetry_n0: float


class RoleArrays(NamedTuple):
    """The outputs of :func:`classify`, each (N,) bool: the pressure
    ``unknown`` s, the FLUID on the free ``surface``, and the particles whose
    known pressure is ``imposed`` on their unknown neighbours."""

    unknown: np.ndarray
    surface: np.ndarray
    imposed: np.ndarray


@njit(cache=True, parallel=True)
def move_fluid(particles, moves, dt):
    """r += Δt u for the awake particles of the kinds that ``moves`` ((K,) bool)."""
    position, velocity = particles.position, particles.velocity
    kind, awake = particles.kind, particles.awake
    for i in prange(position.shape[0]):
        if awake[i] and moves[kind[i]]:
            at.move_at(position, velocity, i, dt)


@njit(cache=True, parallel=True)
def add_gravity_and_viscosity(velocity, laplacian_u, nu, gravity, dt, targets):
    """u* = u + Δt (ν ∇²u + g) at the FLUID ``targets``; laplacian_u may be empty (ν = 0)."""
    viscous = laplacian_u.shape[0] > 0
    for q in prange(targets.shape[0]):
        at.accelerate_at(velocity, laplacian_u, targets[q], nu, gravity, dt, viscous)


@njit(cache=True, parallel=True)
def collide(particles, rows, collision, dt, targets):
    """Short-range collision model (MPS-Basic) for the FLUID ``targets``.

    Pairs closer than ``collision.distance`` (m) that approach lose the
    approaching part of their relative normal velocity, with restitution e: a
    FLUID partner shares the exchange (equal masses), any other partner takes
    none of it (infinite mass). Positions move by Δt times the velocity change.
    """
    position, velocity, kind = particles.position, particles.velocity, particles.kind
    start, index = rows.start, rows.index
    new_v = np.empty((targets.shape[0], 3))
    d2 = collision.distance * collision.distance
    for q in prange(targets.shape[0]):
        new_v[q, 0], new_v[q, 1], new_v[q, 2] = at.collide_at(
            position, velocity, kind, start, index, targets[q], d2, collision.restitution)
    for q in prange(targets.shape[0]):
        at.shift_velocity_at(position, velocity, targets[q], new_v[q, 0], new_v[q, 1],
                             new_v[q, 2], dt)


@njit(cache=True, parallel=True)
def classify(particles, rows, n_star, table, test, out, wall_asymmetry):
    """Which particles are pressure unknowns, which FLUID lies on the surface, and
    which particles impose their known pressure on their unknown neighbours,
    into ``out`` (:class:`RoleArrays`), by each kind's pressure role in
    ``table`` (:class:`fluid.boundaries.KindTable`).

    Free surface (FLUID): on the surface where n* < β n0, unless
    (asymmetry_n0 > 0) its neighbours surround it, |Σ w_ij r_ij/|r_ij|| <
    asymmetry_n0 with n* at least half of β n0
    (:data:`fluid.pointwise.SURROUNDED`). Wetted (WALL/BODY): an unknown
    where n* ≥ β n0 and some particle of a water kind lies within re_lap (a
    boundary particle no water can feel is left out); below β n0, or without
    a neighbour list of its own, it is dry and imposes p = 0. Imposed
    (INFLOW): its known pressure. None (DUMMY), and dense boundary particles
    out of the water's reach, are left out of the PPE. A dormant particle
    with a role imposes its frozen pressure and keeps its surface flag.
    ``wall_asymmetry`` (N, 3): the surface walls' Σ w r/‖r‖ (dimensionless),
    or (0, 3) for none.
    """
    position, kind, awake = particles.position, particles.kind, particles.awake
    start, index = rows.start, rows.index
    unknown, surface, imposed = out.unknown, out.surface, out.imposed
    pressure_role, water = table.pressure, table.water
    walls = wall_asymmetry.shape[0] > 0
    for i in prange(position.shape[0]):
        sx = sy = sz = 0.0
        if walls:
            sx, sy, sz = wall_asymmetry[i, 0], wall_asymmetry[i, 1], wall_asymmetry[i, 2]
        unknown[i], surface[i], imposed[i] = at.classify_at(
            position, kind, awake, start, index, n_star, pressure_role, water, i,
            surface[i], test.beta_n0, test.re_n, test.re_lap, test.asymmetry_n0, sx, sy, sz)


@njit(cache=True, parallel=True)
def correct(particles, grad_p, dt, density, targets):
    """u' = −(Δt/ρ)∇p; u += u'; r += Δt u' at the FLUID ``targets``."""
    position, velocity = particles.position, particles.velocity
    for q in prange(targets.shape[0]):
        at.correct_at(position, velocity, grad_p, targets[q], dt, density)


@njit(cache=True, parallel=True)
def fluid_in_box(position, kind, lo, hi, out):
    """out (N,) bool: which particles are FLUID inside the box ``lo`` … ``hi``
    ((3,) each, m)."""
    for i in prange(position.shape[0]):
        out[i] = at.fluid_in_box_at(position, kind, i, lo, hi)
