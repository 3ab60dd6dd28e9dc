"""Numba kernels of the MPS step that are not general operators: the explicit
update, the collision model, free-surface detection and the pressure
correction. Formulas: Koshizuka & Oka (1996), docs/explanation/method.md. The kinds each
kernel treats come from the boundary parts' :class:`fluid.boundaries.KindTable`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .kinds import P_FREE_SURFACE, P_IMPOSED, P_NONE, Kind
from .operators import offset

FLUID = np.int8(Kind.FLUID)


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
            for a in range(3):
                position[i, a] += dt * velocity[i, a]


@njit(cache=True, parallel=True)
def add_gravity_and_viscosity(velocity, laplacian_u, nu, gravity, dt, targets):
    """u* = u + Δt (ν ∇²u + g) at the FLUID ``targets``; laplacian_u may be empty (ν = 0)."""
    viscous = laplacian_u.shape[0] > 0
    for q in prange(targets.shape[0]):
        i = targets[q]
        for a in range(3):
            acc = gravity[a]
            if viscous:
                acc += nu * laplacian_u[i, a]
            velocity[i, a] += dt * acc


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
    restitution = collision.restitution
    new_v = np.empty((targets.shape[0], 3))
    d2 = collision.distance * collision.distance
    for q in prange(targets.shape[0]):
        i = targets[q]
        vx = velocity[i, 0]
        vy = velocity[i, 1]
        vz = velocity[i, 2]
        for k in range(start[i], start[i + 1]):
            j = index[k]
            dx, dy, dz, r2 = offset(position, i, j)
            if not 0.0 < r2 < d2:
                continue
            approach = ((velocity[i, 0] - velocity[j, 0]) * dx
                        + (velocity[i, 1] - velocity[j, 1]) * dy
                        + (velocity[i, 2] - velocity[j, 2]) * dz)
            if approach <= 0.0:
                continue
            share = 0.5 if kind[j] == FLUID else 1.0
            c = (1.0 + restitution) * share * approach / r2
            vx -= c * dx
            vy -= c * dy
            vz -= c * dz
        new_v[q, 0] = vx
        new_v[q, 1] = vy
        new_v[q, 2] = vz
    for q in prange(targets.shape[0]):
        i = targets[q]
        for a in range(3):
            position[i, a] += dt * (new_v[q, a] - velocity[i, a])
            velocity[i, a] = new_v[q, a]


@njit(cache=True, inline="always")
def _asymmetry(position, start, index, i, re_n, wall):
    """``|Σ_j w_ij r_ij/|r_ij||`` over every neighbour of i within re_n (unnormalised),
    with the wall's share ``wall[i]`` (3,) where ``wall`` has rows."""
    sx = 0.0
    sy = 0.0
    sz = 0.0
    if wall.shape[0] > 0:
        sx, sy, sz = wall[i, 0], wall[i, 1], wall[i, 2]
    for m in range(start[i], start[i + 1]):
        j = index[m]
        dx, dy, dz, r2 = offset(position, i, j)
        if 0.0 < r2 < re_n * re_n:
            r = math.sqrt(r2)
            c = (re_n / r - 1.0) / r
            sx += c * dx
            sy += c * dy
            sz += c * dz
    return math.sqrt(sx * sx + sy * sy + sz * sz)


@njit(cache=True, inline="always")
def _feels_water(position, start, index, kind, water, i, re_lap):
    """Whether some particle of a ``water`` kind lies within re_lap of i."""
    for m in range(start[i], start[i + 1]):
        j = index[m]
        if not water[kind[j]]:
            continue
        dx, dy, dz, r2 = offset(position, i, j)
        if r2 < re_lap * re_lap:
            return True
    return False


@njit(cache=True, parallel=True)
def classify(particles, rows, n_star, table, test, out, wall_asymmetry):
    """Which particles are pressure unknowns, which FLUID lies on the surface, and
    which particles impose their known pressure on their unknown neighbours,
    into ``out`` (:class:`RoleArrays`), by each kind's pressure role in
    ``table`` (:class:`fluid.boundaries.KindTable`).

    Free surface (FLUID): on the surface where n* < β n0, unless
    (asymmetry_n0 > 0) its neighbours surround it, |Σ w_ij r_ij/|r_ij|| <
    asymmetry_n0. Wetted (WALL/BODY): an unknown where n* ≥ β n0 and some
    particle of a water kind lies within re_lap (a boundary particle no water
    can feel is left out); below β n0, or without a neighbour list of its
    own, it is dry and imposes p = 0. Imposed (INFLOW): its known pressure.
    None (DUMMY), and dense boundary particles out of the water's reach, are
    left out of the PPE. A dormant particle with a role imposes its frozen
    pressure and keeps its surface flag. ``wall_asymmetry`` (N, 3): the
    surface walls' Σ w r/‖r‖ (dimensionless), or (0, 3) for none.
    """
    position, kind, awake = particles.position, particles.kind, particles.awake
    start, index = rows.start, rows.index
    unknown, surface, imposed = out.unknown, out.surface, out.imposed
    for i in prange(position.shape[0]):
        role = table.pressure[kind[i]]
        unknown[i] = False
        if not awake[i] and role != P_NONE:
            imposed[i] = True
            continue
        surface[i] = False
        imposed[i] = role == P_IMPOSED
        if role == P_NONE or role == P_IMPOSED:
            continue
        if start[i + 1] == start[i]:
            # no water near enough to give it a list: n* = 0, a dry boundary
            # particle at p = 0 (the hull of a floating body above the water)
            imposed[i] = role != P_FREE_SURFACE
            continue
        dense = n_star[i] >= test.beta_n0
        if role == P_FREE_SURFACE:
            if not dense and test.asymmetry_n0 > 0.0:
                dense = _asymmetry(position, start, index, i, test.re_n,
                                   wall_asymmetry) < test.asymmetry_n0
            surface[i] = not dense
            unknown[i] = dense
            imposed[i] = not dense
        elif dense:
            unknown[i] = _feels_water(position, start, index, kind, table.water, i, test.re_lap)
        else:
            imposed[i] = True


@njit(cache=True, parallel=True)
def correct(particles, grad_p, dt, density, targets):
    """u' = −(Δt/ρ)∇p; u += u'; r += Δt u' at the FLUID ``targets``."""
    position, velocity = particles.position, particles.velocity
    for q in prange(targets.shape[0]):
        i = targets[q]
        for a in range(3):
            du = -dt / density * grad_p[i, a]
            velocity[i, a] += du
            position[i, a] += dt * du
