"""The lattice every particle sits on, and the wall thickness it implies.

Particles sit at lattice-cell centres, (i + ½)·l0 from the origin, so that
fluid, walls and bodies share one lattice: a 0.1 m film at l0 = 0.1 m is one
layer, and wall particles lie outside the wall plane. In 2D the lattice is the
x–z plane and every y is 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Lattice:
    """Where particles go (:attr:`fluid.Settings.lattice` builds one).

    Attributes:
        spacing: l0 (m).
        dimension: 2 (x–z plane) or 3.
        wall_layers: boundary layers in the PPE (WALL or BODY) next to the fluid.
        max_radius: the largest interaction radius, in l0; walls are at least
            this thick.
    """

    spacing: float
    dimension: int
    wall_layers: int
    max_radius: float

    @property
    def axes(self) -> tuple[int, ...]:
        """The axes the lattice spans, (0, 2) in 2D, (0, 1, 2) in 3D."""
        return (0, 2) if self.dimension == 2 else (0, 1, 2)

    @property
    def dummy_layers(self) -> int:
        """DUMMY layers behind the PPE layers so that a boundary particle has a
        full neighbourhood: every lattice distance below r_e = max_radius·l0."""
        return max(int(math.ceil(self.max_radius)) - 1, 1)

    @property
    def wall_thickness(self) -> float:
        """The thickness of a wall, its PPE and DUMMY layers (m)."""
        return (self.wall_layers + self.dummy_layers) * self.spacing

    def indices(self, lo, hi) -> list[tuple[int, int]]:
        """Per axis, the (first, last) cell index i whose centre (i + ½)·l0 lies
        in [lo, hi] (m); last < first when none does; y is (0, 0) in 2D."""
        out = []
        for axis in range(3):
            if axis not in self.axes:
                out.append((0, 0))
                continue
            out.append((math.ceil(lo[axis] / self.spacing - 0.5 - 1e-9),
                        math.floor(hi[axis] / self.spacing - 0.5 + 1e-9)))
        return out

    def inside_indices(self, lo, hi) -> list[tuple[int, int]]:
        """Per axis, the (first, last) cell index whose centre lies strictly
        inside (lo, hi) (m); y is unbounded in 2D."""
        big = 2 ** 62
        out = []
        for axis in range(3):
            if axis not in self.axes:
                out.append((-big, big))
                continue
            out.append((math.floor(lo[axis] / self.spacing - 0.5) + 1,
                        math.ceil(hi[axis] / self.spacing - 0.5) - 1))
        return out

    def count(self, lo, hi) -> int:
        """How many points :meth:`points` gives, without making them."""
        return math.prod(max(last - first + 1, 0) for first, last in self.indices(lo, hi))

    def points(self, lo, hi) -> np.ndarray:
        """Cell centres (i + ½)·l0 inside the box [lo, hi] (m); shape (M, 3)."""
        ranges = []
        for axis, (first, last) in enumerate(self.indices(lo, hi)):
            if axis not in self.axes:
                ranges.append(np.zeros(1))
            else:
                ranges.append((np.arange(first, last + 1) + 0.5) * self.spacing)
        grid = np.meshgrid(*ranges, indexing="ij")
        return np.stack([g.ravel() for g in grid], axis=1)
