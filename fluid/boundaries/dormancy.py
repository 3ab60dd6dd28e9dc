"""Dormant regions: still water far from any disturbance, left out of the work.

A bore running into a long still film disturbs the film only where it has
arrived; ahead of it the film and the walls under and beside it are at rest.
With ``Settings.dormancy`` on, particles farther than a margin from every
*disturbance* — a FLUID particle faster than ``dormancy_speed``, or an INFLOW
particle — sleep: they keep their position and pressure, get no neighbour row
and no PPE row, and impose their (frozen) pressure on awake neighbours, so the
water next to them still feels them. They wake, for good, once a disturbance
comes within the margin (docs/results/validation.md gives the criterion and what it costs
in accuracy).

The test runs on cubic cells of edge ``margin``: a cell holding a disturbance
wakes its own and its 26 neighbouring cells, so that everything within one
margin of a disturbance is awake (and some of what lies within two). Sleep
starts at the first step at or after ``dormancy_after`` seconds, and never
before one whole step: the PPE has given every particle its pressure by then
and a column released from rest has started to move. Only the kinds whose
role says they sleep (FLUID, WALL, DUMMY) ever do; BODY and INFLOW never. The
part keeps whether the regions have been chosen in ``state.boundary["dormancy"]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..neighbors import bounds, cell_index, dilate
from ..pointwise import CPU as at
from ..settings import Settings
from ..state import ParticleState
from .base import Boundary

@njit(cache=True, parallel=True)
def _disturbed_cells(cell, velocity, kind, awake, disturbs, n_cells, speed):
    """(C,) bool: the cells holding a disturbance (:func:`fluid.pointwise.disturbs_at`)."""
    source = np.zeros(n_cells, dtype=np.bool_)
    s2 = speed * speed
    for i in prange(cell.shape[0]):
        if at.disturbs_at(velocity, kind, awake, disturbs, i, s2):
            source[cell[i]] = True
    return source


@njit(cache=True, parallel=True)
def _settle(cell, velocity, kind, awake, sleeps, near, first):
    """Wake the particles in ``near`` cells; on the ``first`` call, put the
    others of the kinds that ``sleeps`` ((K,) bool) to sleep at rest
    (:func:`fluid.pointwise.settle_at`). Returns how many changed."""
    changed = 0
    for i in prange(cell.shape[0]):
        if at.settle_at(velocity, kind, awake, sleeps, near[cell[i]], first, i):
            changed += 1
    return changed


def update_dormancy(state: ParticleState, table, margin: float, speed: float,
                    start: bool) -> int:
    """Wake what a disturbance has come near; put the rest to sleep when ``start``.

    Args:
        state: the particles; ``state.awake`` is updated in place.
        table: the :class:`fluid.boundaries.KindTable` (which kinds sleep,
            which always disturb).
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
    origin, top = bounds(state.position)
    dims = np.floor((top - origin) / margin).astype(np.int64) + 1
    cell = cell_index(state.position, origin, margin, dims)
    source = _disturbed_cells(cell, state.velocity, state.kind, state.awake, table.disturbs,
                              int(np.prod(dims)), speed)
    changed = _settle(cell, state.velocity, state.kind, state.awake, table.sleeps,
                      dilate(source, dims), start)
    if changed:
        state.neighbors = None
    return changed


class Dormancy(Boundary):
    """Dormant regions as a boundary part (``Settings.dormancy``).

    Args:
        settings: the margin (``dormancy_margin`` l0), the speed and the time
            after which the regions are chosen.
        table: the solver's :class:`fluid.boundaries.KindTable`.
    """

    name = "dormancy"

    def __init__(self, settings: Settings, table):
        self.margin = settings.dormancy_margin * settings.spacing
        self.speed = settings.dormancy_speed
        self.after = settings.dormancy_after
        self.table = table

    def due(self, state) -> bool | None:
        """None while the dormant regions are not yet to be chosen; else
        whether this step chooses them (True, once, at ``dormancy_after``) or
        only wakes what a disturbance comes near (False)."""
        mine = self.own(state, {"started": False})  # whether the regions are chosen
        # not before one whole step: the sleepers keep the pressure it gave them
        start = (not mine["started"] and state.step >= 1
                 and state.time >= self.after - 1e-12)
        if not (start or mine["started"]):
            return None
        mine["started"] = True
        return start

    def begin_step(self, state: ParticleState) -> int:
        """Choose the dormant regions once (at ``dormancy_after``), then wake
        what a disturbance comes near; returns the particles that changed."""
        start = self.due(state)
        if start is None:
            return 0
        return update_dormancy(state, self.table, self.margin, self.speed, start)

    def known_pressure(self, state: ParticleState, known: np.ndarray) -> None:
        """A dormant particle keeps the pressure it had when it fell asleep."""
        asleep = ~state.awake
        known[asleep] = state.pressure[asleep]
