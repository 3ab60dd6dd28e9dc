"""Dormant regions: still water far from any disturbance, left out of the work.

A bore running into a long still film disturbs the film only where it has
arrived; ahead of it the film and the walls under and beside it are at rest.
With ``Settings.dormancy`` on, particles farther than a margin from every
*disturbance* — a FLUID particle faster than ``dormancy_speed``, or an INFLOW
particle — sleep: they keep their position and pressure, get no neighbour row
and no PPE row, and impose their (frozen) pressure on awake neighbours, so the
water next to them still feels them. They wake, for good, once a disturbance
comes within the margin (docs/fluid.md gives the criterion and what it costs
in accuracy).

The test runs on cubic cells of edge ``margin``: a cell holding a disturbance
wakes its own and its 26 neighbouring cells, so that everything within one
margin of a disturbance is awake (and some of what lies within two). Sleep
starts at the first step at or after ``dormancy_after`` seconds: the PPE has
given every particle its pressure by then and a column released from rest has
started to move. BODY and INFLOW particles never sleep.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kinds import Kind
from .state import ParticleState

FLUID = np.int8(Kind.FLUID)
WALL = np.int8(Kind.WALL)
DUMMY = np.int8(Kind.DUMMY)
INFLOW = np.int8(Kind.INFLOW)


@njit(cache=True)
def _awake_cells(position, velocity, kind, awake, origin, cell, dims, speed):
    """(C,) bool: the cells within one cell of an awake disturbance."""
    n_cells = dims[0] * dims[1] * dims[2]
    source = np.zeros(n_cells, dtype=np.bool_)
    s2 = speed * speed
    for i in range(position.shape[0]):
        k = kind[i]
        moving = k == FLUID and awake[i] and (velocity[i, 0] ** 2 + velocity[i, 1] ** 2
                                              + velocity[i, 2] ** 2) > s2
        if moving or k == INFLOW:
            cx = min(max(int((position[i, 0] - origin[0]) / cell), 0), dims[0] - 1)
            cy = min(max(int((position[i, 1] - origin[1]) / cell), 0), dims[1] - 1)
            cz = min(max(int((position[i, 2] - origin[2]) / cell), 0), dims[2] - 1)
            source[(cx * dims[1] + cy) * dims[2] + cz] = True
    near = np.zeros(n_cells, dtype=np.bool_)
    for cx in range(dims[0]):
        for cy in range(dims[1]):
            for cz in range(dims[2]):
                if not source[(cx * dims[1] + cy) * dims[2] + cz]:
                    continue
                for ax in range(max(cx - 1, 0), min(cx + 2, dims[0])):
                    for ay in range(max(cy - 1, 0), min(cy + 2, dims[1])):
                        for az in range(max(cz - 1, 0), min(cz + 2, dims[2])):
                            near[(ax * dims[1] + ay) * dims[2] + az] = True
    return near


@njit(cache=True)
def _settle(position, velocity, kind, awake, origin, cell, dims, near, first):
    """Wake the particles in ``near`` cells; on the ``first`` call, put the
    others (FLUID, WALL, DUMMY) to sleep at rest. Returns how many changed."""
    changed = 0
    for i in range(position.shape[0]):
        k = kind[i]
        if k != FLUID and k != WALL and k != DUMMY:
            continue
        if awake[i] and not first:
            continue
        cx = min(max(int((position[i, 0] - origin[0]) / cell), 0), dims[0] - 1)
        cy = min(max(int((position[i, 1] - origin[1]) / cell), 0), dims[1] - 1)
        cz = min(max(int((position[i, 2] - origin[2]) / cell), 0), dims[2] - 1)
        wake = near[(cx * dims[1] + cy) * dims[2] + cz]
        if wake != awake[i]:
            changed += 1
            awake[i] = wake
            if not wake:
                for a in range(3):
                    velocity[i, a] = 0.0
    return changed


def update_dormancy(state: ParticleState, margin: float, speed: float, start: bool) -> int:
    """Wake what a disturbance has come near; put the rest to sleep when ``start``.

    Args:
        state: the particles; ``state.awake`` is updated in place.
        margin: the distance (m) from a disturbance within which all is awake.
        speed: FLUID faster than this (m/s) is a disturbance.
        start: the first call of a run's dormancy: particles far from every
            disturbance go to sleep (later calls only wake).

    Returns:
        How many particles woke or fell asleep; the neighbour list is dropped
        when any did (rows follow who is awake).
    """
    if state.size == 0 or (not start and state.awake.all()):
        return 0
    origin = state.position.min(axis=0)
    dims = np.floor((state.position.max(axis=0) - origin) / margin).astype(np.int64) + 1
    near = _awake_cells(state.position, state.velocity, state.kind, state.awake, origin,
                        margin, dims, speed)
    changed = _settle(state.position, state.velocity, state.kind, state.awake, origin, margin,
                      dims, near, start)
    if changed:
        state.neighbors = None
    return changed
