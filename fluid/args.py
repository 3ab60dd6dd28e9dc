"""The named structures the Numba kernels take, so that a kernel takes a few
named values instead of a row of positional arrays and numbers.

Numba compiles a ``typing.NamedTuple`` of arrays and numbers into a struct:
``weight.re`` inside a kernel costs what a plain argument does, and two radii
or two lattice constants can no longer be swapped by position.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .operators import lattice_constants


class Particles(NamedTuple):
    """The per-particle arrays of a :class:`fluid.ParticleState` the kernels read.

    Attributes:
        position: (N, 3) float64, m.
        velocity: (N, 3) float64, m/s.
        pressure: (N,) float64, Pa.
        kind: (N,) int8, :class:`fluid.Kind` values.
        awake: (N,) bool, False for a dormant particle.
    """

    position: np.ndarray
    velocity: np.ndarray
    pressure: np.ndarray
    kind: np.ndarray
    awake: np.ndarray


class Rows(NamedTuple):
    """Neighbour rows in CSR form (:class:`fluid.neighbors.NeighborList`).

    Attributes:
        start: (N + 1,) int64 row offsets.
        index: (start[-1],) int32 neighbour indices.
    """

    start: np.ndarray
    index: np.ndarray


class Weight(NamedTuple):
    """One MPS weight w(r) = r_e/r − 1 and the constants of its full lattice.

    Attributes:
        re: the radius r_e (m).
        n0: the lattice's number density Σ w.
        lam: λ = ``Σ |r|² w / Σ w`` (m²).
        dim: the dimension, 2 or 3.
    """

    re: float
    n0: float
    lam: float
    dim: int


def make_weight(radius: float, spacing: float, dimension: int) -> Weight:
    """The weight of r_e = ``radius`` · ``spacing`` (m) and its lattice's n0 and λ."""
    n0, lam = lattice_constants(radius, dimension)
    return Weight(radius * spacing, n0, lam * spacing * spacing, dimension)
