"""Data types shared by every rigid backend: box specs, contacts, validation."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np


class SpecError(ValueError):
    """An invalid box or friction value; ``field`` names it, ``problem`` says why."""

    def __init__(self, field: str, problem: str):
        self.field = field
        self.problem = problem
        super().__init__(f"'{field}' {problem}")


def check_friction(static: float, dynamic: float) -> None:
    """Coulomb coefficients must be finite, ≥ 0, and μd ≤ μs; SpecError otherwise."""
    for name, value in (("static_friction", static), ("dynamic_friction", dynamic)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise SpecError(name, f"must be a finite number >= 0 (got {value!r})")
    if dynamic > static:
        raise SpecError("dynamic_friction", f"{dynamic} exceeds static_friction {static}")


def combine_friction(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """(μs, μd) of a pair of surfaces with (μs, μd) ``a`` and ``b``: the
    geometric means √(μ_A μ_B), so equal values give that value."""
    return math.sqrt(a[0] * b[0]), math.sqrt(a[1] * b[1])


def _finite_vector(name: str, value, length: int = 3) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except TypeError:
        raise SpecError(name, f"must be {length} numbers (got {value!r})") from None
    if len(out) != length or not all(math.isfinite(v) for v in out):
        raise SpecError(name, f"must be {length} finite numbers (got {value!r})")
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
        static_friction: Coulomb's static coefficient μs (≥ 0); a pair of
            surfaces uses the geometric mean √(μ_A μ_B) of each side's.
        dynamic_friction: the dynamic coefficient μd, 0 ≤ μd ≤ μs (the same rule).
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
            raise SpecError("size", f"must be positive in every axis (got {self.size!r})")
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "center", _finite_vector("center", self.center))
        quat = _finite_vector("orientation", self.orientation, 4)
        if abs(math.sqrt(sum(q * q for q in quat)) - 1.0) > 1e-6:
            raise SpecError("orientation", f"must be a unit quaternion (got {self.orientation!r})")
        object.__setattr__(self, "orientation", quat)
        if not (math.isfinite(self.density) and self.density > 0):
            raise SpecError("density", f"must be a finite number > 0 (got {self.density!r})")
        if self.mass is not None and not (math.isfinite(self.mass) and self.mass > 0):
            raise SpecError("mass", f"must be a finite number > 0 (got {self.mass!r})")
        check_friction(self.static_friction, self.dynamic_friction)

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
        body_a: the first body's name.
        body_b: the second body's name.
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


def contacts_as_data(contacts) -> list[dict]:
    """Contacts as plain data (a dict of each one's fields), for a snapshot."""
    return [dataclasses.asdict(c) for c in contacts]


def contacts_from_data(rows) -> list[Contact]:
    """:func:`contacts_as_data`'s inverse."""
    return [Contact(**row) for row in rows]


def sum_points(points) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """A pair's contact points summed: ``points`` of (point (3,), normal (3,)
    from B to A, normal force N, friction force on A (3,)) → (force-weighted
    centroid, weighted unit normal, total normal force, total friction)."""
    forces = np.array([p[2] for p in points])
    total = float(forces.sum())
    weights = forces / total if total > 0 else np.full(len(points), 1 / len(points))
    centroid = sum(w * p[0] for w, p in zip(weights, points))
    normal = sum(w * p[1] for w, p in zip(weights, points))
    return centroid, normal / np.linalg.norm(normal), total, sum(p[3] for p in points)


def point_velocity(center, velocity, angular_velocity, point) -> np.ndarray:
    """(3,) velocity (m/s) of a body's material point at ``point`` (m):
    v + ω × (p − c), for the body's centre ``center`` (m), ``velocity`` (m/s)
    and ``angular_velocity`` (rad/s), each (3,)."""
    vx, vy, vz = velocity
    wx, wy, wz = angular_velocity
    rx, ry, rz = point[0] - center[0], point[1] - center[1], point[2] - center[2]
    # written out: np.cross dominated a step's overhead (docs/results/performance.md)
    return np.array([vx + wy * rz - wz * ry, vy + wz * rx - wx * rz,
                     vz + wx * ry - wy * rx])


def tangential(relative: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(3,) the part of a relative velocity ``relative`` across the unit ``normal``:
    the slip of a contact."""
    return relative - relative.dot(normal) * normal


def pair_friction(a: BoxSpec, b: BoxSpec) -> tuple[float, float]:
    """(μs, μd) of a pair of boxes (:func:`combine_friction`)."""
    return combine_friction((a.static_friction, a.dynamic_friction),
                            (b.static_friction, b.dynamic_friction))


class FrictionPairs:
    """(μs, μd) of every pair of boxes: the pairs set here override the
    geometric mean of the two boxes' own values (:func:`pair_friction`)."""

    def __init__(self):
        self._set: dict[frozenset, tuple[float, float]] = {}

    def set(self, a: str, b: str, static: float, dynamic: float) -> None:
        """Give the pair of boxes named ``a`` and ``b`` its own coefficients."""
        if a == b:
            raise SpecError("friction", f"pairs a body with itself ('{a}')")
        check_friction(static, dynamic)
        self._set[frozenset((a, b))] = (float(static), float(dynamic))

    def __bool__(self) -> bool:
        return bool(self._set)

    def copy(self) -> "FrictionPairs":
        out = FrictionPairs()
        out._set = dict(self._set)
        return out

    def of(self, a: BoxSpec, b: BoxSpec) -> tuple[float, float]:
        """(μs, μd) of the pair of boxes ``a`` and ``b`` (named)."""
        return self._set.get(frozenset((a.name, b.name))) or pair_friction(a, b)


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
