"""Walls made of particles: the channel's floor and walls as WALL layers in the
pressure solve with DUMMY layers behind them (docs/explanation/method.md).

WALL particles are pressure unknowns where the water reaches them and dry
(p = 0) where it does not; DUMMY particles fill the wall to one interaction
radius, count in the number density and take no other part. Both are fixed
and may sleep with the still water beside them.
"""

from __future__ import annotations

from ..kinds import P_NONE, P_WETTED, ROW_NEAR_WATER, ROW_NEVER, Kind
from .base import Boundary, KindRole

#: the wall's own layers, and the filling behind every wall and body
WALL_ROLE = KindRole(Kind.WALL, ROW_NEAR_WATER, P_WETTED, sleeps=True)
DUMMY_ROLE = KindRole(Kind.DUMMY, ROW_NEVER, P_NONE, sleeps=True)


class WallParticles(Boundary):
    """The wall model of particle layers (:func:`fluid.tank` makes them)."""

    name = "walls"
    roles = (WALL_ROLE, DUMMY_ROLE)
