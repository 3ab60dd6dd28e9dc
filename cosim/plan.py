"""The effect plan: a scene compiled into the stages it needs (simulate only what
the scene calls for). A stage that is off is not built, and its module is not
imported: a scene without dynamic blocks never imports pybullet."""

from __future__ import annotations

import math
from dataclasses import dataclass

import rigid

from .friction import friction_table
from .schema import Block, Scene

#: The largest coupling step ``numerics.dt`` (s) measured stable for a body
#: lighter than the water, by its density over the water's and by its rigid
#: substep count (docs/results/stability.md, Light bodies: a 0.6 × 0.3 m box dropped
#: into still water at l0 = 0.05 m). None: no step measured was stable. A body
#: between two rows takes the lighter row's limits (a heavier body is more
#: stable); one lighter than the last row has no stable step measured.
LIGHT_BODY_DT = ((0.3, {1: 0.004, 4: 0.008}),
                 (0.15, {1: 0.004, 4: 0.002}),
                 (0.1, {1: 0.002, 4: None}))


@dataclass(frozen=True)
class Stage:
    """One effect: ``on`` whether it is simulated, ``reason`` one line why (not)."""

    name: str
    on: bool
    reason: str


@dataclass(frozen=True)
class FluidAdvance:
    """The MPS advance over a coupling step (Courant substeps inside); the
    dynamic blocks' particles are placed at their poses first when
    ``moving_bodies``; the bodies' time-averaged pressure wrench comes back."""

    moving_bodies: bool


@dataclass(frozen=True)
class DryFaceUplift:
    """Faces of dynamic blocks in contact feel the surrounding water pressure
    (:mod:`cosim.uplift`), added to the fluid's wrench."""


@dataclass(frozen=True)
class RigidAdvance:
    """The dynamic blocks' wrenches applied, the rigid world (``backend``, in
    ``substeps``) advanced over the same time, their poses read back."""

    backend: str
    substeps: int


#: what one coupling step runs, in order (:attr:`Plan.coupling`)
CouplingStage = FluidAdvance | DryFaceUplift | RigidAdvance


@dataclass(frozen=True)
class Plan:
    """The stages of a scene, in the order they run: ``stages`` says what is
    simulated and why (``cosim plan``), ``coupling`` is what a coupling step
    runs (:class:`cosim.simulation.Simulation`), a stage that is off absent from it."""

    stages: tuple[Stage, ...]
    coupling: tuple[CouplingStage, ...] = ()

    def has(self, name: str) -> bool:
        """Whether the stage ``name`` is on; ValueError for a name the plan does
        not have (a typo must not switch a stage off)."""
        for s in self.stages:
            if s.name == name:
                return s.on
        raise ValueError(f"no stage '{name}' in the plan "
                         f"({', '.join(s.name for s in self.stages)})")

    @property
    def fluid(self) -> bool:
        """Whether the scene has a fluid (the ``fluid-2d`` or ``fluid-3d`` stage)."""
        return any(s.on for s in self.stages if s.name.startswith("fluid-"))

    @property
    def rigid(self) -> bool:
        """Whether the scene needs a rigid engine (its ``rigid-BACKEND`` stage)."""
        return any(s.on for s in self.stages if s.name.startswith("rigid-"))

    def text(self) -> str:
        """One line per stage: on/off, name, reason."""
        width = max(len(s.name) for s in self.stages)
        return "\n".join(f"[{'x' if s.on else ' '}] {s.name:<{width}}  {s.reason}"
                         for s in self.stages)


def _dynamic_pairs(scene: Scene, table: list) -> list[tuple[str, float, float]]:
    """(label "A–B", μs, μd) of the surface pairs (of ``table``) a dynamic block can touch."""
    dynamic = {b.name for b in scene.dynamic_blocks}
    return [(f"{p.a}–{p.b}", p.static, p.dynamic) for p in table
            if p.a in dynamic or p.b in dynamic]


def _pair_friction_stage(scene: Scene, table: list) -> Stage:
    """What each [[friction]] entry sets, on how many pairs of ``table``."""
    if not scene.friction:
        return Stage("pair-friction", False, "no [[friction]]: every pair takes the geometric "
                                             "mean √(μA μB)")
    parts = []
    for k, f in enumerate(scene.friction):
        count = sum(p.source == f"friction[{k}]" for p in table)
        parts.append(f"{'–'.join(f.pair)} μs {f.static:g} / μd {f.dynamic:g} on {count} pair(s)")
    return Stage("pair-friction", bool(scene.dynamic_blocks), "; ".join(parts))


class LightBodyWarning(UserWarning):
    """A scene's coupling step is past what was measured stable for a light block."""


def light_body_limit(ratio: float, substeps: int) -> float | None:
    """The largest stable ``numerics.dt`` (s) measured for a block of density
    ``ratio`` × the water's with ``substeps`` rigid substeps (LIGHT_BODY_DT; the
    row of the largest substep count not above ``substeps``); ``math.inf`` for
    a block at least as dense as the water, None where none was measured stable."""
    if ratio >= 1.0:
        return math.inf
    for lightest, limits in LIGHT_BODY_DT:
        if ratio >= lightest:
            return limits[max(n for n in limits if n <= substeps)]
    return None


def light_body_warnings(scene: Scene) -> list[str]:
    """One line per dynamic block of a wet scene whose density and rigid
    substeps have no stable coupling step measured as long as ``numerics.dt``:
    such a block may throw itself out of the water, with or without an error."""
    if not scene.water and scene.inflow is None:
        return []
    lines = []
    for block in scene.dynamic_blocks:
        ratio = block.density / scene.fluid.density
        limit = light_body_limit(ratio, scene.rigid.substeps)
        if limit is None or scene.numerics.dt > limit:
            lines.append(_light_body_line(scene, block, ratio, limit))
    return lines


def _light_body_line(scene: Scene, block: Block, ratio: float, limit: float | None) -> str:
    measured = (f"the longest step measured stable for it is {limit:g} s" if limit is not None
                else "no step measured was stable for it")
    return (f"block '{block.name}' ({block.density:g} kg/m³, {ratio:.2f} of the water's) "
            f"at numerics.dt = {scene.numerics.dt:g} s with {scene.rigid.substeps} rigid "
            f"substep(s): {measured} (docs/results/stability.md, Light bodies); the coupling may "
            "throw it out of the water")


def make_plan(scene: Scene) -> Plan:
    """Compile a (validated) scene into its stages."""
    wet = bool(scene.water) or scene.inflow is not None
    dim = scene.dimension
    dynamic = [b.name for b in scene.dynamic_blocks]
    fixed = [b.name for b in scene.block if b.motion == "fixed"]
    stages = [
        Stage(f"fluid-{dim}d", wet, f"MPS in {dim}D with {len(scene.water)} water box(es)"
              if wet else "no [[water]] and no [inflow]: a dry scene, no fluid solver"),
        Stage("viscosity", wet and scene.fluid.viscosity > 0,
              f"μ = {scene.fluid.viscosity} Pa·s" if scene.fluid.viscosity > 0
              else "viscosity is 0: no viscous term"),
        Stage("dormancy", wet and scene.settings.dormancy,
              (f"still water farther than {scene.settings.dormancy_margin * scene.settings.spacing:g}"
               f" m from fluid faster than {scene.settings.dormancy_speed:g} m/s or the inflow "
               f"sleeps from t = {scene.settings.dormancy_after:g} s until that comes near")
              if scene.settings.dormancy else "numerics.dormancy = false: all water is simulated"),
        Stage("wall-surfaces", wet and scene.settings.walls == "surfaces",
              "numerics.walls = \"surfaces\": the channel's faces are planes without "
              "particles (experimental)" if scene.settings.walls == "surfaces"
              else "the channel's walls are layers of wall particles"),
        Stage("inflow", scene.inflow is not None,
              (f"x = {scene.inflow.x} m keeps receiving {scene.inflow.depth} m at "
               f"{scene.inflow.velocity} m/s") if scene.inflow else "no [inflow] table"),
        Stage("fixed-blocks", bool(fixed),
              (f"{', '.join(fixed)}: " + ("box surfaces, no particles (experimental)"
                                          if scene.numerics.fixed_blocks == "surfaces"
                                          else "boundary particles only")
               + ", no rigid dynamics") if fixed else "no fixed block"),
        Stage("fixed-block-forces", wet and bool(fixed) and scene.numerics.fixed_block_forces,
              ("numerics.fixed_block_forces: the load on the fixed blocks is recorded"
               + (" (face pressures from the fluid beside them)"
                  if scene.numerics.fixed_blocks == "surfaces" else ""))
              if scene.numerics.fixed_block_forces and fixed
              else "fixed blocks need no force (numerics.fixed_block_forces = false)"),
        Stage("body-forces", wet and bool(dynamic),
              f"pressure force and torque on {', '.join(dynamic)}" if dynamic and wet
              else ("no dynamic block" if not dynamic else "no fluid to push the blocks")),
        Stage("uplift", wet and bool(dynamic) and scene.numerics.uplift,
              ("faces in contact feel the surrounding water pressure"
               if wet and dynamic else "no dynamic block in water")
              if scene.numerics.uplift else "numerics.uplift = false: faces in contact feel "
                                            "no water"),
        Stage(f"rigid-{scene.rigid.backend}", bool(dynamic),
              (f"{len(dynamic)} dynamic block(s), {scene.rigid.substeps} substep(s)")
              if dynamic else "no dynamic block: no rigid engine"),
    ]
    table = list(friction_table(scene).values())
    stages.append(_pair_friction_stage(scene, table))
    stages.append(_kinetic_friction_stage(scene, table))
    on = {s.name for s in stages if s.on}
    coupling = []
    if f"fluid-{dim}d" in on:
        coupling.append(FluidAdvance(moving_bodies=bool(dynamic)))
    if "uplift" in on:
        coupling.append(DryFaceUplift())
    if f"rigid-{scene.rigid.backend}" in on:
        coupling.append(RigidAdvance(scene.rigid.backend, scene.rigid.substeps))
    return Plan(tuple(stages), tuple(coupling))


def _kinetic_friction_stage(scene: Scene, table: list) -> Stage:
    """Whether the backend adds kinetic friction of its own, in its own words
    (:class:`rigid.Engine`'s ``kinetic_friction``; docs/explanation/rigid.md)."""
    if not scene.dynamic_blocks:
        return Stage("kinetic-friction", False, "no dynamic block")
    on, reason = rigid.engine(scene.rigid.backend).kinetic_friction(_dynamic_pairs(scene, table))
    return Stage("kinetic-friction", on, reason)
