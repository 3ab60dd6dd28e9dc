"""The rigid backends by name: how each is made, what it needs installed, and
what it says of itself in a plan — all without importing its engine.

A new backend is one :func:`register` call: the module and class that
implement :class:`rigid.RigidBackend`, the engine package it needs (None for
pure NumPy) and how to install it, and its plan line on kinetic friction.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable, Sequence
from dataclasses import dataclass

#: a pair of surfaces a dynamic body can touch: (label "A–B", μs, μd)
PairMu = tuple[str, float, float]


@dataclass(frozen=True)
class Engine:
    """One rigid backend, described without importing it.

    Attributes:
        name: the backend's name (``rigid.backend`` of a scene).
        module: the module that holds the backend class (it imports the engine).
        cls: the class name there.
        package: the engine's Python package, None when it needs none.
        install: how to install that package.
        kinetic_friction: the plan's kinetic-friction line for the pairs a
            dynamic body can touch: (whether the backend adds kinetic
            friction of its own, one line why).
    """

    name: str
    module: str
    cls: str
    package: str | None
    install: str | None
    kinetic_friction: Callable[[Sequence[PairMu]], tuple[bool, str]]


#: the registered backends, by name, in the order they were registered
REGISTRY: dict[str, Engine] = {}


def register(engine: Engine) -> None:
    """Add (or replace) a backend."""
    REGISTRY[engine.name] = engine


def backends() -> tuple[str, ...]:
    """Names of the registered backends."""
    return tuple(REGISTRY)


def engine(name: str) -> Engine:
    """The registered backend ``name``; ValueError naming the choices otherwise."""
    if name not in REGISTRY:
        raise ValueError(f"unknown rigid backend '{name}'; choose one of {backends()}")
    return REGISTRY[name]


def unavailable(name: str) -> str | None:
    """Why backend ``name`` cannot be made here (its engine is not installed),
    or None; looks for the package without importing it."""
    e = engine(name)
    if e.package is None or importlib.util.find_spec(e.package) is not None:
        return None
    return f"rigid backend '{name}' needs the {e.package} package, which is not installed " \
           f"({e.install})"


def backend_class(name: str) -> type:
    """The class of backend ``name``, its engine imported now; ImportError
    (:func:`unavailable`'s reason) when the engine is not installed."""
    why = unavailable(name)
    if why:
        raise ImportError(why)
    e = engine(name)
    return getattr(importlib.import_module(e.module), e.cls)


def _bullet_kinetic(pairs: Sequence[PairMu]) -> tuple[bool, str]:
    """Bullet has one Coulomb coefficient: μs ≠ μd is emulated on those pairs."""
    kinetic = [label for label, mu_s, mu_d in pairs if mu_s - mu_d > 1e-12]
    if not kinetic:
        return False, "μs = μd on every pair: Bullet's Coulomb friction is exact"
    shown = ", ".join(kinetic[:3]) + (", …" if len(kinetic) > 3 else "")
    return True, f"μs ≠ μd on {len(kinetic)} pair(s): {shown}"


def _mujoco_kinetic(pairs: Sequence[PairMu]) -> tuple[bool, str]:
    """MuJoCo's own sliding friction lifts a box: μd N comes from the backend."""
    return True, "every sliding pair: μd N from the backend (MuJoCo's sliding friction lifts a box)"


def _reference_kinetic(pairs: Sequence[PairMu]) -> tuple[bool, str]:
    """The reference backend's Coulomb law has both coefficients."""
    return False, "the reference backend's Coulomb law gives μs and μd itself"


register(Engine("pybullet", "rigid.pybullet_backend", "PyBulletBackend", "pybullet",
                "pip install pybullet", _bullet_kinetic))
register(Engine("mujoco", "rigid.mujoco_backend", "MuJoCoBackend", "mujoco",
                "pip install -e '.[mujoco]'", _mujoco_kinetic))
register(Engine("reference", "rigid.reference", "ReferenceBackend", None, None,
                _reference_kinetic))
