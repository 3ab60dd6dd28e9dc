"""The PyBullet backend (the only module that imports pybullet).

Facts it rests on (pybullet 3.2.7; the measurements are in docs/results/engines.md):

- a pair's friction is the product of both bodies' ``lateralFriction``: every
  body gets √μs, so a pair gets √(μs_A μs_B), the geometric mean; a pair given
  its own μs (``set_pair_friction``) is met by solving for the per-body values
  whose products give every pair that can touch its μs, and refused when no
  such values exist (a product law cannot give, say, one interface of a
  stack 0.2 and the others 0.4);
- Bullet has one Coulomb coefficient: it runs with μs, and on every pair that
  slips (tangential speed at the contact centroid above ``slip_threshold``)
  equal and opposite forces (μs − μd)·N along the slip are added through the
  step (N from the last step's contacts, the slip from the velocities at the
  step's start), which gives μd while sliding;
- ``solverResidualThreshold=0``, 200 solver iterations and pyramid (not cone)
  friction stop static creep; damping is switched off; bodies use reduced
  (not maximal) coordinates;
- a contact's friction force is Bullet's plus the correction, μd N on a
  sliding pair;
- external forces are cleared after every ``stepSimulation``; ``normalForce``
  is the last substep's value, so it is multiplied by the substep count;
- contact queries are unfiltered; ``contactNormalOnB`` points from B to A.

Each backend owns a private DIRECT client, so two backends never share a world.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import tempfile

import numpy as np
import pybullet

from .stack import SLIP_SPEED
from .types import (BoxSpec, Contact, FrictionPairs, SpecError, check_step, check_wrench,
                    contacts_as_data, contacts_from_data, point_velocity, sum_points, tangential)


class PyBulletBackend:
    """Boxes in a private PyBullet world.

    Args:
        gravity: m/s², (3,).
        dt: step (s) of :meth:`step`.
        substeps: Bullet substeps per step.
        solver_iterations: constraint-solver iterations.
        slip_threshold: tangential speed (m/s) above which a pair slips.

    The μs → μd correction is applied to the pairs whose coefficients differ
    and only to them: where μs = μd Bullet's Coulomb friction is exact already.
    """

    name = "pybullet"
    features = frozenset({"free", "floor", "contact", "state"})

    def __init__(self, gravity=(0.0, 0.0, -9.81), dt: float = 0.005, substeps: int = 1,
                 solver_iterations: int = 200, slip_threshold: float = SLIP_SPEED):
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.slip_threshold = float(slip_threshold)
        self._c = pybullet.connect(pybullet.DIRECT)
        pybullet.setGravity(*[float(g) for g in gravity], physicsClientId=self._c)
        pybullet.setPhysicsEngineParameter(
            fixedTimeStep=self.dt, numSubSteps=self.substeps,
            numSolverIterations=int(solver_iterations), solverResidualThreshold=0.0,
            enableConeFriction=0, physicsClientId=self._c)
        self._specs: dict[int, BoxSpec] = {}
        self._names: dict[int, str] = {}
        self._wrench: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._ids: dict[str, int] = {}
        self._contacts: list[Contact] = []
        self._friction = FrictionPairs()

    def close(self) -> None:
        """Disconnect the private client."""
        if self._c is not None and pybullet.isConnected(self._c):
            pybullet.disconnect(self._c)
        self._c = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: pybullet may be gone already
            pass

    # ---------------------------------------------------------------- bodies
    def add_box(self, spec: BoxSpec) -> int:
        """Add a box with analytic inertia; fixed boxes have zero mass."""
        name = spec.name or f"body{len(self._specs)}"
        if name in self._names.values():
            raise ValueError(f"a body named '{name}' already exists")
        shape = pybullet.createCollisionShape(
            pybullet.GEOM_BOX, halfExtents=[0.5 * s for s in spec.size],
            physicsClientId=self._c)
        body = pybullet.createMultiBody(
            baseMass=0.0 if spec.fixed else spec.body_mass, baseCollisionShapeIndex=shape,
            basePosition=spec.center, baseOrientation=spec.orientation,
            physicsClientId=self._c)
        pybullet.changeDynamics(
            body, -1, lateralFriction=math.sqrt(spec.static_friction), restitution=0.0,
            rollingFriction=0.0, spinningFriction=0.0, linearDamping=0.0, angularDamping=0.0,
            physicsClientId=self._c)
        self._specs[body] = dataclasses.replace(spec, name=name)
        self._names[body] = name
        self._ids[name] = body
        if self._friction:
            self._lateral_friction()
        return body

    def set_pair_friction(self, pairs) -> None:
        """Give pairs their own (μs, μd), ``pairs`` of (body_a, body_b, static,
        dynamic); rigid.SpecError, and nothing changed, when Bullet's product
        law cannot give them together with every other pair that can touch."""
        before = self._friction.copy()
        try:
            for body_a, body_b, static, dynamic in pairs:
                for body in (body_a, body_b):
                    if body not in self._specs:
                        raise ValueError(f"unknown body handle {body!r}")
                self._friction.set(self._names[body_a], self._names[body_b], static, dynamic)
            self._lateral_friction()
        except ValueError:
            self._friction = before
            raise

    def _lateral_friction(self) -> None:
        """Per-body ``lateralFriction`` whose products give every pair that can
        touch (not both fixed) its μs: √μs of each box where that does it,
        else :meth:`_solve_lateral`."""
        bodies = list(self._specs)
        pairs = [(i, j, self._friction.of(self._specs[bodies[i]], self._specs[bodies[j]])[0])
                 for i, j in itertools.combinations(range(len(bodies)), 2)
                 if not (self._specs[bodies[i]].fixed and self._specs[bodies[j]].fixed)]
        value = np.sqrt([self._specs[body].static_friction for body in bodies])
        if any(abs(value[i] * value[j] - mu) > 1e-12 * mu for i, j, mu in pairs):
            value = self._solve_lateral(bodies, pairs)
        for body, mu in zip(bodies, value):
            pybullet.changeDynamics(body, -1, lateralFriction=float(mu),
                                    physicsClientId=self._c)

    def _solve_lateral(self, bodies: list[int], pairs: list[tuple[int, int, float]]) -> np.ndarray:
        """Per-body values x with x_i x_j = μs of every pair (i, j): least squares
        on the logarithms, checked exact (SpecError naming the worst pair). A
        body whose every pair has μs = 0 gets 0."""
        value = np.ones(len(bodies))
        frictionless = [k for k in range(len(bodies))
                        if all(mu == 0.0 for i, j, mu in pairs if k in (i, j))]
        value[frictionless] = 0.0
        rest = [(i, j, mu) for i, j, mu in pairs if value[i] and value[j]]
        if not rest:
            return value
        matrix = np.zeros((len(rest), len(bodies)))
        for row, (i, j, _) in enumerate(rest):
            matrix[row, [i, j]] = 1.0
        targets = np.log([max(mu, 1e-300) for _, _, mu in rest])
        logs = np.linalg.lstsq(matrix, targets, rcond=None)[0]
        miss = np.abs(matrix @ logs - targets)
        worst = int(np.argmax(miss))
        if miss[worst] > 1e-9:
            i, j, mu = rest[worst]
            raise SpecError("friction", f"cannot be given in pybullet: its pair friction is the "
                            f"product of one value per body, and no such values give "
                            f"'{self._names[bodies[i]]}'–'{self._names[bodies[j]]}' "
                            f"μs = {mu:g} together with the other pairs")
        used = sorted({k for i, j, _ in rest for k in (i, j)})
        value[used] = np.exp(logs[used])
        return value

    def name_of(self, body: int) -> str:
        """The name given to (or made up for) a body."""
        return self._names[body]

    def apply_wrench(self, body: int, force, torque) -> None:
        """World-axes force and torque about the COM, held through the next step."""
        if body not in self._specs:
            raise ValueError(f"unknown body handle {body!r}")
        self._wrench[body] = check_wrench(force, torque)

    def pose(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        pos, quat = pybullet.getBasePositionAndOrientation(body, physicsClientId=self._c)
        return np.array(pos), np.array(quat)

    def velocity(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        lin, ang = pybullet.getBaseVelocity(body, physicsClientId=self._c)
        return np.array(lin), np.array(ang)

    def set_pose(self, body: int, position, orientation) -> None:
        pybullet.resetBasePositionAndOrientation(body, list(position), list(orientation),
                                                 physicsClientId=self._c)

    def set_velocity(self, body: int, linear, angular) -> None:
        pybullet.resetBaseVelocity(body, list(linear), list(angular), physicsClientId=self._c)

    # ------------------------------------------------------------------ step
    def step(self, dt: float | None = None) -> None:
        """Apply the held wrenches and the kinetic corrections; advance ``dt``
        (default :attr:`dt`; another length is set for this step only)."""
        for body, (force, torque) in self._wrench.items():
            if self._specs[body].fixed:
                continue
            com, _ = self.pose(body)
            pybullet.applyExternalForce(body, -1, force.tolist(), com.tolist(),
                                        pybullet.WORLD_FRAME, physicsClientId=self._c)
            pybullet.applyExternalTorque(body, -1, torque.tolist(), pybullet.WORLD_FRAME,
                                         physicsClientId=self._c)
        corrections = self._kinetic_corrections()
        for a, b, point, force_on_a in corrections:
            for body, sign in ((a, 1.0), (b, -1.0)):
                if not self._specs[body].fixed:
                    pybullet.applyExternalForce(body, -1, (sign * force_on_a).tolist(),
                                                point.tolist(), pybullet.WORLD_FRAME,
                                                physicsClientId=self._c)
        self._wrench.clear()
        other = dt is not None and check_step(dt) != self.dt
        if other:
            pybullet.setPhysicsEngineParameter(fixedTimeStep=float(dt), physicsClientId=self._c)
        pybullet.stepSimulation(physicsClientId=self._c)
        if other:
            pybullet.setPhysicsEngineParameter(fixedTimeStep=self.dt, physicsClientId=self._c)
        self._contacts = self._gather_contacts(
            {(a, b): force_on_a for a, b, _, force_on_a in corrections})

    def _point_velocity(self, body: int, point: np.ndarray) -> np.ndarray:
        """Velocity (m/s) of the body's material point at ``point``."""
        center, _ = pybullet.getBasePositionAndOrientation(body, physicsClientId=self._c)
        velocity, omega = pybullet.getBaseVelocity(body, physicsClientId=self._c)
        return point_velocity(center, velocity, omega, point)

    def _slip(self, a: int, b: int, point: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Tangential velocity (m/s) of A relative to B at ``point``."""
        return tangential(self._point_velocity(a, point) - self._point_velocity(b, point), normal)

    def _kinetic_corrections(self) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
        """(A, B, point, force on A) along the slip for every slipping pair with μs > μd."""
        out = []
        for c in self._contacts:
            a, b = self._ids[c.body_a], self._ids[c.body_b]
            mu_s, mu_d = self._friction.of(self._specs[a], self._specs[b])
            if mu_s <= mu_d or c.normal_force <= 0:
                continue
            tangential = self._slip(a, b, c.point, c.normal)
            speed = float(np.linalg.norm(tangential))
            if speed > self.slip_threshold:
                out.append((a, b, c.point, (mu_s - mu_d) * c.normal_force * tangential / speed))
        return out

    def _gather_contacts(self, corrections: dict) -> list[Contact]:
        """The contact points of the last step, summed per pair; a pair's friction
        is Bullet's plus the kinetic correction applied through the step
        (``corrections``: force on A by (A, B)), so that a sliding pair reports
        the μd N it felt."""
        pairs: dict[tuple[int, int], list] = {}
        for pt in pybullet.getContactPoints(physicsClientId=self._c):
            a, b = pt[1], pt[2]
            sign = 1.0
            if a > b:
                a, b, sign = b, a, -1.0
            normal = sign * np.array(pt[7])
            friction = sign * (pt[10] * np.array(pt[11]) + pt[12] * np.array(pt[13]))
            pairs.setdefault((a, b), []).append(
                (np.array(pt[6]), normal, pt[9] * self.substeps, friction * self.substeps))
        contacts = []
        for (a, b), points in pairs.items():
            centroid, normal, total, friction = sum_points(points)
            slip = float(np.linalg.norm(self._slip(a, b, centroid, normal)))
            contacts.append(Contact(self._names[a], self._names[b], centroid, normal, total,
                                    friction + corrections.get((a, b), 0.0), slip))
        return contacts

    def contacts(self) -> list[Contact]:
        """The contacts of the last step, one per touching pair."""
        return list(self._contacts)

    # ------------------------------------------------------------- snapshots
    def state(self) -> dict:
        """A snapshot as plain data: Bullet's world as ``saveBullet`` bytes (contact
        caches included), the last contacts (for the kinetic correction) and held
        wrenches. Restoring it, in this or a fresh backend built the same way,
        replays bit-identically (docs/results/engines.md)."""
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "world.bullet")
            pybullet.saveBullet(path, physicsClientId=self._c)
            with open(path, "rb") as fh:
                world = fh.read()
        return {"bullet": world, "contacts": contacts_as_data(self._contacts),
                "wrench": dict(self._wrench)}

    def restore(self, state: dict) -> None:
        """Return to a snapshot of a backend with the same bodies."""
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "world.bullet")
            with open(path, "wb") as fh:
                fh.write(state["bullet"])
            pybullet.restoreState(fileName=path, physicsClientId=self._c)
        self._contacts = contacts_from_data(state["contacts"])
        self._wrench = dict(state["wrench"])
