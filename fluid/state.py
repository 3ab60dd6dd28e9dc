"""The particle state: one dataclass of arrays, plus a few scalars."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from .args import Particles
from .kinds import Kind
from .neighbors import NeighborList


class SimulationError(RuntimeError):
    """The run cannot go on: a NaN, or fluid through a closed wall.

    Attributes: step, time (s), particle (its tag), position (m, (3,)).
    """

    def __init__(self, problem: str, step: int, time_s: float, particle: int,
                 position: np.ndarray):
        self.step = step
        self.time = time_s
        self.particle = particle
        self.position = np.asarray(position)
        super().__init__(f"{problem} at step {step}, t = {time_s:.6g} s: particle {particle} "
                         f"at {np.array2string(self.position, precision=4)}")

#: per-particle arrays of :class:`ParticleState`, in storage order
PARTICLE_ARRAYS = ("position", "velocity", "pressure", "number_density", "kind", "body_id",
                   "tag", "free_surface", "body_local", "body_area", "build_position", "awake")


@dataclass
class ParticleState:
    """All particles of one simulation. Positions are always (N, 3): x, y, z,
    with y = 0 in 2D scenes.

    Attributes:
        position: (N, 3) float64, m.
        velocity: (N, 3) float64, m/s.
        pressure: (N,) float64, Pa (also the PPE warm start).
        number_density: (N,) float64, n* of the last step (dimensionless).
        kind: (N,) int8, :class:`fluid.Kind` values.
        body_id: (N,) int32, rigid body index of BODY and body DUMMY
            particles, −1 elsewhere.
        tag: (N,) int64, unique and stable particle identity (storage order
            changes when particles are re-sorted by cell).
        free_surface: (N,) bool, on the free surface in the last step.
        body_local: (N, 3) float64, body-frame position (m) of body particles.
        body_area: (N, 3) float64, body-frame outward area vector (m², or m
            in 2D) of body surface particles, zero elsewhere.
        build_position: (N, 3) float64, positions at the last neighbour-list
            build (kept so that a restored state rebuilds the same list).
        awake: (N,) bool, False for a particle of a dormant region
            (:mod:`fluid.boundaries.dormancy`): at rest, its pressure frozen, no rows.
        time: simulated time (s).
        step: completed steps.
        next_tag: the tag the next new particle gets.
        removed: particles removed through open boundaries or over wall tops.
        boundary: each boundary part's own state by its name (numbers and
            flags, :mod:`fluid.boundaries`), e.g. the inflow's newest slab.
        neighbors: the Verlet list built at ``build_position`` in the current
            storage order, or None: anything that reorders, adds or removes
            particles, or changes a kind or who is awake, drops it, and a copy
            starts without one (it is a pure function of ``build_position``,
            order, kinds and ``awake``, so it is rebuilt exactly).
    """

    position: np.ndarray
    velocity: np.ndarray
    pressure: np.ndarray
    number_density: np.ndarray
    kind: np.ndarray
    body_id: np.ndarray
    tag: np.ndarray
    free_surface: np.ndarray
    body_local: np.ndarray
    body_area: np.ndarray
    build_position: np.ndarray
    awake: np.ndarray
    time: float = 0.0
    step: int = 0
    next_tag: int = 0
    removed: int = 0
    boundary: dict = field(default_factory=dict)
    neighbors: NeighborList | None = None

    @property
    def size(self) -> int:
        """Number of particles N."""
        return self.position.shape[0]

    def count(self, kind: Kind) -> int:
        """Number of particles of one kind."""
        return int(np.count_nonzero(self.kind == kind))

    def particles(self) -> Particles:
        """The arrays the kernels read, as one :class:`fluid.args.Particles`."""
        return Particles(self.position, self.velocity, self.pressure, self.kind, self.awake)

    def take(self, index: np.ndarray) -> None:
        """Keep only the particles ``index`` (a permutation or a subset), in that order."""
        for name in PARTICLE_ARRAYS:
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[index]))
        self.neighbors = None

    def append(self, other: "ParticleState") -> None:
        """Append the particles of ``other``, giving them fresh tags."""
        n_new = other.size
        for name in PARTICLE_ARRAYS:
            setattr(self, name, np.concatenate([getattr(self, name), getattr(other, name)]))
        self.tag[self.size - n_new:] = np.arange(self.next_tag, self.next_tag + n_new)
        self.next_tag += n_new
        self.neighbors = None

    def copy(self) -> "ParticleState":
        """A deep copy, without the neighbour list (see ``neighbors``)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in PARTICLE_ARRAYS:
            values[name] = values[name].copy()
        values["boundary"] = {name: dict(part) for name, part in self.boundary.items()}
        values["neighbors"] = None
        return ParticleState(**values)


def make_state(position: np.ndarray, kind: np.ndarray, velocity: np.ndarray | None = None,
               body_id: np.ndarray | None = None, body_local: np.ndarray | None = None,
               body_area: np.ndarray | None = None) -> ParticleState:
    """A state from positions (N, 3) and kinds (N,); the rest defaults to zero
    (velocity), −1 (body id) and tags 0..N−1."""
    position = np.ascontiguousarray(position, dtype=np.float64).reshape(-1, 3)
    n = position.shape[0]

    def vec(a):
        return np.zeros((n, 3)) if a is None else np.ascontiguousarray(a, dtype=np.float64)

    return ParticleState(
        position=position,
        velocity=vec(velocity),
        pressure=np.zeros(n),
        number_density=np.zeros(n),
        kind=np.ascontiguousarray(kind, dtype=np.int8),
        body_id=(np.full(n, -1, dtype=np.int32) if body_id is None
                 else np.ascontiguousarray(body_id, dtype=np.int32)),
        tag=np.arange(n, dtype=np.int64),
        free_surface=np.zeros(n, dtype=bool),
        body_local=vec(body_local),
        body_area=vec(body_area),
        build_position=np.full((n, 3), np.nan),
        awake=np.ones(n, dtype=bool),
        next_tag=n,
    )


def concatenate(states: list[ParticleState]) -> ParticleState:
    """Join particle sets made separately (geometry pieces) into one state with tags 0..N−1."""
    out = states[0].copy()
    out.tag = np.arange(out.size, dtype=np.int64)
    out.next_tag = out.size
    for s in states[1:]:
        out.append(s)
    return out
