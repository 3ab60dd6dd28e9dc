"""The coupling loop: fluid step → block wrenches → rigid step → poses.

The method: docs/explanation/method.md.

Each step of ``numerics.dt``: every dynamic block's particles are placed at its
pose with its rigid velocity; the fluid advances (Courant substeps inside); the
time-averaged pressure force and torque of each dynamic block, plus the uplift
on its faces in contact (default on), go to the rigid backend, which advances
``dt`` in its own substeps; the new poses are read back. The step runs the
plan's coupling stages (:attr:`cosim.plan.Plan.coupling`), so a stage that is
off is never looked at; observers (the blocks' margins first) then look at the
step's report. A scene with no dynamic block builds no rigid world and imports
no pybullet; a dry scene builds no fluid.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

import fluid
from fluid import Kind
from rigid.rotation import matrix as rotation_matrix

from .build import fluid_system, rigid_world
from .friction import friction_table
from .margins import block_margins, support_box, supporters, utilisation
from .plan import (DryFaceUplift, FluidAdvance, LightBodyWarning, Plan, RigidAdvance,
                   light_body_warnings, make_plan)
from .schema import Scene
from .scene import validate
from .uplift import block_reach, face_uplift
from .world import block_center, block_size, block_spec, face_index


#: unit-box corners in hexahedron (VTK) order
HEX_CORNERS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                        [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=np.float64)


@dataclass
class BlockRecord:
    """One step of one block: pose, velocity and the fluid wrench (world axes),
    and its margins (cosim.margins): ``tipping`` (4,) about the bottom edges
    x+, x−, y+, y−, ``lift_off``."""

    position: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    tipping: np.ndarray
    lift_off: float


@dataclass
class StepReport:
    """What one coupled step did."""

    time: float
    dt: float
    substeps: int
    iterations: int
    particles: int
    blocks: dict = field(default_factory=dict)
    #: the rigid world's contacts after the step (rigid.Contact), and each one's
    #: friction utilisation ``|F_t| / (μs N)``
    contacts: list = field(default_factory=list)
    utilisation: list = field(default_factory=list)
    #: wall seconds of this step: the fluid's stages (fluid.solver.STAGES,
    #: summed over the substeps), "coupling" and "rigid"
    seconds: dict = field(default_factory=dict)


class Simulation:
    """A scene built and ready to step. ``backend`` overrides ``rigid.backend``."""

    def __init__(self, scene: Scene, backend: str | None = None):
        if backend is not None:
            scene = replace(scene, rigid=replace(scene.rigid, backend=backend))
            validate(scene)  # the engine may not be installed: one line naming the key
        self.scene = scene
        self.plan: Plan = make_plan(scene)
        for line in light_body_warnings(scene):
            warnings.warn(line, LightBodyWarning, stacklevel=2)
        self.time = 0.0
        self.steps = 0
        self.blocks = list(scene.block)
        self.dynamic = [k for k, b in enumerate(self.blocks) if b.motion == "dynamic"]
        self.rigid = None
        self.handles = {}
        if self.plan.rigid:  # first: a friction the engine cannot give stops the run here
            self.rigid, self.handles = rigid_world(scene)
        self.state = self.solver = None
        if self.plan.fluid:
            self.state, self.solver = fluid_system(scene)
        n = len(self.blocks)
        centers = np.array([block_center(scene, b) for b in self.blocks]).reshape(n, 3)
        #: (B, 3) edge lengths (m); 1 m across in 2D
        self.sizes = np.array([block_size(scene, b) for b in self.blocks]).reshape(n, 3)
        self.masses = np.array([block_spec(scene, b).body_mass for b in self.blocks])
        self.friction = friction_table(scene)
        self._channel_box = _channel_box(scene, self.sizes)
        forces_on = {"dynamic": self.plan.has("body-forces"),
                     "fixed": self.plan.has("fixed-block-forces")}
        needs = np.array([forces_on[b.motion] for b in self.blocks], dtype=bool)
        self.frames = fluid.BodyFrames.at_rest(centers, needs)
        self.frames.dry_faces = np.zeros((n, 6), dtype=bool)
        self.orientation = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        self.coupling_seconds = 0.0
        self.last_force = np.zeros((n, 3))
        self.last_torque = np.zeros((n, 3))
        #: the uplift model's share of last_force (N or N/m, (B, 3))
        self.last_uplift = np.zeros((n, 3))
        #: what runs each coupling stage of the plan, by its type
        self._stages = {FluidAdvance: self._advance_fluid, DryFaceUplift: self._dry_face_uplift,
                        RigidAdvance: self._advance_rigid}
        #: what looks at each step's report once it is made (``observe(sim,
        #: report)``); the blocks' margins first, a user may add more
        self.observers: list = [BlockMargins()]

    # ------------------------------------------------------------- one step
    def step(self, dt: float | None = None, stop=None) -> StepReport:
        """One coupled step of ``dt`` (s; default ``numerics.dt``): the plan's
        coupling stages in order (:attr:`cosim.plan.Plan.coupling`), then the observers.

        ``stop`` (a callable) is asked between the fluid's Courant substeps; when
        it returns true the step ends after the current substep and the rigid
        world advances the same, shorter time (:attr:`cosim.simulation.StepReport.dt`).
        """
        step = _Step(self.scene.numerics.dt if dt is None else dt, stop)
        for stage in self.plan.coupling:
            self._stages[type(stage)](stage, step)
        self.coupling_seconds += step.seconds["coupling"] + step.seconds["rigid"]
        self.time += step.dt
        self.steps += 1
        contacts = self.rigid.contacts() if self.rigid is not None else []
        report = StepReport(self.time, step.dt, step.substeps, step.iterations,
                            0 if self.state is None else self.state.size,
                            self._block_records(), contacts, self.utilisation(contacts),
                            step.seconds)
        for observer in self.observers:
            observer.observe(self, report)
        return report

    def _advance_fluid(self, stage: FluidAdvance, step: "_Step") -> None:
        """The fluid's advance; the time it reached (a stop may cut it short)
        is the step's."""
        started = time.perf_counter()
        if stage.moving_bodies:
            self.solver.place_bodies(self.state, self.frames)
        step.seconds["coupling"] += time.perf_counter() - started
        info = self.solver.advance(self.state, step.dt, self.frames, stop=step.stop)
        step.dt = info.dt
        step.substeps = info.substeps
        step.iterations = sum(s.iterations for s in info.steps)
        for s in info.steps:
            for name, value in s.seconds.items():
                step.seconds[name] = step.seconds.get(name, 0.0) + value
        self.last_force, self.last_torque = info.force, info.torque

    def _dry_face_uplift(self, stage: DryFaceUplift, step: "_Step") -> None:
        started = time.perf_counter()
        self._add_uplift()
        step.seconds["coupling"] += time.perf_counter() - started

    def _advance_rigid(self, stage: RigidAdvance, step: "_Step") -> None:
        started = time.perf_counter()
        for k in self.dynamic:
            self.rigid.apply_wrench(self.handles[self.blocks[k].name], self.last_force[k],
                                    self.last_torque[k])
        self.rigid.step(step.dt)
        self._read_poses()
        step.seconds["rigid"] += time.perf_counter() - started

    def utilisation(self, contacts) -> list[float]:
        """``|F_t| / (μs N)`` of each contact, μs the pair's (cosim.friction)."""
        return [utilisation(c.normal_force, c.friction_force,
                            self.friction[frozenset((c.body_a, c.body_b))].static)
                for c in contacts]

    def _read_poses(self) -> None:
        """Block poses and velocities from the rigid world; dry faces from its contacts."""
        f = self.frames
        index = {}
        for k in self.dynamic:
            name = self.blocks[k].name
            index[name] = k
            pos, quat = self.rigid.pose(self.handles[name])
            vel, omega = self.rigid.velocity(self.handles[name])
            if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))):
                raise fluid.SimulationError(f"block '{name}' pose is not finite", self.steps + 1,
                                            self.time, -1, pos)
            lo, hi = self._channel_box
            if not np.all((pos >= lo[k]) & (pos <= hi[k])):
                raise fluid.SimulationError(
                    f"block '{name}' left the channel (a coupling blow-up: try a shorter "
                    f"numerics.dt)", self.steps + 1, self.time, -1, pos)
            f.center[k], f.rotation[k] = pos, rotation_matrix(quat)
            self.orientation[k] = quat
            f.velocity[k], f.angular_velocity[k] = vel, omega
        f.dry_faces[:] = False
        for c in self.rigid.contacts():
            for name, normal in ((c.body_a, -c.normal), (c.body_b, c.normal)):
                if name in index:
                    k = index[name]
                    f.dry_faces[k, face_index(f.rotation[k], normal)] = True

    def _add_uplift(self) -> None:
        """Dry faces feel the water pressure around their edges (cosim.uplift),
        read from the fluid within the block's reach only (on a GPU, only that
        fluid crosses to the host)."""
        f = self.frames
        self.last_uplift[:] = 0.0
        gravity = np.asarray(self.scene.fluid.gravity)
        spacing = self.scene.settings.spacing
        for k in self.dynamic:
            if not f.dry_faces[k].any():
                continue
            reach = block_reach(self.sizes[k], spacing)
            position, pressure = self.solver.fluid_in_box(self.state, f.center[k] - reach,
                                                          f.center[k] + reach)
            for face in np.flatnonzero(f.dry_faces[k]):
                force, torque = face_uplift(f.center[k], f.rotation[k], self.sizes[k], face,
                                            position, pressure, gravity,
                                            self.scene.fluid.density, spacing,
                                            self.scene.dimension)
                self.last_force[k] += force
                self.last_uplift[k] += force
                self.last_torque[k] += torque

    def fluid_state(self) -> fluid.ParticleState | None:
        """The fluid's particles as host arrays (brought back from the GPU on
        ``numerics.device = "cuda"``), or None without fluid."""
        return None if self.state is None else self.solver.host(self.state)

    # ---------------------------------------------------------- checkpoints
    def checkpoint(self) -> dict:
        """Everything the run needs to go on bit-identically (picklable)."""
        f = self.frames
        return {
            "scene": self.scene, "time": self.time, "steps": self.steps,
            "coupling_seconds": self.coupling_seconds,
            "fluid": None if self.state is None else self.fluid_state().copy(),
            "frames": (f.center.copy(), f.rotation.copy(), f.velocity.copy(),
                       f.angular_velocity.copy(), f.dry_faces.copy()),
            "orientation": self.orientation.copy(),
            "wrench": (self.last_force.copy(), self.last_torque.copy()),
            "rigid": None if self.rigid is None else self.rigid.state(),
        }

    def restore(self, snapshot: dict) -> None:
        """Continue from :meth:`checkpoint` of a simulation of the same scene."""
        if snapshot["scene"] != self.scene:
            raise ValueError("the checkpoint belongs to another scene")
        self.time, self.steps = snapshot["time"], snapshot["steps"]
        self.coupling_seconds = snapshot["coupling_seconds"]
        if snapshot["fluid"] is not None:
            self.state = self.solver.resident(snapshot["fluid"].copy())
        f = self.frames
        (f.center[:], f.rotation[:], f.velocity[:], f.angular_velocity[:],
         f.dry_faces[:]) = snapshot["frames"]
        self.orientation[:] = snapshot["orientation"]
        self.last_force[:], self.last_torque[:] = snapshot["wrench"]
        if self.rigid is not None:
            self.rigid.restore(snapshot["rigid"])

    def records(self, contacts=()) -> dict:
        """The current :class:`BlockRecord` of every block, by name, its margins
        from the fluid wrench and ``contacts`` (the rigid world's)."""
        records = self._block_records()
        BlockMargins.fill(self, records, contacts)
        return records

    def _block_records(self) -> dict:
        """:meth:`records` without the margins (NaN until an observer fills them)."""
        f = self.frames
        return {b.name: BlockRecord(f.center[k].copy(), self.orientation[k].copy(),
                                    f.velocity[k].copy(), f.angular_velocity[k].copy(),
                                    self.last_force[k].copy(), self.last_torque[k].copy(),
                                    np.full(4, np.nan), float("nan"))
                for k, b in enumerate(self.blocks)}

    def block_corners(self) -> np.ndarray:
        """(B, 8, 3) each block's box corners (m) at its pose, in hexahedron
        order (the bottom face counter-clockwise seen from above, then the top)."""
        f = self.frames
        return f.center[:, None, :] + np.einsum("bij,bkj->bki", f.rotation,
                                                HEX_CORNERS * 0.5 * self.sizes[:, None, :])

    def particles_inside_blocks(self) -> int:
        """FLUID particles deeper than half a spacing inside any block."""
        if self.state is None:
            return 0
        s = self.fluid_state()
        pos = s.position[s.kind == Kind.FLUID]
        count = 0
        margin = 0.5 * self.scene.settings.spacing
        axes = list(self.scene.settings.lattice.axes)
        for k in range(len(self.blocks)):
            half = 0.5 * self.sizes[k] - margin
            local = np.abs((pos - self.frames.center[k]) @ self.frames.rotation[k])
            count += int(np.all(local[:, axes] < half[axes], axis=1).sum())
        return count


@dataclass
class _Step:
    """What a coupling step carries from stage to stage: its length (s, cut
    short by a stop), the stop callable, and what it did."""

    dt: float
    stop: object = None
    substeps: int = 0
    iterations: int = 0
    seconds: dict = field(default_factory=lambda: {"coupling": 0.0, "rigid": 0.0})


class BlockMargins:
    """The observer that gives each block's record its tipping and lift-off
    margins (:mod:`cosim.margins`) from the step's fluid wrench and contacts."""

    def observe(self, sim: "Simulation", report: StepReport) -> None:
        """Fill the margins of ``report.blocks``."""
        self.fill(sim, report.blocks, report.contacts)

    @staticmethod
    def fill(sim: "Simulation", records: dict, contacts) -> None:
        """Set ``tipping`` and ``lift_off`` of each record in ``records`` (by
        block name) from ``contacts``."""
        f = sim.frames
        gravity = sim.scene.fluid.gravity
        index = {b.name: k for k, b in enumerate(sim.blocks)}
        for k, b in enumerate(sim.blocks):
            below = supporters(b.name, contacts)
            support = None
            if below and all(name in index for name in below):
                support = support_box(sim.sizes[k], f.rotation[k], f.center[k],
                                      [(f.center[index[n]], f.rotation[index[n]],
                                        sim.sizes[index[n]]) for n in below])
            m = block_margins(b.name, f.center[k], f.rotation[k], sim.sizes[k], sim.masses[k],
                              gravity, sim.last_force[k], sim.last_torque[k], contacts,
                              support)
            records[b.name].tipping, records[b.name].lift_off = m.tipping, m.lift_off


def _channel_box(scene: Scene, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (B, 3): where each block's centre may go — within its
    largest edge of the channel's walls and floor, below twice the wall height.
    No real bore throws a concrete block further, so beyond is a numerical
    blow-up."""
    ch = scene.channel
    reach = sizes.max(axis=1, initial=0.0)[:, None]
    lo = np.zeros_like(sizes) - reach
    hi = np.array([ch.length, ch.width, 2.0 * ch.height]) + reach
    if scene.dimension == 2:
        lo[:, 1], hi[:, 1] = -np.inf, np.inf
    return lo, hi
