"""Particle kinds of the MPS solver."""

from enum import IntEnum


class Kind(IntEnum):
    """What a particle is; stored as ``int8`` in :class:`fluid.ParticleState`.

    FLUID   moves with the flow; pressure unknown unless on the free surface.
    WALL    fixed boundary particle next to the fluid; pressure unknown.
    DUMMY   fills walls and bodies behind the WALL/BODY layers so that the
            boundary is at least one interaction radius thick; number density
            only, never a pressure unknown, left out of the pressure gradient.
    BODY    boundary particle of a rigid body; the caller sets its position and
            velocity every step (see :func:`fluid.place_bodies`); pressure
            unknown like WALL.
    INFLOW  fluid of an inflow buffer: moves kinematically at the inflow
            velocity with a prescribed hydrostatic pressure, and becomes FLUID
            when it crosses the inflow plane.
    """

    FLUID = 0
    WALL = 1
    DUMMY = 2
    BODY = 3
    INFLOW = 4
