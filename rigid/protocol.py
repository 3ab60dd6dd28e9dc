"""The protocol every rigid backend implements, and the backend factory."""

from __future__ import annotations

import importlib.util
from typing import Protocol, runtime_checkable

import numpy as np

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
        """An opaque snapshot for :meth:`restore`."""

    def restore(self, state: object) -> None:
        """Return to a snapshot taken by :meth:`state`."""


BACKENDS = ("pybullet", "mujoco", "reference")

#: the Python package each engine's backend needs, and how to install it
ENGINES = {"pybullet": ("pybullet", "pip install pybullet"),
           "mujoco": ("mujoco", "pip install -e '.[mujoco]'")}


def unavailable(name: str) -> str | None:
    """Why backend ``name`` cannot be made here (its engine is not installed),
    or None; looks for the package without importing it."""
    if name not in ENGINES or importlib.util.find_spec(ENGINES[name][0]) is not None:
        return None
    package, install = ENGINES[name]
    return f"rigid backend '{name}' needs the {package} package, which is not installed " \
           f"({install})"


def make_backend(name: str, gravity=(0.0, 0.0, -9.81), dt: float = 0.005,
                 substeps: int = 1, **settings) -> RigidBackend:
    """A backend by name: ``"pybullet"``, ``"mujoco"`` or ``"reference"``.

    An engine is imported only when its backend is asked for; ImportError
    (:func:`unavailable`'s reason) when it is not installed.
    """
    if name not in BACKENDS:
        raise ValueError(f"unknown rigid backend '{name}'; choose one of {BACKENDS}")
    if unavailable(name):
        raise ImportError(unavailable(name))
    if not (isinstance(substeps, int) and substeps >= 1):
        raise ValueError(f"'substeps' must be an integer >= 1 (got {substeps!r})")
    check_step(dt)
    if name == "pybullet":
        from .pybullet_backend import PyBulletBackend
        return PyBulletBackend(gravity=gravity, dt=dt, substeps=substeps, **settings)
    if name == "mujoco":
        from .mujoco_backend import MuJoCoBackend
        return MuJoCoBackend(gravity=gravity, dt=dt, substeps=substeps, **settings)
    from .reference import ReferenceBackend
    return ReferenceBackend(gravity=gravity, dt=dt, substeps=substeps, **settings)
