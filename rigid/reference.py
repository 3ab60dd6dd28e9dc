"""A pure-NumPy reference backend: rigid boxes with exactly known dynamics.

What it simulates, exactly and nothing more:

- free bodies: gravity, the applied wrench, Euler's equations with the
  gyroscopic term, semi-implicit Euler steps (velocity first, then pose), the
  orientation advanced by the exact rotation of ω·Δt;
- fixed bodies, which never move;
- a box resting flat on the top face of a fixed box (``floor`` feature): no
  penetration, Coulomb friction with static μs and dynamic μd of the pair, and
  no rotation while supported (it cannot tip).

No other contact is detected: boxes pass through each other and through walls.
It lets tests swap the engine and check the coupling without PyBullet.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from . import rotation
from .types import BoxSpec, Contact, FrictionPairs, check_step, check_wrench

#: how close (m) a bottom face must be to a support's top face to rest on it
GAP = 1e-6


@dataclass
class _Body:
    spec: BoxSpec
    name: str
    position: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def copy(self) -> "_Body":
        return _Body(self.spec, self.name, self.position.copy(), self.orientation.copy(),
                     self.velocity.copy(), self.angular_velocity.copy())


#: the fields of a body that a step changes (what a snapshot holds)
_MOTION = ("position", "orientation", "velocity", "angular_velocity")


class ReferenceBackend:
    """See the module docstring. Arguments as :func:`rigid.make_backend`."""

    name = "reference"
    features = frozenset({"free", "floor", "state"})

    def __init__(self, gravity=(0.0, 0.0, -9.81), dt: float = 0.005, substeps: int = 1):
        self.gravity = np.asarray(gravity, dtype=np.float64)
        self.dt = float(dt)
        self.substeps = int(substeps)
        self._bodies: list[_Body] = []
        self._wrench: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._contacts: list[Contact] = []
        self._friction = FrictionPairs()

    def add_box(self, spec: BoxSpec) -> int:
        name = spec.name or f"body{len(self._bodies)}"
        if any(b.name == name for b in self._bodies):
            raise ValueError(f"a body named '{name}' already exists")
        self._bodies.append(_Body(dataclasses.replace(spec, name=name), name,
                                  np.array(spec.center), np.array(spec.orientation)))
        return len(self._bodies) - 1

    def set_pair_friction(self, pairs) -> None:
        """Any pair may have its own (μs, μd): ``pairs`` of (body_a, body_b,
        static, dynamic)."""
        for body_a, body_b, static, dynamic in pairs:
            for body in (body_a, body_b):
                if not 0 <= body < len(self._bodies):
                    raise ValueError(f"unknown body handle {body!r}")
            self._friction.set(self._bodies[body_a].name, self._bodies[body_b].name, static,
                               dynamic)

    def name_of(self, body: int) -> str:
        return self._bodies[body].name

    def apply_wrench(self, body: int, force, torque) -> None:
        if not 0 <= body < len(self._bodies):
            raise ValueError(f"unknown body handle {body!r}")
        self._wrench[body] = check_wrench(force, torque)

    def pose(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        b = self._bodies[body]
        return b.position.copy(), b.orientation.copy()

    def velocity(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        b = self._bodies[body]
        return b.velocity.copy(), b.angular_velocity.copy()

    def set_pose(self, body: int, position, orientation) -> None:
        b = self._bodies[body]
        b.position = np.array(position, dtype=np.float64)
        b.orientation = np.array(orientation, dtype=np.float64)

    def set_velocity(self, body: int, linear, angular) -> None:
        b = self._bodies[body]
        b.velocity = np.array(linear, dtype=np.float64)
        b.angular_velocity = np.array(angular, dtype=np.float64)

    def contacts(self) -> list[Contact]:
        return list(self._contacts)

    def state(self) -> list[dict]:
        """A snapshot as plain data: each body's pose and velocities."""
        return [{name: getattr(b, name).copy() for name in _MOTION} for b in self._bodies]

    def restore(self, state: list[dict]) -> None:
        """Return to a snapshot of a backend with the same bodies."""
        self._bodies = [dataclasses.replace(b, **{name: np.array(s[name]) for name in _MOTION})
                        for b, s in zip(self._bodies, state)]
        self._contacts = []

    # ------------------------------------------------------------------ step
    def step(self, dt: float | None = None) -> None:
        """Advance ``dt`` (default :attr:`dt`) in ``substeps`` equal parts with the
        held wrenches."""
        h = check_step(self.dt if dt is None else dt) / self.substeps
        contacts = {}
        for _ in range(self.substeps):
            for k, body in enumerate(self._bodies):
                if body.spec.fixed:
                    continue
                force, torque = self._wrench.get(k, (np.zeros(3), np.zeros(3)))
                contact = self._advance(body, force, torque, h)
                if contact is not None:
                    contacts[k] = contact
        self._wrench.clear()
        self._contacts = list(contacts.values())

    def _support(self, body: _Body) -> _Body | None:
        """The fixed box whose top face this unrotated box rests on, if any."""
        if not np.allclose(np.abs(rotation.matrix(body.orientation)), np.eye(3), atol=1e-9):
            return None
        half = 0.5 * np.asarray(body.spec.size)
        bottom = body.position[2] - half[2]
        for other in self._bodies:
            if not other.spec.fixed or other is body:
                continue
            o_half = 0.5 * np.asarray(other.spec.size)
            top = other.position[2] + o_half[2]
            overlap = np.all(np.abs(body.position[:2] - other.position[:2])
                             < half[:2] + o_half[:2])
            if overlap and abs(bottom - top) < GAP:
                return other
        return None

    def _advance(self, body: _Body, force, torque, h) -> Contact | None:
        m = body.spec.body_mass
        accel = force / m + self.gravity
        support = self._support(body)
        contact = None
        if support is not None and accel[2] <= 0.0 and body.velocity[2] <= 0.0:
            contact, accel = self._floor_contact(body, support, accel)
        else:
            rot = rotation.matrix(body.orientation)
            inertia = rot @ np.diag(body.spec.inertia) @ rot.T
            w = body.angular_velocity
            body.angular_velocity = w + h * np.linalg.solve(inertia,
                                                            torque - np.cross(w, inertia @ w))
        before = body.velocity[:2].copy()
        body.velocity = body.velocity + h * accel
        if contact is not None and contact.slip_speed > 0 and body.velocity[:2] @ before <= 0:
            body.velocity[:2] = 0.0  # kinetic friction stops a box, never drives it back
        body.position = body.position + h * body.velocity
        turn = rotation.from_rotation_vector(body.angular_velocity * h)
        body.orientation = rotation.multiply(turn, body.orientation)
        body.orientation /= np.linalg.norm(body.orientation)
        return contact

    def _floor_contact(self, body, support, accel):
        """Normal force and Coulomb friction of a box resting on ``support``."""
        m = body.spec.body_mass
        normal_force = -m * accel[2]
        mu_s, mu_d = self._friction.of(body.spec, support.spec)
        tangential = m * accel[:2]
        v_t = body.velocity[:2]
        speed = float(np.linalg.norm(v_t))
        if speed == 0.0 and np.linalg.norm(tangential) <= mu_s * normal_force:
            friction = -tangential
        else:
            direction = v_t / speed if speed > 0 else tangential / np.linalg.norm(tangential)
            friction = -mu_d * normal_force * direction
        accel = np.array([*(tangential + friction) / m, 0.0])
        body.velocity[2] = 0.0
        body.angular_velocity = np.zeros(3)
        centre = body.position - np.array([0.0, 0.0, 0.5 * body.spec.size[2]])
        contact = Contact(body.name, support.name, centre, np.array([0.0, 0.0, 1.0]),
                          normal_force, np.array([*friction, 0.0]), speed)
        return contact, accel
