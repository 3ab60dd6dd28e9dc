"""Rigid bodies seen by the fluid: placing body particles, and pressure wrenches.

Body particles keep their body-frame position (``state.body_local``); the caller
gives each body's pose and rigid velocity and :func:`place_bodies` moves its
particles there. The pressure force on a body (Nakaza et al. 2010; docs/explanation/method.md) is
Σ f_i over its surface particles with f_i = −p_face A_i n̂_i. Surface particles
sit half a spacing inside the faces, so p_face is extrapolated from the
particle's pressure with a linearly exact (matrix-corrected) gradient of its
non-dummy neighbours; without it a submerged box would feel buoyancy for a box
one spacing shorter. BODY particles are wetted boundary particles like WALL's
(never dormant), with DUMMY filling behind them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..args import Rows
from ..kinds import P_WETTED, ROW_NEAR_WATER, Kind
from ..pointwise import CPU as at
from .base import Boundary, KindRole
from .walls import DUMMY_ROLE

BODY_ROLE = KindRole(Kind.BODY, ROW_NEAR_WATER, P_WETTED)


@dataclass
class BodyFrames:
    """Poses and rigid velocities of B bodies, in world axes.

    Attributes:
        center: (B, 3) centre of mass (m).
        rotation: (B, 3, 3) body-to-world rotation matrices.
        velocity: (B, 3) linear velocity of the centre (m/s).
        angular_velocity: (B, 3) angular velocity (rad/s).
        needs_force: (B,) bool, bodies whose wrench is wanted (the others are
            skipped: a fixed block needs none).
        dry_faces: (B, 6) bool, body-frame faces (−x, +x, −y, +y, −z, +z) in
            contact with something solid: no water there, so they are left out
            of the pressure force; None means all faces are wet.
    """

    center: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    needs_force: np.ndarray
    dry_faces: np.ndarray | None = None

    @classmethod
    def at_rest(cls, center, needs_force=None) -> "BodyFrames":
        """Unrotated bodies at rest at ``center`` (B, 3)."""
        center = np.asarray(center, dtype=np.float64).reshape(-1, 3)
        b = center.shape[0]
        needs = np.ones(b, dtype=bool) if needs_force is None else np.asarray(needs_force, bool)
        return cls(center, np.tile(np.eye(3), (b, 1, 1)), np.zeros((b, 3)), np.zeros((b, 3)),
                   needs)

    @property
    def count(self) -> int:
        """Number of bodies B."""
        return self.center.shape[0]

    def moving(self) -> bool:
        """Whether any body has a non-zero velocity or angular velocity."""
        return bool(np.any(self.velocity) or np.any(self.angular_velocity))

    def advanced(self, tau: float) -> "BodyFrames":
        """The poses ``tau`` s later at constant velocities: c + v τ, and the
        rotation turned by ω τ (Rodrigues); velocities, needs and dry faces kept."""
        turn = np.array([_rotation_from_vector(w * tau)
                         for w in self.angular_velocity]).reshape(-1, 3, 3)
        return BodyFrames(self.center + self.velocity * tau, turn @ self.rotation, self.velocity,
                          self.angular_velocity, self.needs_force, self.dry_faces)


def _rotation_from_vector(phi: np.ndarray) -> np.ndarray:
    """(3, 3) rotation by |φ| rad about φ (rad, (3,))."""
    angle = float(np.linalg.norm(phi))
    if angle == 0.0:
        return np.eye(3)
    k = np.array([[0.0, -phi[2], phi[1]], [phi[2], 0.0, -phi[0]], [-phi[1], phi[0], 0.0]]) / angle
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * k @ k


@njit(cache=True, parallel=True)
def _place(body_id, body_local, center, rotation, velocity, omega, position, out_velocity):
    for i in prange(body_id.shape[0]):
        if body_id[i] >= 0:
            at.place_at(body_id, body_local, center, rotation, velocity, omega, i, position,
                        out_velocity)


def place_bodies(state, frames: BodyFrames) -> None:
    """Move every body particle rigidly to its body's pose, with velocity v + ω × (r − c)."""
    _place(state.body_id, state.body_local, frames.center, frames.rotation, frames.velocity,
           frames.angular_velocity, state.position, state.velocity)


class Surface(NamedTuple):
    """The surface particles of the bodies and what their forces need.

    Attributes:
        targets: (S,) indices of the surface particles summed.
        body_id: (N,) int32 body of each particle.
        body_area: (N, 3) body-frame outward area vectors (m², or m in 2D).
        rotation: (B, 3, 3) body-to-world rotations.
        dry: (B, 6) bool, faces left out (``BodyFrames.dry_faces``).
        re: r_e of the face-pressure gradient (m).
        half_pitch: l0/2 (m): surface particles sit that far inside a face.
        dim: 2 or 3.
    """

    targets: np.ndarray
    body_id: np.ndarray
    body_area: np.ndarray
    rotation: np.ndarray
    dry: np.ndarray
    re: float
    half_pitch: float
    dim: int


@njit(cache=True, parallel=True)
def _surface_forces(particles, rows, use_kind, surface, center, force, torque):
    """The force f_i (:func:`fluid.pointwise.face_force_at`) on each of the
    surface's ``targets`` into force (S, 3), and its torque about its body's
    centre (``center`` (B, 3), m) into torque (S, 3)."""
    position, kind, pressure = particles.position, particles.kind, particles.pressure
    start, index = rows.start, rows.index
    targets, body_id, body_area = surface.targets, surface.body_id, surface.body_area
    rotation, dry = surface.rotation, surface.dry
    no_wall, no_moment = np.zeros((0, 3)), np.zeros((0, 3, 3))
    for q in prange(targets.shape[0]):
        i = targets[q]
        fx, fy, fz = at.face_force_at(position, kind, pressure, start, index, use_kind, body_id,
                                      body_area, rotation, dry, i, surface.re,
                                      surface.half_pitch, surface.dim, no_wall, no_moment)
        force[q, 0], force[q, 1], force[q, 2] = fx, fy, fz
        torque[q, 0], torque[q, 1], torque[q, 2] = at.torque_at(position, center, body_id[i], i,
                                                                fx, fy, fz)


@njit(cache=True, parallel=True)
def _force_surface(kind, body_id, body_area, needs_force, out):
    """out[i]: particle i is on the surface of a body whose force is wanted."""
    for i in prange(kind.shape[0]):
        out[i] = at.feels_force_at(kind, body_id, body_area, needs_force, i)


def body_wrenches(state, rows: Rows, frames: BodyFrames, spacing: float, radius: float,
                  dimension: int, use_kind: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Net pressure force and torque about each body's centre, world axes
    (dry faces left out).

    Args:
        state: the particle state (pressures solved at its positions).
        rows: neighbour rows valid at the current positions.
        frames: the bodies' poses; only ``needs_force`` bodies are summed.
        spacing: l0 (m); surface particles sit l0/2 inside their faces.
        radius: r_e of the face-pressure gradient (m).
        dimension: 2 (forces per unit width, N/m) or 3 (N).
        use_kind: (K,) bool, the kinds the face-pressure gradient sees
            (:meth:`fluid.boundaries.KindTable.in_pressure`).

    Returns:
        (force, torque), each (B, 3); zero for bodies not needing a force.
    """
    n_bodies = frames.count
    force = np.zeros((n_bodies, 3))
    torque = np.zeros((n_bodies, 3))
    if n_bodies == 0:
        return force, torque
    surface = np.empty(state.size, dtype=np.bool_)
    _force_surface(state.kind, state.body_id, state.body_area,
                   np.ascontiguousarray(frames.needs_force, dtype=np.bool_), surface)
    targets = np.flatnonzero(surface)
    if targets.size == 0:
        return force, torque
    f = np.empty((targets.size, 3))
    t = np.empty((targets.size, 3))
    dry = (np.zeros((n_bodies, 6), dtype=np.bool_) if frames.dry_faces is None
           else np.ascontiguousarray(frames.dry_faces, dtype=np.bool_))
    _surface_forces(state.particles(), rows, use_kind,
                    Surface(targets, state.body_id, state.body_area, frames.rotation, dry,
                            radius, 0.5 * spacing, dimension), frames.center, f, t)
    ids = state.body_id[targets]
    for a in range(3):
        force[:, a] = np.bincount(ids, weights=f[:, a], minlength=n_bodies)
        torque[:, a] = np.bincount(ids, weights=t[:, a], minlength=n_bodies)
    return force, torque


class BodyParticles(Boundary):
    """Rigid bodies made of particles: BODY layers with DUMMY behind them,
    placed by the caller (:func:`place_bodies`); their pressure wrench is
    :meth:`wrenches`.

    Args:
        spacing: l0 (m).
        radius: r_e of the face-pressure gradient (m).
        dimension: 2 or 3.
        use_kind: (K,) bool, the kinds that carry a pressure.
    """

    name = "bodies"
    roles = (BODY_ROLE, DUMMY_ROLE)

    def __init__(self, spacing: float, radius: float, dimension: int, use_kind: np.ndarray):
        self.spacing = spacing
        self.radius = radius
        self.dimension = dimension
        self.use_kind = use_kind

    def wrenches(self, state, rows: Rows, frames: BodyFrames) -> tuple[np.ndarray, np.ndarray]:
        """(force, torque), each (B, 3): :func:`body_wrenches` of the bodies."""
        return body_wrenches(state, rows, frames, self.spacing, self.radius, self.dimension,
                             self.use_kind)
