"""Boundary parts of the MPS solver, each with one interface (:class:`Boundary`).

- :mod:`fluid.boundaries.walls`: walls made of particle layers (WALL, DUMMY);
- :mod:`fluid.boundaries.domain`: the domain's closed and open faces (leaks, removal);
- :mod:`fluid.boundaries.inflow`: an inflow plane and its buffer (INFLOW);
- :mod:`fluid.boundaries.bodies`: rigid bodies made of particles (BODY, DUMMY) and their wrench;
- :mod:`fluid.boundaries.dormancy`: still water far from any disturbance sleeps.

A part owns its kinds' roles (:class:`KindRole`), compiled with the fluid's
own into the :class:`KindTable` every kernel reads; a new boundary model is a
new part here and touches no kernel that does not need its physics.
"""

from .base import FLUID_ROLE, Boundary, KindRole, KindTable, kind_table
from .bodies import BODY_ROLE, BodyFrames, BodyParticles, body_wrenches, place_bodies
from .domain import DomainFaces
from .dormancy import Dormancy
from .inflow import INFLOW_ROLE, Inflow, InflowBoundary, initial_buffer
from .surfaces import SurfaceWallPart
from .walls import DUMMY_ROLE, WALL_ROLE, WallParticles


def default_table() -> KindTable:
    """The kind table of the fluid with particle walls, bodies and an inflow:
    every kind in its usual role (for the neighbour search and the operators
    used outside a :class:`fluid.Solver`)."""
    return kind_table((FLUID_ROLE, WALL_ROLE, DUMMY_ROLE, BODY_ROLE, INFLOW_ROLE))


__all__ = ["BODY_ROLE", "Boundary", "BodyFrames", "BodyParticles", "DUMMY_ROLE", "Dormancy",
           "DomainFaces", "FLUID_ROLE", "INFLOW_ROLE", "Inflow", "InflowBoundary", "KindRole",
           "KindTable", "SurfaceWallPart", "WALL_ROLE", "WallParticles", "body_wrenches",
           "default_table", "initial_buffer", "kind_table", "place_bodies"]
