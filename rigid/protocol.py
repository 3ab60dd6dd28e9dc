"""The protocol every rigid backend implements, and the factory that makes one by name."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .registry import backend_class
from .types import BoxSpec, Contact, check_step

#: features a backend may declare; conformance tests run where the feature is
FEATURES = frozenset({
    "free",      # gravity and applied wrenches without contact
    "floor",     # a box on a fixed box below it, Coulomb friction μs/μd
    "contact",   # general box–box contact: stacks, side walls, toppling
    "state",     # state() / restore() replay bit-identically
})


@runtime_checkable
class RigidBackend(Protocol):
    """A world of boxes advanced in fixed steps of ``dt`` (s), ``substeps`` each."""

    name: str
    features: frozenset
    dt: float
    substeps: int

    def add_box(self, spec: BoxSpec) -> int:
        """Add a box; returns its handle."""

    def name_of(self, body: int) -> str:
        """The box's name."""

    def set_pair_friction(self, pairs) -> None:
        """Give pairs of bodies their own (μs, μd) instead of the geometric mean
        of theirs, all at once: ``pairs`` of (body_a, body_b, static, dynamic).
        A backend that cannot give them exactly raises rigid.SpecError."""

    def apply_wrench(self, body: int, force, torque) -> None:
        """Force (N) and torque (N m) in world axes about the centre of mass, held
        through the next :meth:`step` and then cleared."""

    def step(self, dt: float | None = None) -> None:
        """Advance by ``dt`` (s; default the backend's own): a run shortens its
        last step to end exactly at its end time."""

    def pose(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion (x, y, z, w))."""

    def velocity(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        """(linear (3,), angular (3,)) velocity in world axes."""

    def set_pose(self, body: int, position, orientation) -> None:
        """Place a body."""

    def set_velocity(self, body: int, linear, angular) -> None:
        """Set a body's velocity."""

    def contacts(self) -> list[Contact]:
        """The contacts of the last step, one per touching pair."""

    def state(self) -> object:
        """A snapshot for :meth:`restore`, as plain data only — dicts, lists,
        tuples, NumPy arrays, bytes, numbers, strings, None — so that a
        checkpoint stores it without pickle (the engine's own state as bytes)."""

    def restore(self, state: object) -> None:
        """Return to a snapshot taken by :meth:`state`."""


def make_backend(name: str, gravity=(0.0, 0.0, -9.81), dt: float = 0.005,
                 substeps: int = 1, **settings) -> RigidBackend:
    """A backend by its registered name (:mod:`rigid.registry`): ``"pybullet"``,
    ``"mujoco"`` or ``"reference"``.

    An engine is imported only when its backend is asked for; ImportError
    (:func:`rigid.unavailable`'s reason) when it is not installed.
    """
    cls = backend_class(name)
    if not (isinstance(substeps, int) and substeps >= 1):
        raise ValueError(f"'substeps' must be an integer >= 1 (got {substeps!r})")
    check_step(dt)
    return cls(gravity=gravity, dt=dt, substeps=substeps, **settings)
