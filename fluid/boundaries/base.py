"""The interface every boundary part has, and the kind table the kernels read.

A boundary part is one model of what bounds or feeds the fluid — the walls,
the open faces, an inflow, the bodies, the dormant regions. It says

- which particle kinds it owns and what each is to the step (a
  :class:`KindRole`: whether it gets a neighbour row, its role in the
  pressure solve, whether it counts as water for its neighbours, moves with
  its velocity, is kept inside the domain, may sleep);
- the known pressure of its particles (:meth:`Boundary.known_pressure`);
- what it does at the start of a step, after the explicit move, and at the
  end, where it may add or remove particles (:meth:`Boundary.end_step`).

Its scalar state lives in ``state.boundary[part.name]`` (copied, saved and
restored with the particles); its per-particle data are arrays of
:class:`fluid.ParticleState`, which re-sorting (``take``) and appending
permute and extend for every part alike. The kinds of all parts are compiled
into one :class:`KindTable` of small arrays indexed by kind, so that no
kernel names a kind it does not own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..kinds import P_FREE_SURFACE, P_NONE, ROW_ALWAYS, ROW_NEVER, Kind

@dataclass(frozen=True)
class KindRole:
    """What one particle kind is to the step.

    Attributes:
        kind: the kind.
        row: ROW_NEVER, ROW_ALWAYS or ROW_NEAR_WATER.
        pressure: P_NONE, P_FREE_SURFACE, P_WETTED or P_IMPOSED.
        water: counts as water for its neighbours (gives boundary particles
            their rows and makes them unknowns).
        moves: moved by its own velocity in the explicit stage.
        contained: checked against the domain (leaks, open faces, NaN).
        sleeps: may go dormant (:mod:`fluid.boundaries.dormancy`).
        disturbs: always a disturbance that wakes dormant water.
    """

    kind: Kind
    row: int
    pressure: int
    water: bool = False
    moves: bool = False
    contained: bool = False
    sleeps: bool = False
    disturbs: bool = False


#: the fluid's own kind, owned by no boundary part
FLUID_ROLE = KindRole(Kind.FLUID, ROW_ALWAYS, P_FREE_SURFACE, water=True, moves=True,
                      contained=True, sleeps=True)


class KindTable(NamedTuple):
    """The roles of every kind as arrays indexed by kind (K = len(Kind)),
    for the kernels; a kind no part owns takes no part in anything.

    Attributes:
        row: (K,) int8 ROW_* values.
        pressure: (K,) int8 P_* values.
        water, moves, contained, sleeps, disturbs: (K,) bool.
    """

    row: np.ndarray
    pressure: np.ndarray
    water: np.ndarray
    moves: np.ndarray
    contained: np.ndarray
    sleeps: np.ndarray
    disturbs: np.ndarray

    def in_pressure(self) -> np.ndarray:
        """(K,) bool use_kind mask of the kinds that carry a pressure (all but P_NONE)."""
        return self.pressure != P_NONE


def kind_table(roles) -> KindTable:
    """Compile :class:`KindRole` s into a :class:`KindTable`; ValueError when two
    parts give one kind different roles."""
    chosen: dict[Kind, KindRole] = {}
    for role in roles:
        if chosen.setdefault(role.kind, role) != role:
            raise ValueError(f"two boundary parts give {role.kind.name} different roles")
    k = len(Kind)
    table = KindTable(np.full(k, ROW_NEVER, dtype=np.int8), np.full(k, P_NONE, dtype=np.int8),
                      *(np.zeros(k, dtype=np.bool_) for _ in range(5)))
    for kind, role in chosen.items():
        table.row[kind] = role.row
        table.pressure[kind] = role.pressure
        for name in ("water", "moves", "contained", "sleeps", "disturbs"):
            getattr(table, name)[kind] = getattr(role, name)
    return table


class Boundary:
    """A boundary part: the kinds it owns and its hooks into the step
    (:class:`fluid.Solver` calls them in the order of its parts). Every hook
    does nothing unless the part has something to do there.

    Attributes:
        name: the part's key in ``state.boundary`` and in messages.
        roles: the :class:`KindRole` of each kind it owns.
    """

    name = ""
    roles: tuple[KindRole, ...] = ()

    def own(self, state, initial: dict) -> dict:
        """This part's state in ``state`` (``state.boundary[name]``), ``initial``
        until the part first writes it."""
        return state.boundary.setdefault(self.name, initial)

    def begin_step(self, state) -> int:
        """Before the neighbour list is updated; returns the particles it changed."""
        return 0

    def after_move(self, state, dt: float) -> None:
        """After the explicit stage moved the fluid by ``dt`` (s)."""

    def known_pressure(self, state, known: np.ndarray) -> None:
        """Write the known pressure (Pa) of its particles that are not
        unknowns into ``known`` (N,), which starts at 0."""

    def end_step(self, state) -> tuple[int, int]:
        """After the correction: add or remove particles; returns (added, removed)."""
        return 0, 0
