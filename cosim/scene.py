"""Scenes as users load them: read, overridden and validated as a whole
before any particle is made; every problem raises :class:`cosim.SceneError`
naming the key (``block[1].center``, ``numerics.spacing`` …). ``load_scene``
reads TOML; a ``Scene`` (:mod:`cosim.schema`) can be built and changed from
Python alone (``dataclasses.replace``, then :func:`cosim.scene.validate`, or
:func:`cosim.override`).
"""

from __future__ import annotations

import math

import fluid
import rigid

from .build import water_count
from .friction import KINDS, channel_body_names, friction_table
from .schema import (Block, Scene, SceneError, assign, changed_keys, parse_scene, read_scene_file,
                     scene_hash, to_dict, to_toml)
from .world import block_spec

__all__ = ["Scene", "SceneError", "changed_keys", "load_scene", "override", "scene_from_dict",
           "scene_hash", "to_dict", "to_toml", "validate"]


def scene_from_dict(data: dict, source: str = "") -> Scene:
    """Build and validate a Scene from parsed TOML."""
    scene = parse_scene(data, source)
    validate(scene)
    return scene


def load_scene(path) -> Scene:
    """Read and validate a scene file (TOML)."""
    data, text = read_scene_file(path)
    return scene_from_dict(data, source=text)


def override(scene: Scene, assignments: list[str]) -> Scene:
    """Apply ``table.key=value`` overrides (TOML values; ``block.NAME.key`` for a
    block, ``water.K.key`` for a water box, ``*`` for all of them) and validate
    the result."""
    return scene_from_dict(assign(to_dict(scene), assignments), source=scene.source)


#: the most steps of numerics.dt a run may take (at a millisecond a step, 11 days)
MAX_STEPS = 10 ** 9
#: the longest channel edge (m) and the most particles a scene may ask for
#: before counting them (counts beyond overflow 64-bit integers long before)
MAX_EXTENT = 1.0e5
MAX_PARTICLES = 10 ** 12
#: the most rigid substeps a coupling step may take
MAX_SUBSTEPS = 10 ** 4
#: the most Courant substeps a speed may ask of one coupling step
MAX_COURANT_SUBSTEPS = 10 ** 6
#: the densest fluid or block a scene may have (kg/m³; osmium is 2.3e4)
MAX_DENSITY = 1.0e5
#: what a fixed block may be made of (``numerics.fixed_blocks``)
FIXED_BLOCKS = ("particles", "surfaces")


def _positive(value, key):
    if not value > 0:
        raise SceneError(f"{key}: must be > 0 (got {value!r})")


def block_bounds(block: Block):
    """(lo, hi) corners of a block (m)."""
    lo = [c - s / 2 for c, s in zip(block.center, block.size)]
    hi = [c + s / 2 for c, s in zip(block.center, block.size)]
    return lo, hi


def _check_fixed_blocks(model: str, walls: str) -> None:
    """``numerics.fixed_blocks`` is a known model, and surfaces only beside
    surface walls (the box is a region of that model)."""
    if model not in FIXED_BLOCKS:
        raise SceneError(f"numerics.fixed_blocks: must be one of {FIXED_BLOCKS} (got {model!r})")
    if model == "surfaces" and walls != "surfaces":
        raise SceneError('numerics.fixed_blocks: "surfaces" needs numerics.walls = "surfaces" '
                         f'(got walls = "{walls}")')


def _check_device(settings: fluid.Settings) -> None:
    """``numerics.device = "cuda"``: numba-cuda installed and a GPU (or the
    simulator) there."""
    if settings.device != "cuda":
        return
    try:
        from fluid.gpu import check_device
        check_device()
    except (ImportError, ValueError) as err:
        raise SceneError(f"numerics.device: {err}") from None


def validate(scene: Scene) -> None:
    """Raise SceneError naming the first problem of the scene."""
    if scene.info.dimension not in (2, 3):
        raise SceneError(f"scene.dimension: must be 2 or 3 (got {scene.info.dimension})")
    _positive(scene.info.end_time, "scene.end_time")
    _positive(scene.numerics.dt, "numerics.dt")
    if scene.numerics.dt > scene.info.end_time:
        raise SceneError(f"numerics.dt: {scene.numerics.dt} s is longer than scene.end_time "
                         f"{scene.info.end_time} s")
    _check_step_count(scene)
    try:
        settings = scene.settings
    except fluid.SettingError as err:
        table = "fluid" if err.name in ("density", "viscosity", "gravity") else "numerics"
        raise SceneError(f"{table}.{err.name}: {err.problem}") from None
    _check_fixed_blocks(scene.numerics.fixed_blocks, settings.walls)
    _check_device(settings)
    ch = scene.channel
    for name in ("length", "width", "height"):
        _positive(getattr(ch, name), f"channel.{name}")
        if getattr(ch, name) > MAX_EXTENT:
            raise SceneError(f"channel.{name}: {getattr(ch, name):g} m is longer than the "
                             f"{MAX_EXTENT:g} m a scene may be")
    _check_particle_bound(scene, settings)
    _check_speeds(scene, settings)
    try:
        rigid.check_friction(ch.static_friction, ch.dynamic_friction)
    except rigid.SpecError as err:
        raise SceneError(f"channel.{err.field}: {err.problem}") from None
    size = (ch.length, ch.width, ch.height)
    axes = settings.lattice.axes
    eps = 1e-9
    for k, w in enumerate(scene.water):
        for a in axes:
            if w.max[a] <= w.min[a]:
                raise SceneError(f"water[{k}].max: must exceed water[{k}].min on every axis")
            if w.min[a] < -eps or w.max[a] > size[a] + eps:
                raise SceneError(f"water[{k}]: outside the channel [0, {size[a]}] on axis "
                                 f"{'xyz'[a]}")
            if w.max[a] - w.min[a] < settings.spacing - eps:
                raise SceneError(f"water[{k}]: {w.max[a] - w.min[a]:g} m thick on axis "
                                 f"{'xyz'[a]}, thinner than numerics.spacing "
                                 f"{settings.spacing} m (no particle layer fits)")
    if scene.inflow is not None:
        _positive(scene.inflow.depth, "inflow.depth")
        _positive(scene.inflow.velocity, "inflow.velocity")
        if not 0.0 <= scene.inflow.x < ch.length:
            raise SceneError(f"inflow.x: {scene.inflow.x} m is outside the channel "
                             f"[0, {ch.length}) m")
        if scene.inflow.depth > ch.height:
            raise SceneError(f"inflow.depth: {scene.inflow.depth} m is deeper than the channel "
                             f"walls ({ch.height} m)")
    names = set()
    for k, b in enumerate(scene.block):
        key = f"block[{k}]"
        if b.name in names:
            raise SceneError(f"{key}.name: '{b.name}' used twice")
        if not 0 < len(b.name.encode()) <= 64:
            raise SceneError(f"{key}.name: must be 1 to 64 bytes long (got {b.name!r})")
        names.add(b.name)
        try:
            block_spec(scene, b)
        except rigid.SpecError as err:
            raise SceneError(f"{key}.{err.field}: {err.problem}") from None
        for a in axes:
            if b.size[a] < 3 * settings.spacing - eps:
                raise SceneError(f"{key}.size: {b.size[a]} m is fewer than 3 particles across "
                                 f"at spacing {settings.spacing} m")
        if b.motion not in ("dynamic", "fixed"):
            raise SceneError(f"{key}.motion: must be 'dynamic' or 'fixed' (got {b.motion!r})")
        lo, hi = block_bounds(b)
        for a in axes:
            if lo[a] < -eps or hi[a] > size[a] + eps:
                raise SceneError(f"{key}.center: the block leaves the channel on axis "
                                 f"{'xyz'[a]}")
        for j, other in enumerate(scene.block[:k]):
            olo, ohi = block_bounds(other)
            if all(min(hi[a], ohi[a]) - max(lo[a], olo[a]) > eps for a in axes):
                raise SceneError(f"{key}: overlaps block[{j}] ('{other.name}')")
    _check_water_particles(scene, settings.spacing)
    _check_friction(scene)
    if scene.rigid.backend not in rigid.backends():
        raise SceneError(f"rigid.backend: must be one of {', '.join(rigid.backends())} "
                         f"(got {scene.rigid.backend!r})")
    if scene.dynamic_blocks and rigid.unavailable(scene.rigid.backend):
        raise SceneError(f"rigid.backend: {rigid.unavailable(scene.rigid.backend)}")
    if not 1 <= scene.rigid.substeps <= MAX_SUBSTEPS:
        raise SceneError(f"rigid.substeps: must be 1 to {MAX_SUBSTEPS} "
                         f"(got {scene.rigid.substeps})")
    _positive(scene.output.every, "output.every")
    _positive(scene.output.checkpoint_every, "output.checkpoint_every")
    _check_something_to_simulate(scene)


def _check_step_count(scene: Scene) -> None:
    """The run's steps must be countable: end_time / dt at most MAX_STEPS."""
    end, dt = scene.info.end_time, scene.numerics.dt
    if end / dt > MAX_STEPS:
        key = "scene.end_time" if dt >= 1e-6 else "numerics.dt"
        raise SceneError(f"{key}: scene.end_time = {end:g} s at numerics.dt = {dt:g} s takes "
                         f"more than the {MAX_STEPS:.0e} steps a run may")


def _check_particle_bound(scene: Scene, settings) -> None:
    """The channel at the spacing must not hold more than MAX_PARTICLES lattice
    cells (checked before anything is counted exactly)."""
    ch = scene.channel
    extent = [ch.length, ch.width, ch.height][:: 1 if scene.dimension == 3 else 2]
    cells = 1.0
    for size in extent:
        cells *= size / settings.spacing + 1.0
    if cells > MAX_PARTICLES:
        raise SceneError(f"numerics.spacing: {settings.spacing:g} m fills the channel with more "
                         f"than the {MAX_PARTICLES:.0e} particles a scene may have")


def _check_speeds(scene: Scene, settings) -> None:
    """Every speed the run starts with (water, inflow) and gravity's over a step
    must fit in MAX_COURANT_SUBSTEPS substeps of numerics.dt, and every density
    below MAX_DENSITY."""
    limit = MAX_COURANT_SUBSTEPS * settings.courant * settings.spacing / scene.numerics.dt
    speeds = [(f"water[{k}].velocity", math.hypot(*w.velocity)) for k, w in enumerate(scene.water)]
    if scene.inflow is not None:
        speeds.append(("inflow.velocity", scene.inflow.velocity))
    speeds.append(("fluid.gravity", math.hypot(*scene.fluid.gravity) * scene.numerics.dt))
    for key, speed in speeds:
        if speed > limit:
            raise SceneError(f"{key}: {speed:g} m/s needs more than {MAX_COURANT_SUBSTEPS:.0e} "
                             "Courant substeps of each numerics.dt")
    densities = [("fluid.density", scene.fluid.density)]
    densities += [(f"block[{k}].density", b.density) for k, b in enumerate(scene.block)]
    for key, density in densities:
        if density > MAX_DENSITY:
            raise SceneError(f"{key}: {density:g} kg/m³ is denser than the {MAX_DENSITY:g} "
                             "kg/m³ a scene may have")


def _check_something_to_simulate(scene: Scene) -> None:
    """A scene with no fluid and no dynamic block would run to its end doing nothing."""
    if not scene.water and scene.inflow is None and not scene.dynamic_blocks:
        fixed = " (its blocks are all fixed)" if scene.block else ""
        raise SceneError(f"scene: nothing to simulate: no [[water]], no [inflow] and no "
                         f"dynamic [[block]]{fixed}")


def _check_friction(scene: Scene) -> None:
    """Block names that are not the rigid world's own, and [[friction]] pairs
    that name what exists, touch, and hold valid coefficients."""
    reserved = set(KINDS) | set(channel_body_names(scene))
    for k, b in enumerate(scene.block):
        if b.name in reserved:
            raise SceneError(f"block[{k}].name: '{b.name}' is the name of a surface kind or of "
                             f"a channel body ({', '.join(sorted(reserved))})")
    names = {b.name for b in scene.block}
    seen = {}
    for k, f in enumerate(scene.friction):
        key = f"friction[{k}]"
        for side in f.pair:
            if side not in KINDS and side not in names:
                raise SceneError(f"{key}.pair: '{side}' is neither a kind ({', '.join(KINDS)}) "
                                 f"nor a block name")
        if f.pair[0] == f.pair[1] and f.pair[0] in names:
            raise SceneError(f"{key}.pair: pairs block '{f.pair[0]}' with itself")
        if all(side in ("floor", "wall") for side in f.pair):
            raise SceneError(f"{key}.pair: {f.pair[0]} and {f.pair[1]} are fixed and never "
                             f"touch")
        try:
            rigid.check_friction(f.static, f.dynamic)
        except rigid.SpecError as err:
            field = {"static_friction": "static", "dynamic_friction": "dynamic"}[err.field]
            raise SceneError(f"{key}.{field}: {err.problem.replace('static_friction', 'static')}") \
                from None
        pair = frozenset(f.pair)
        if pair in seen:
            raise SceneError(f"{key}.pair: the same pair as friction[{seen[pair]}]")
        seen[pair] = k
    friction_table(scene)


def _check_water_particles(scene: Scene, spacing: float) -> None:
    """Every [[water]] box must give particles once blocks (and the water upstream
    of an inflow plane) are taken out."""
    for k, w in enumerate(scene.water):
        if water_count(scene, boxes=[w]) == 0:
            raise SceneError(f"water[{k}]: yields no fluid particle at spacing {spacing} m "
                             "(inside blocks, or upstream of inflow.x)")
