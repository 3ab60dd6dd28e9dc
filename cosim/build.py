"""Turn a scene into particles and a rigid world.

The scene and the method: docs/explanation/cases.md, docs/explanation/method.md.
The bodies' geometry is :mod:`cosim.world`'s.
"""

from __future__ import annotations

import fluid
import rigid

from .friction import friction_table
from .schema import Scene, SceneError
from .world import block_center, block_size, block_spec, channel_bodies

def _water(scene: Scene, boxes=None):
    """(water boxes, holes, x_min) for fluid.fill_boxes: the [[water]] boxes
    (or ``boxes``), the blocks, and the inflow plane (water starts there)."""
    water = [fluid.WaterBox(b.min, b.max, b.velocity)
             for b in (scene.water if boxes is None else boxes)]
    holes = []
    for block in scene.block:
        lo = block_center(scene, block) - 0.5 * block_size(scene, block)
        holes.append((lo, lo + block_size(scene, block)))
    x_min = scene.inflow.x if scene.inflow is not None else 0.0
    return water, holes, x_min


def water_count(scene: Scene, boxes=None) -> int:
    """How many FLUID particles the [[water]] boxes (or ``boxes``) give at the
    scene's spacing, without making them."""
    water, holes, x_min = _water(scene, boxes)
    return fluid.fill_boxes_count(water, scene.settings.lattice, holes, x_min)


def _tank_region(scene: Scene, inflow: fluid.Inflow | None):
    """(lo, hi, open_ends) of the channel's fluid region: from the inflow
    buffer's upstream end (or x = 0) to the end wall; no wall upstream of an
    inflow."""
    ch = scene.channel
    x_lo = 0.0 if inflow is None else inflow.x - inflow.buffer_length(scene.settings.lattice)
    width = ch.width if scene.dimension == 3 else 0.0
    return (x_lo, 0.0, 0.0), (ch.length, width, 0.0), (inflow is not None, False)


def particle_counts(scene: Scene) -> tuple[int, int]:
    """(all particles, FLUID particles) that :func:`fluid_system` makes at t = 0."""
    lattice = scene.settings.lattice
    inflow = make_inflow(scene)
    lo, hi, open_ends = _tank_region(scene, inflow)
    walls = (fluid.tank_count(lo, hi, scene.channel.height, lattice, open_ends)
             if scene.settings.walls == "particles" else 0)
    buffer = 0 if inflow is None else inflow.buffer_count(lattice)
    water = water_count(scene)
    bodies = sum(fluid.solid_box_count(block_size(scene, b), lattice)
                 for b in scene.block if not is_surface(scene, b))
    return water + buffer + walls + bodies, water


def is_surface(scene: Scene, block) -> bool:
    """Whether a block is a surface of the fluid, not particles: a fixed
    block with ``numerics.fixed_blocks = "surfaces"`` (a dynamic block is
    always particles)."""
    return scene.numerics.fixed_blocks == "surfaces" and block.motion == "fixed"


def make_inflow(scene: Scene) -> fluid.Inflow | None:
    """The scene's inflow plane, or None."""
    if scene.inflow is None:
        return None
    return fluid.Inflow(x=scene.inflow.x, depth=scene.inflow.depth,
                        velocity=scene.inflow.velocity, y_range=(0.0, scene.channel.width))


def fluid_system(scene: Scene):
    """(state, solver) of the scene's fluid, blocks and channel; on
    ``numerics.device = "cuda"`` the state lives on the GPU (the solver's
    ``host`` brings it back)."""
    settings = scene.settings
    lattice = settings.lattice
    inflow = make_inflow(scene)
    parts = [] if inflow is None else [fluid.initial_buffer(inflow, lattice)]
    lo, hi, open_ends = _tank_region(scene, inflow)
    if settings.walls == "particles":
        walls, domain = fluid.tank(lo, hi, scene.channel.height, lattice, open_ends)
        channel = [walls]
    else:  # the channel's faces are the solver's planes, not particles
        channel, domain = [], fluid.tank_domain(lo, hi, scene.channel.height, lattice, open_ends)
    water_boxes, holes, x_min = _water(scene)
    water = fluid.fill_boxes(water_boxes, lattice, holes, x_min)
    bodies = [fluid.solid_box(block_center(scene, b), block_size(scene, b), lattice, body_id=k)
              for k, b in enumerate(scene.block) if not is_surface(scene, b)]
    boxes = [(k, fluid.Box(tuple(block_center(scene, b)), tuple(block_size(scene, b))))
             for k, b in enumerate(scene.block) if is_surface(scene, b)]
    state = fluid.concatenate([p for p in [water, *parts, *channel, *bodies] if p.size])
    solver = fluid.make_solver(settings, domain, inflow=inflow, fixed_boxes=boxes)
    return solver.resident(state), solver


def rigid_world(scene: Scene):
    """(backend, handle per block name or None for fixed ones) for the dynamic
    blocks; the pairs of [[friction]] get their coefficients (rigid.SpecError
    where the backend cannot give them)."""
    backend = rigid.make_backend(scene.rigid.backend, gravity=scene.fluid.gravity,
                                 dt=scene.numerics.dt, substeps=scene.rigid.substeps)
    ids = {spec.name: backend.add_box(spec) for spec in channel_bodies(scene)}
    handles = {}
    for block in scene.block:
        ids[block.name] = handle = backend.add_box(block_spec(scene, block))
        handles[block.name] = handle if block.motion == "dynamic" else None
    try:
        backend.set_pair_friction([(ids[p.a], ids[p.b], p.static, p.dynamic)
                                   for p in friction_table(scene).values()
                                   if p.source != "default"])
    except rigid.SpecError as err:
        raise SceneError(f"[[friction]]: {err.problem} (rigid.backend = "
                         f"{scene.rigid.backend})") from None
    return backend, handles


#END
