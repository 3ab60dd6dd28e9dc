"""The MuJoCo backend (the only module that imports mujoco).

Facts it rests on (mujoco 4.1; the measurements are in docs/results/engines.md):

- the world is an MJCF model built in memory from the boxes added so far and
  compiled again when a box is added (the moving bodies keep their pose and
  velocity); each backend owns its model and data;
- every pair of boxes that can touch (not both fixed) is an explicit
  ``<pair>`` with its own friction and the geoms collide through those pairs
  only, so each pair gets exactly its μs (the geometric mean √(μ_A μ_B) or a
  ``set_pair_friction`` value) — no combination rule of the engine is used;
- MuJoCo has one friction coefficient per contact, and its sliding friction
  is not Coulomb's: the convex contact model gives a sliding contact a
  separating velocity of about μ times the slip speed, so a box pushed
  sliding hops off the floor in every other step and feels a fraction of
  μd N. So the engine's friction (at μs) acts only on pairs that stick; a
  pair that slips at the start of a step (tangential speed above
  ``slip_threshold`` at its contact centroid) is frictionless in MuJoCo for
  that step and gets, at each contact point, μd N_i against the slip there
  from the backend (N_i from the last step; point by point, so that friction
  resists turning as well as sliding); a step in which that force would turn
  a slip back is taken again with the pair sticking — so a pair stops where
  Coulomb's law stops it and holds with μs afterwards — and a step in which
  a sticking pair breaks away is taken again with the pair sliding from its
  start, so that MuJoCo's friction never carries a slip. This applies where
  μs = μd as well;
- contacts are soft in MuJoCo: a resting box sinks until the constraint's
  spring carries it, and static friction creeps. The defaults (impedance
  0.999, time constant twice the substep, elliptic cones with impratio 10, 20
  no-slip iterations) keep the sink and the creep far below the conformance
  suite's 0.01 mm (benchmarks/mujoco_settings.py measures them);
- a moving box is a body with a free joint whose frame is its centre of mass:
  ``qpos`` holds its centre and quaternion (w, x, y, z), ``qvel`` its linear
  velocity in world axes and its angular velocity in body axes; a fixed box is
  a static body (no joint);
- ``xfrc_applied`` is a world-axes force and torque at the centre of mass, held
  through every substep of a step and then cleared;
- ``mj_contactForce`` gives a contact's force in its frame, whose first row is
  the normal from geom1 to geom2: the force on geom2.
"""

from __future__ import annotations

import dataclasses
import itertools

import mujoco
import numpy as np

from .stack import SLIP_SPEED
from .types import (BoxSpec, Contact, FrictionPairs, check_step, check_wrench, contacts_as_data,
                    contacts_from_data, point_velocity, sum_points, tangential)

#: the parts of MuJoCo's state a snapshot carries: time, qpos, qvel, warm start,
#: applied forces (mjSTATE_INTEGRATION)
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class MuJoCoBackend:
    """Boxes in a private MuJoCo model.

    Args:
        gravity: m/s², (3,).
        dt: step (s) of :meth:`step`.
        substeps: MuJoCo steps per step (each ``dt / substeps``).
        solver_iterations: constraint-solver iterations.
        tolerance: constraint-solver tolerance.
        noslip_iterations: iterations of MuJoCo's no-slip post-solver, which
            removes the soft friction constraint's creep.
        impratio: friction-to-normal impedance ratio of the elliptic cone.
        impedance: the contact constraints' impedance (solimp), < 1.
        time_constant: the contacts' spring time constant (s); None gives
            twice the substep, the stiffest MuJoCo keeps stable.
        slip_threshold: tangential speed (m/s) above which a pair slips.
        cone: MuJoCo's friction cone, "elliptic" or "pyramidal" (under a load
            just below μs the pyramid creeps past ``slip_threshold``, and the
            box then slides).
    """

    name = "mujoco"
    features = frozenset({"free", "floor", "contact", "state"})

    def __init__(self, gravity=(0.0, 0.0, -9.81), dt: float = 0.005, substeps: int = 1,
                 solver_iterations: int = 100, tolerance: float = 1e-10,
                 noslip_iterations: int = 20, impratio: float = 10.0, impedance: float = 0.999,
                 time_constant: float | None = None, slip_threshold: float = SLIP_SPEED,
                 cone: str = "elliptic"):
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.gravity = tuple(float(g) for g in gravity)
        self.solver_iterations = int(solver_iterations)
        self.tolerance = float(tolerance)
        self.noslip_iterations = int(noslip_iterations)
        self.impratio = float(impratio)
        self.impedance = float(impedance)
        self.time_constant = 2.0 * self.dt / self.substeps if time_constant is None \
            else float(time_constant)
        self.slip_threshold = float(slip_threshold)
        if cone not in ("elliptic", "pyramidal"):
            raise ValueError(f"'cone' must be 'elliptic' or 'pyramidal' (got {cone!r})")
        self.cone = cone
        self._specs: list[BoxSpec] = []
        self._friction = FrictionPairs()
        self._wrench: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._contacts: list[Contact] = []
        self._model = None
        self._data = None
        self._pairs: list[tuple[int, int]] = []  # body handles of each <pair>, in order
        self._row: dict[tuple[int, int], int] = {}  # … and back
        self._dof: dict[int, int] = {}  # moving body → its first qpos index
        self._dof_v: dict[int, int] = {}  # … and its first qvel index
        self._body_id: list[int] = []  # MuJoCo body id of each box
        self._geom_body: dict[int, int] = {}  # MuJoCo geom id → box
        self._sliding: set[tuple[int, int]] = set()
        #: the last step's contact points by pair: (point, normal from B to A, N)
        self._points: dict[tuple[int, int], list] = {}

    # ---------------------------------------------------------------- bodies
    def add_box(self, spec: BoxSpec) -> int:
        """Add a box with analytic inertia; the model is compiled again with it."""
        name = spec.name or f"body{len(self._specs)}"
        if any(s.name == name for s in self._specs):
            raise ValueError(f"a body named '{name}' already exists")
        self._specs.append(dataclasses.replace(spec, name=name))
        self._compile()
        return len(self._specs) - 1

    def _check(self, body: int) -> None:
        if not (isinstance(body, (int, np.integer)) and 0 <= body < len(self._specs)):
            raise ValueError(f"unknown body handle {body!r}")

    def name_of(self, body: int) -> str:
        return self._specs[body].name

    def set_pair_friction(self, pairs) -> None:
        """Give pairs their own (μs, μd): ``pairs`` of (body_a, body_b, static,
        dynamic). Every pair is an explicit MuJoCo pair, so any values can be given."""
        before = self._friction.copy()
        try:
            for body_a, body_b, static, dynamic in pairs:
                self._check(body_a)
                self._check(body_b)
                self._friction.set(self._specs[body_a].name, self._specs[body_b].name,
                                   static, dynamic)
        except ValueError:
            self._friction = before
            raise
        self._set_pair_coefficients()

    def _mu(self, a: int, b: int) -> tuple[float, float]:
        return self._friction.of(self._specs[a], self._specs[b])

    # ---------------------------------------------------------------- model
    def _xml(self) -> str:
        """The MJCF of the boxes added so far."""
        sub = self.dt / self.substeps
        solref = f"{self.time_constant:.17g} 1"
        solimp = f"{self.impedance:.17g} {self.impedance:.17g} 0.001"
        bodies = []
        for k, s in enumerate(self._specs):
            x, y, z, w = s.orientation
            half = " ".join(f"{0.5 * v:.17g}" for v in s.size)
            where = (f'pos="{" ".join(f"{v:.17g}" for v in s.center)}" '
                     f'quat="{w:.17g} {x:.17g} {y:.17g} {z:.17g}"')
            geom = f'<geom name="g{k}" type="box" size="{half}" contype="0" conaffinity="0"/>'
            if s.fixed:
                bodies.append(f'<body name="b{k}" {where}>{geom}</body>')
            else:
                inertia = " ".join(f"{v:.17g}" for v in s.inertia)
                bodies.append(f'<body name="b{k}" {where}><freejoint/>'
                              f'<inertial pos="0 0 0" mass="{s.body_mass:.17g}" '
                              f'diaginertia="{inertia}"/>{geom}</body>')
        self._pairs = [(i, j) for i, j in itertools.combinations(range(len(self._specs)), 2)
                       if not (self._specs[i].fixed and self._specs[j].fixed)]
        pairs = [f'<pair geom1="g{i}" geom2="g{j}" condim="3" friction="1 1 0 0 0" '
                 f'solref="{solref}" solimp="{solimp}"/>' for i, j in self._pairs]
        gravity = " ".join(f"{g:.17g}" for g in self.gravity)
        return (f'<mujoco><option timestep="{sub:.17g}" gravity="{gravity}" integrator="Euler" '
                f'cone="{self.cone}" impratio="{self.impratio:.17g}" '
                f'iterations="{self.solver_iterations}" tolerance="{self.tolerance:.17g}" '
                f'noslip_iterations="{self.noslip_iterations}"/>'
                f'<worldbody>{"".join(bodies)}</worldbody>'
                f'<contact>{"".join(pairs)}</contact></mujoco>')

    def _compile(self) -> None:
        """Build the model of every box; the moving boxes already simulated keep
        their pose and velocity."""
        kept = {k: (self._data.qpos[i:i + 7].copy(), self._data.qvel[self._dof_v[k]:
                                                                     self._dof_v[k] + 6].copy())
                for k, i in self._dof.items()} if self._data is not None else {}
        self._model = mujoco.MjModel.from_xml_string(self._xml())
        self._data = mujoco.MjData(self._model)
        self._body_id = [int(self._model.body(f"b{k}").id) for k in range(len(self._specs))]
        self._geom_body = {int(self._model.geom(f"g{k}").id): k for k in range(len(self._specs))}
        self._dof, self._dof_v = {}, {}
        for k, s in enumerate(self._specs):
            if s.fixed:
                continue
            joint = self._model.body_jntadr[self._body_id[k]]
            self._dof[k] = int(self._model.jnt_qposadr[joint])
            self._dof_v[k] = int(self._model.jnt_dofadr[joint])
            if k in kept:
                q, v = kept[k]
                self._data.qpos[self._dof[k]:self._dof[k] + 7] = q
                self._data.qvel[self._dof_v[k]:self._dof_v[k] + 6] = v
        self._set_pair_coefficients()

    def _set_pair_coefficients(self) -> None:
        """Each pair's μs in MuJoCo's pair table."""
        if self._model is None:
            return
        self._row = {pair: row for row, pair in enumerate(self._pairs)}
        self._model.pair_friction[:, :2] = np.array(
            [self._mu(a, b)[0] for a, b in self._pairs]).reshape(-1, 1)
        self._set_contact_dimensions()

    def _set_contact_dimensions(self) -> None:
        """Each pair's contact dimension for the next step: a sliding pair is
        frictionless in MuJoCo (its μd N comes from :meth:`_kinetic_friction`),
        the others have MuJoCo's friction at μs (none where μs = 0)."""
        dims = np.where(self._model.pair_friction[:, 0] > 0, 3, 1)
        dims[[self._row[pair] for pair in self._sliding]] = 1
        self._model.pair_dim[:] = dims

    # ------------------------------------------------------------- kinematics
    def apply_wrench(self, body: int, force, torque) -> None:
        """World-axes force and torque about the COM, held through the next step."""
        self._check(body)
        self._wrench[body] = check_wrench(force, torque)

    def pose(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        self._check(body)
        if body not in self._dof:
            w, x, y, z = self._model.body_quat[self._body_id[body]]
            return self._model.body_pos[self._body_id[body]].copy(), np.array([x, y, z, w])
        q = self._data.qpos[self._dof[body]:self._dof[body] + 7]
        return q[:3].copy(), np.array([q[4], q[5], q[6], q[3]])

    def velocity(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        self._check(body)
        if body not in self._dof:
            return np.zeros(3), np.zeros(3)
        v = self._data.qvel[self._dof_v[body]:self._dof_v[body] + 6]
        return v[:3].copy(), self._rotate(body, v[3:])

    def _rotate(self, body: int, vector, inverse: bool = False) -> np.ndarray:
        """A moving body's body-axes vector in world axes (or back, ``inverse``)."""
        i = self._dof[body]
        quat = self._data.qpos[i + 3:i + 7].copy()
        if inverse:
            quat[1:] *= -1.0
        out = np.zeros(3)
        mujoco.mju_rotVecQuat(out, np.asarray(vector, dtype=np.float64), quat)
        return out

    def set_pose(self, body: int, position, orientation) -> None:
        self._check(body)
        x, y, z, w = (float(v) for v in orientation)
        if body not in self._dof:
            self._model.body_pos[self._body_id[body]] = position
            self._model.body_quat[self._body_id[body]] = (w, x, y, z)
            return
        i = self._dof[body]
        self._data.qpos[i:i + 3] = position
        self._data.qpos[i + 3:i + 7] = (w, x, y, z)

    def set_velocity(self, body: int, linear, angular) -> None:
        self._check(body)
        if body not in self._dof:
            return
        i = self._dof_v[body]
        self._data.qvel[i:i + 3] = linear
        self._data.qvel[i + 3:i + 6] = self._rotate(body, angular, inverse=True)

    # ------------------------------------------------------------------ step
    def step(self, dt: float | None = None) -> None:
        """Apply the held wrenches and the kinetic friction of the sliding pairs;
        advance ``dt`` (default :attr:`dt`) in ``substeps`` MuJoCo steps.

        A pair that slips at the step's start slides (frictionless in MuJoCo,
        μd N from the backend). A step in which that force would turn a
        slip back is taken again with the pair sticking, so kinetic friction
        stops a pair but never drives it back; a step in which a sticking pair
        breaks away is taken again with it sliding from the start, so that
        MuJoCo's own friction never carries a slip (it lifts a box, and the box
        then meets the next step in the air).
        """
        h = check_step(self.dt if dt is None else dt) / self.substeps
        kinetic = self._kinetic_friction()
        start = self._snapshot()
        sticking: set = set()
        while True:
            self._advance(h, kinetic)
            turned = [pair for pair, (point, direction, _) in kinetic.items()
                      if self._slip(*pair, point) @ direction < 0.0]
            points = self._contact_points()
            summed = {pair: sum_points(p) for pair, p in points.items()}
            broke = {} if turned else self._kinetic_from({
                pair: (*summed[pair][:3], [q[:3] for q in p]) for pair, p in points.items()
                if pair not in kinetic and pair not in sticking})
            if not (turned or broke):
                break
            self._restore_physics(start)
            for pair in turned:
                del kinetic[pair]
                sticking.add(pair)
            kinetic.update(broke)
        self._wrench.clear()
        self._contacts = self._gather_contacts(kinetic, points, summed)

    def _advance(self, h: float, kinetic: dict) -> None:
        """``substeps`` MuJoCo steps of ``h`` (s) with the held wrenches and the
        kinetic friction forces; the sliding pairs frictionless in MuJoCo."""
        self._sliding = set(kinetic)
        self._set_contact_dimensions()
        self._data.xfrc_applied[:] = 0.0
        for body, (force, torque) in self._wrench.items():
            if body in self._dof:
                self._push(body, force, torque)
        for (a, b), (_, _, forces) in kinetic.items():
            for point, force_on_a in forces:
                for body, force in ((a, force_on_a), (b, -force_on_a)):
                    if body in self._dof:
                        self._push(body, force, np.cross(point - self.pose(body)[0], force))
        default = self._model.opt.timestep
        self._model.opt.timestep = h
        for _ in range(self.substeps):
            mujoco.mj_step(self._model, self._data)
        self._model.opt.timestep = default
        self._data.xfrc_applied[:] = 0.0

    def _push(self, body: int, force, torque) -> None:
        """Add a world-axes force and torque about the COM to the next step's."""
        row = self._body_id[body]
        self._data.xfrc_applied[row, :3] += force
        self._data.xfrc_applied[row, 3:] += torque

    def _point_velocity(self, body: int, point: np.ndarray) -> np.ndarray:
        """Velocity (m/s) of the body's material point at ``point``."""
        if body not in self._dof:
            return np.zeros(3)
        velocity, omega = self.velocity(body)
        i = self._dof[body]
        return point_velocity(self._data.qpos[i:i + 3], velocity, omega, point)

    def _slip(self, a: int, b: int, point: np.ndarray, normal: np.ndarray | None = None
              ) -> np.ndarray:
        """Velocity (m/s) of A relative to B at ``point``; tangential to ``normal``
        when given."""
        relative = self._point_velocity(a, point) - self._point_velocity(b, point)
        return relative if normal is None else tangential(relative, normal)

    def _kinetic_friction(self) -> dict:
        """:meth:`_kinetic_from` the last step's contacts, at the velocities of
        the step's start."""
        index = {s.name: k for k, s in enumerate(self._specs)}
        return self._kinetic_from({(index[c.body_a], index[c.body_b]): (
            c.point, c.normal, c.normal_force, self._points[(index[c.body_a], index[c.body_b])])
            for c in self._contacts})

    def _kinetic_from(self, pairs: dict) -> dict:
        """(centroid, slip direction there, [(point, force on A)]) by (A, B) of
        every pair of ``pairs`` — (A, B) → (centroid, normal, total normal
        force, [(point, normal, N_i)]) — that slips at the current velocities
        (tangential speed above ``slip_threshold`` at its centroid): at each of
        its contact points μd N_i against the slip of A on B there — point by
        point, so that the friction also resists the pair's turning."""
        out = {}
        for (a, b), (centroid, normal, total, points) in pairs.items():
            slip = self._slip(a, b, centroid, normal)
            speed = float(np.linalg.norm(slip))
            if total <= 0 or speed <= self.slip_threshold:
                continue
            mu_d = self._mu(a, b)[1]
            forces = []
            for point, point_normal, load in points:
                local = self._slip(a, b, point, point_normal)
                size = float(np.linalg.norm(local))
                if load > 0 and size > 0:
                    forces.append((point, -mu_d * load * local / size))
            out[(a, b)] = (centroid, slip / speed, forces)
        return out

    def _contact_points(self) -> dict:
        """MuJoCo's contacts now, by pair (A, B), A the body of lower handle:
        [(point, normal from B to A, normal force N, friction force on A)] —
        the force on A is minus MuJoCo's force on geom2 when A is geom1."""
        pairs: dict[tuple[int, int], list] = {}
        force6 = np.zeros(6)
        for i in range(self._data.ncon):
            con = self._data.contact[i]
            g1, g2 = self._geom_body[int(con.geom1)], self._geom_body[int(con.geom2)]
            mujoco.mj_contactForce(self._model, self._data, i, force6)
            frame = con.frame.reshape(3, 3)
            on_g2 = frame.T @ force6[:3]
            a, b = (g1, g2) if g1 < g2 else (g2, g1)
            on_a = -on_g2 if a == g1 else on_g2
            normal = -frame[0] if a == g1 else frame[0]
            pairs.setdefault((a, b), []).append((con.pos.copy(), normal, force6[0],
                                                 on_a - on_a.dot(normal) * normal))
        return pairs

    def _gather_contacts(self, kinetic: dict, pairs: dict, summed: dict) -> list[Contact]:
        """The contact points of the last substep (``pairs``,
        :meth:`_contact_points`, and ``summed``, each pair's
        :func:`rigid.types.sum_points`) per pair of bodies; a sliding pair's
        friction is the kinetic friction applied through the step
        (``kinetic``, :meth:`_kinetic_from`). Keeps each pair's points with
        their normal forces for the next step's kinetic friction."""
        self._points = {pair: [(p[0], p[1], p[2]) for p in points]
                        for pair, points in pairs.items()}
        applied = {pair: sum(f for _, f in forces) for pair, (_, _, forces) in kinetic.items()}
        contacts = []
        for (a, b), (centroid, normal, total, friction) in summed.items():
            slip = float(np.linalg.norm(self._slip(a, b, centroid, normal)))
            contacts.append(Contact(self._specs[a].name, self._specs[b].name, centroid, normal,
                                    total, friction + applied.get((a, b), 0.0), slip))
        return contacts

    def contacts(self) -> list[Contact]:
        """The contacts of the last step, one per touching pair."""
        return list(self._contacts)

    # ------------------------------------------------------------- snapshots
    def _snapshot(self) -> np.ndarray:
        """MuJoCo's integration state (time, qpos, qvel, warm start, applied forces)."""
        physics = np.zeros(mujoco.mj_stateSize(self._model, _STATE))
        mujoco.mj_getState(self._model, self._data, physics, _STATE)
        return physics

    def _restore_physics(self, physics: np.ndarray) -> None:
        mujoco.mj_setState(self._model, self._data, np.asarray(physics), _STATE)

    def state(self) -> dict:
        """A snapshot as plain data: MuJoCo's integration state (time, qpos, qvel,
        warm start), the fixed bodies' poses, the last contacts and their points
        (the next step's slip and kinetic friction come from them) and the held
        wrenches."""
        fixed = {k: self.pose(k) for k in range(len(self._specs)) if k not in self._dof}
        return {"mujoco": self._snapshot(), "fixed": fixed,
                "contacts": contacts_as_data(self._contacts), "points": dict(self._points),
                "wrench": dict(self._wrench)}

    def restore(self, state: dict) -> None:
        """Return to a snapshot of a backend with the same bodies."""
        self._restore_physics(state["mujoco"])
        for k, (position, orientation) in state["fixed"].items():
            self.set_pose(k, position, orientation)
        self._contacts = contacts_from_data(state["contacts"])
        self._points = dict(state["points"])
        self._wrench = dict(state["wrench"])
