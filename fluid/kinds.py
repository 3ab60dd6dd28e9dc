"""Particle kinds of the MPS solver, and the masks kernels select them by."""

from enum import IntEnum

import numpy as np


class Kind(IntEnum):
    """What a particle is; stored as ``int8`` in :class:`fluid.ParticleState`.

    FLUID
        moves with the flow; pressure unknown unless on the free surface.
    WALL
        fixed boundary particle next to the fluid; pressure unknown.
    DUMMY
        fills walls and bodies behind the WALL/BODY layers so that the
        boundary is at least one interaction radius thick; number density
        only, never a pressure unknown, left out of the pressure gradient.
    BODY
        boundary particle of a rigid body; the caller sets its position and
        velocity every step (see :func:`fluid.place_bodies`); pressure
        unknown like WALL.
    INFLOW
        fluid of an inflow buffer: moves kinematically at the inflow
        velocity with a prescribed hydrostatic pressure, and becomes FLUID
        when it crosses the inflow plane.
    """

    FLUID = 0
    WALL = 1
    DUMMY = 2
    BODY = 3
    INFLOW = 4


def kind_mask(*kinds: Kind) -> np.ndarray:
    """A ``use_kind`` mask (one bool per :class:`Kind`) that admits the given kinds."""
    mask = np.zeros(len(Kind), dtype=np.bool_)
    for k in kinds:
        mask[int(k)] = True
    return mask


#: what a kind's particles are to the neighbour search (a boundary part's
#: :class:`fluid.boundaries.KindRole`): never a row of their own (DUMMY,
#: INFLOW), always (FLUID), or only where awake water lies within the list
#: radius's cells (WALL, BODY)
ROW_NEVER, ROW_ALWAYS, ROW_NEAR_WATER = 0, 1, 2
#: what a kind's particles are to the pressure solve: none (DUMMY: not in the
#: PPE, left out of the gradient); free surface (FLUID: an unknown where
#: dense, p = 0 on the surface); wetted (WALL, BODY: an unknown where dense
#: and water lies within the Laplacian's r_e, p = 0 where dry); imposed
#: (INFLOW: its known pressure)
P_NONE, P_FREE_SURFACE, P_WETTED, P_IMPOSED = 0, 1, 2, 3

#: every kind: the velocity Laplacian and divergence see walls and bodies as
#: they move (non-slip)
ALL_KINDS = kind_mask(*Kind)
