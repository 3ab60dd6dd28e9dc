"""Numba kernels of the MPS step that are not general operators: the explicit
update, the collision model, free-surface detection, the pressure correction,
and the domain check. Formulas: Koshizuka & Oka (1996), docs/method.md.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .neighbors import DUMMY, FLUID, INFLOW
from .operators import offset


@njit(cache=True, parallel=True)
def move_fluid(position, velocity, kind, awake, dt):
    """r += Δt u for awake FLUID and INFLOW particles."""
    for i in prange(position.shape[0]):
        if awake[i] and (kind[i] == FLUID or kind[i] == INFLOW):
            for a in range(3):
                position[i, a] += dt * velocity[i, a]


@njit(cache=True, parallel=True)
def add_gravity_and_viscosity(velocity, laplacian_u, nu, gravity, dt, rows):
    """u* = u + Δt (ν ∇²u + g) at the FLUID ``rows``; laplacian_u may be empty (ν = 0)."""
    viscous = laplacian_u.shape[0] > 0
    for q in prange(rows.shape[0]):
        i = rows[q]
        for a in range(3):
            acc = gravity[a]
            if viscous:
                acc += nu * laplacian_u[i, a]
            velocity[i, a] += dt * acc


@njit(cache=True, parallel=True)
def collide(position, velocity, start, index, kind, distance, restitution, dt, rows):
    """Short-range collision model (MPS-Basic) for the FLUID ``rows``.

    Pairs closer than ``distance`` (m) that approach lose the approaching part
    of their relative normal velocity, with restitution e: a FLUID partner
    shares the exchange (equal masses), a boundary partner takes none of it
    (infinite mass). Positions move by Δt times the velocity change.
    """
    new_v = np.empty((rows.shape[0], 3))
    d2 = distance * distance
    for q in prange(rows.shape[0]):
        i = rows[q]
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
    for q in prange(rows.shape[0]):
        i = rows[q]
        for a in range(3):
            position[i, a] += dt * (new_v[q, a] - velocity[i, a])
            velocity[i, a] = new_v[q, a]


@njit(cache=True)
def _asymmetry(position, start, index, i, re_n):
    """|Σ_j w_ij r_ij/|r_ij|| over every neighbour of i within re_n (unnormalised)."""
    sx = 0.0
    sy = 0.0
    sz = 0.0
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


@njit(cache=True)
def _feels_fluid(position, start, index, kind, i, re_lap):
    """Whether some FLUID or INFLOW particle lies within re_lap of i."""
    for m in range(start[i], start[i + 1]):
        j = index[m]
        if kind[j] != FLUID and kind[j] != INFLOW:
            continue
        dx, dy, dz, r2 = offset(position, i, j)
        if r2 < re_lap * re_lap:
            return True
    return False


@njit(cache=True, parallel=True)
def classify(position, start, index, kind, awake, n_star, beta_n0, re_n, re_lap,
             asymmetry_n0, unknown, surface, imposed):
    """Which particles are pressure unknowns, which FLUID lies on the surface, and
    which particles impose their known pressure on their unknown neighbours.

    FLUID: on the free surface where n* < β n0, unless (asymmetry_n0 > 0) its
    neighbours surround it, |Σ w_ij r_ij/|r_ij|| < asymmetry_n0. WALL/BODY: an
    unknown where n* ≥ β n0 and some FLUID or INFLOW particle lies within re_lap
    (a boundary particle no fluid can feel is left out); below β n0, or without
    a neighbour list of its own, it is dry and imposes p = 0. INFLOW imposes its
    hydrostatic pressure. Everything else (DUMMY, and dense boundary particles
    out of the fluid's reach) is left out of the PPE. A dormant FLUID or WALL
    particle imposes its frozen pressure and keeps its surface flag.
    """
    for i in prange(position.shape[0]):
        k = kind[i]
        unknown[i] = False
        if not awake[i] and k != DUMMY:
            imposed[i] = True
            continue
        surface[i] = False
        imposed[i] = k == INFLOW
        if k == DUMMY or k == INFLOW:
            continue
        if start[i + 1] == start[i]:
            # no fluid near enough to give it a list: n* = 0, a dry boundary
            # particle at p = 0 (the hull of a floating body above the water)
            imposed[i] = k != FLUID
            continue
        dense = n_star[i] >= beta_n0
        if k == FLUID:
            if not dense and asymmetry_n0 > 0.0:
                dense = _asymmetry(position, start, index, i, re_n) < asymmetry_n0
            surface[i] = not dense
            unknown[i] = dense
            imposed[i] = not dense
        elif dense:
            unknown[i] = _feels_fluid(position, start, index, kind, i, re_lap)
        else:
            imposed[i] = True


@njit(cache=True, parallel=True)
def correct(position, velocity, grad_p, dt, density, rows):
    """u' = −(Δt/ρ)∇p; u += u'; r += Δt u' at the FLUID ``rows``."""
    for q in prange(rows.shape[0]):
        i = rows[q]
        for a in range(3):
            du = -dt / density * grad_p[i, a]
            velocity[i, a] += du
            position[i, a] += dt * du


OK = 0
LEFT = 1
LEAKED = 2
NOT_FINITE = 3


@njit(cache=True, parallel=True)
def check_domain(position, velocity, pressure, kind, lo, hi, wall_top, closed, tolerance,
                 dimension, status):
    """Status of each FLUID/INFLOW particle: OK, LEFT (through an open face or
    over a wall top: to be removed), LEAKED (through a closed wall) or
    NOT_FINITE (NaN or infinite position, velocity or pressure)."""
    for i in prange(position.shape[0]):
        status[i] = OK
        if kind[i] != FLUID and kind[i] != INFLOW:
            continue
        finite = math.isfinite(pressure[i])
        for a in range(3):
            finite = finite and math.isfinite(position[i, a]) and math.isfinite(velocity[i, a])
        if not finite:
            status[i] = NOT_FINITE
            continue
        z = position[i, 2]
        if z < lo[2] - tolerance:
            status[i] = LEAKED
            continue
        for a in range(2):
            if a == 1 and dimension == 2:
                continue
            for side in range(2):
                beyond = (lo[a] - position[i, a]) if side == 0 else (position[i, a] - hi[a])
                if beyond <= 0.0:
                    continue
                if z > wall_top or not closed[2 * a + side]:
                    status[i] = LEFT
                elif beyond > tolerance and status[i] == OK:
                    status[i] = LEAKED
