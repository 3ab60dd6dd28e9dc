"""The domain's faces: closed faces nothing passes, open faces water leaves by.

A contained particle (FLUID, INFLOW) beyond a closed face by more than the
domain's leak tolerance has leaked — an error that stops the run; one beyond
an open face, or outside the walls above their top, has left and is removed.
A NaN or infinite position, velocity or pressure stops the run too.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..geometry import Domain
from ..pointwise import CPU as at
from ..pointwise import LEAKED, LEFT, NOT_FINITE, OK
from ..state import SimulationError
from .base import Boundary


class Faces(NamedTuple):
    """A :class:`fluid.Domain` for the kernels.

    Attributes:
        lo, hi: (3,) float64 corners of the fluid region (m).
        wall_top: height of the walls (m).
        closed: (5,) bool, x_lo, x_hi, y_lo, y_hi, floor.
        tolerance: how far past a closed face counts as leaked (m).
        dimension: 2 ignores the y faces.
    """

    lo: np.ndarray
    hi: np.ndarray
    wall_top: float
    closed: np.ndarray
    tolerance: float
    dimension: int


@njit(cache=True, parallel=True)
def domain_status(particles, contained, faces, status):
    """Status of each particle whose kind is ``contained`` ((K,) bool): OK,
    LEFT (through an open face or over a wall top: to be removed), LEAKED
    (through a closed wall) or NOT_FINITE; OK for the other kinds."""
    position, velocity, pressure = particles.position, particles.velocity, particles.pressure
    kind = particles.kind
    lo, hi, closed, tolerance = faces.lo, faces.hi, faces.closed, faces.tolerance
    for i in prange(position.shape[0]):
        status[i] = OK if not contained[kind[i]] else at.domain_code_at(
            position, velocity, pressure, i, lo, hi, faces.wall_top, closed, tolerance,
            faces.dimension)


class DomainFaces(Boundary):
    """Where fluid may be: raises on a leak or a NaN, removes what left.

    Args:
        domain: the fluid region, its closed faces and wall top.
        contained: (K,) bool, the kinds kept inside (the solver's kind table).
    """

    name = "domain"

    def __init__(self, domain: Domain, contained: np.ndarray):
        self.domain = domain
        self.contained = contained
        self.faces = Faces(np.asarray(domain.lo, dtype=np.float64),
                           np.asarray(domain.hi, dtype=np.float64), float(domain.wall_top),
                           np.asarray(domain.closed, dtype=np.bool_),
                           float(domain.leak_tolerance), int(domain.dimension))

    def end_step(self, state) -> tuple[int, int]:
        """Raise SimulationError on NaN or on fluid leaked through a closed
        wall; remove what left through open faces."""
        status = np.empty(state.size, dtype=np.int8)
        domain_status(state.particles(), self.contained, self.faces, status)
        for code, problem in ((NOT_FINITE, "non-finite value"),
                              (LEAKED, "fluid leaked through a closed wall")):
            bad = np.flatnonzero(status == code)
            if bad.size:
                i = bad[0]
                raise SimulationError(f"{problem} ({bad.size} particles)", state.step + 1,
                                      state.time + 0.0, int(state.tag[i]), state.position[i])
        gone = status == LEFT
        n_gone = int(np.count_nonzero(gone))
        if n_gone:
            state.take(np.flatnonzero(~gone))
            state.removed += n_gone
        return 0, n_gone
