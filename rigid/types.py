"""Data types shared by every rigid backend: box specs, contacts, validation."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _finite_vector(name: str, value, length: int = 3) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except TypeError:
        raise ValueError(f"'{name}' must be {length} numbers (got {value!r})") from None
    if len(out) != length or not all(math.isfinite(v) for v in out):
        raise ValueError(f"'{name}' must be {length} finite numbers (got {value!r})")
    return out


@dataclass(frozen=True)
class BoxSpec:
    """A rectangular box.

    Attributes:
        size: edge lengths (m), all > 0.
        center: centre of mass in world coordinates (m).
        orientation: unit quaternion (x, y, z, w), body to world.
        density: kg/m³ (> 0); ignored when ``mass`` is given or ``fixed``.
        mass: kg (> 0), overrides density.
        fixed: immovable (floor, walls, a fixed block).
        static_friction, dynamic_friction: Coulomb coefficients, 0 ≤ μd ≤ μs.
            A pair of surfaces uses the geometric mean √(μ_A μ_B) of each.
        name: unique name; made up by the backend when empty.
    """

    size: tuple[float, float, float]
    center: tuple[float, float, float]
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    density: float = 2300.0
    mass: float | None = None
    fixed: bool = False
    static_friction: float = 0.4
    dynamic_friction: float = 0.3
    name: str = ""

    def __post_init__(self) -> None:
        size = _finite_vector("size", self.size)
        if min(size) <= 0:
            raise ValueError(f"'size' must be positive in every axis (got {self.size!r})")
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "center", _finite_vector("center", self.center))
        quat = _finite_vector("orientation", self.orientation, 4)
        if abs(math.sqrt(sum(q * q for q in quat)) - 1.0) > 1e-6:
            raise ValueError(f"'orientation' must be a unit quaternion (got {self.orientation!r})")
        object.__setattr__(self, "orientation", quat)
        if not (math.isfinite(self.density) and self.density > 0):
            raise ValueError(f"'density' must be a finite number > 0 (got {self.density!r})")
        if self.mass is not None and not (math.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"'mass' must be a finite number > 0 (got {self.mass!r})")
        for name in ("static_friction", "dynamic_friction"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"'{name}' must be a finite number >= 0 (got {value!r})")
        if self.dynamic_friction > self.static_friction:
            raise ValueError(f"'dynamic_friction' ({self.dynamic_friction}) must not exceed "
                             f"'static_friction' ({self.static_friction})")

    @property
    def volume(self) -> float:
        """m³."""
        return self.size[0] * self.size[1] * self.size[2]

    @property
    def body_mass(self) -> float:
        """kg: ``mass`` if given, else density × volume."""
        return self.mass if self.mass is not None else self.density * self.volume

    @property
    def inertia(self) -> np.ndarray:
        """Principal moments of inertia about the centre (kg m²), shape (3,)."""
        a, b, c = self.size
        m = self.body_mass
        return m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


@dataclass(frozen=True)
class Contact:
    """The contact between two bodies, summed over its contact points.

    Attributes:
        body_a, body_b: the bodies' names.
        point: force-weighted centroid of the contact points (m), (3,).
        normal: unit normal from B to A, (3,).
        normal_force: total normal force (N) ≥ 0.
        friction_force: friction force on A (N), (3,), tangential.
        slip_speed: tangential speed of A relative to B at the centroid (m/s).
    """

    body_a: str
    body_b: str
    point: np.ndarray
    normal: np.ndarray
    normal_force: float
    friction_force: np.ndarray
    slip_speed: float


def pair_friction(a: BoxSpec, b: BoxSpec) -> tuple[float, float]:
    """(μs, μd) of a pair of surfaces: the geometric means."""
    return (math.sqrt(a.static_friction * b.static_friction),
            math.sqrt(a.dynamic_friction * b.dynamic_friction))


def check_wrench(force, torque) -> tuple[np.ndarray, np.ndarray]:
    """Validated (force, torque) arrays (3,) each; NaN or infinity raises ValueError."""
    f = np.asarray(force, dtype=np.float64).reshape(-1)
    t = np.asarray(torque, dtype=np.float64).reshape(-1)
    if f.shape != (3,) or not np.all(np.isfinite(f)):
        raise ValueError(f"'force' must be three finite numbers (got {force!r})")
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise ValueError(f"'torque' must be three finite numbers (got {torque!r})")
    return f, t


def check_step(dt) -> float:
    """A validated step length (s): a finite number > 0, else ValueError."""
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) \
            or not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"'dt' must be a finite number > 0 (got {dt!r})")
    return float(dt)
