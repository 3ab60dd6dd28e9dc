"""Turn a scene into particles and a rigid world (docs/cases.md, docs/method.md)."""

from __future__ import annotations

import math

import numpy as np

import fluid
import rigid
from fluid import Kind

from .scene import Scene

#: thickness (m) of the rigid floor and walls
SLAB = 0.2


def _plane_size(scene: Scene, v):
    """A (3,) vector with y set for the dimension (2D scenes are 1 m wide)."""
    out = np.array(v, dtype=np.float64)
    if scene.dimension == 2:
        out[1] = 1.0
    return out


def block_size(scene: Scene, block) -> np.ndarray:
    """Edge lengths (m) of a block; 1 m across in 2D (forces are per metre)."""
    return _plane_size(scene, block.size)


def block_center(scene: Scene, block) -> np.ndarray:
    """Centre (m) of a block; y = 0 in 2D."""
    c = np.array(block.center, dtype=np.float64)
    if scene.dimension == 2:
        c[1] = 0.0
    return c


def block_spec(scene: Scene, block) -> rigid.BoxSpec:
    """The rigid box of a block (raises rigid.SpecError naming a bad field)."""
    return rigid.BoxSpec(size=tuple(block_size(scene, block)),
                         center=tuple(block_center(scene, block)), density=block.density,
                         fixed=block.motion == "fixed", name=block.name,
                         static_friction=block.static_friction,
                         dynamic_friction=block.dynamic_friction)


def water_particles(scene: Scene, spacing: float, x_min: float) -> fluid.ParticleState:
    """The union of the [[water]] boxes on the lattice, later boxes setting the
    velocity, less cells inside blocks or upstream of ``x_min``."""
    dim = scene.dimension
    cells: dict[tuple[int, int, int], np.ndarray] = {}
    for box in scene.water:
        pts = fluid.lattice_points(box.min, box.max, spacing, dim)
        keys = np.floor(pts / spacing).astype(np.int64)
        velocity = np.array(box.velocity, dtype=np.float64)
        if dim == 2:
            velocity[1] = 0.0
        for key in map(tuple, keys):
            cells[key] = velocity
    if not cells:
        return fluid.make_state(np.zeros((0, 3)), np.zeros(0, dtype=np.int8))
    keys = np.array(list(cells.keys()))
    pos = (keys + 0.5) * spacing
    if dim == 2:
        pos[:, 1] = 0.0
    vel = np.array(list(cells.values()))
    keep = pos[:, 0] >= x_min
    for block in scene.block:
        lo = block_center(scene, block) - 0.5 * block_size(scene, block)
        hi = lo + block_size(scene, block)
        axes = [0, 2] if dim == 2 else [0, 1, 2]
        keep &= ~np.all((pos[:, axes] > lo[axes]) & (pos[:, axes] < hi[axes]), axis=1)
    return fluid.make_state(pos[keep], np.full(int(keep.sum()), Kind.FLUID),
                            velocity=vel[keep])


def _water_ranges(scene: Scene, box, spacing: float) -> list[tuple[int, int]]:
    return fluid.lattice_indices(box.min, box.max, spacing, scene.dimension)


def _block_ranges(scene: Scene, block, spacing: float) -> list[tuple[int, int]]:
    """Index ranges of the cells whose centres lie strictly inside a block."""
    lo = block_center(scene, block) - 0.5 * block_size(scene, block)
    hi = lo + block_size(scene, block)
    out = []
    for axis in range(3):
        if axis == 1 and scene.dimension == 2:
            out.append((0, 0))
        else:
            out.append((math.floor(lo[axis] / spacing - 0.5) + 1,
                        math.ceil(hi[axis] / spacing - 0.5) - 1))
    return out


def water_count(scene: Scene, spacing: float, x_min: float, boxes=None) -> int:
    """How many particles :func:`water_particles` makes from ``boxes`` (default
    all [[water]] boxes), without making them: the cells of their union, less
    those in blocks or upstream of ``x_min``, counted on the breakpoints of
    all the boxes (exact, and cheap at any spacing)."""
    add = [_water_ranges(scene, b, spacing) for b in (scene.water if boxes is None else boxes)]
    add = [r for r in add if all(last >= first for first, last in r)]
    if not add:
        return 0
    first_x = math.ceil(x_min / spacing - 0.5 - 1e-9)
    remove = [_block_ranges(scene, b, spacing) for b in scene.block]
    big = 2 ** 62
    remove.append([(-big, first_x - 1), (-big, big), (-big, big)])
    cuts = [sorted({v for r in add + remove for v in (r[a][0], r[a][1] + 1)}) for a in range(3)]
    lows = np.meshgrid(*[np.array(c[:-1], dtype=np.int64) for c in cuts], indexing="ij")
    sizes = np.meshgrid(*[np.diff(np.array(c, dtype=np.int64)) for c in cuts], indexing="ij")

    def inside(ranges):
        return np.logical_and.reduce([(lows[a] >= ranges[a][0]) & (lows[a] <= ranges[a][1])
                                      for a in range(3)])

    wet = np.logical_or.reduce([inside(r) for r in add])
    for r in remove:
        wet &= ~inside(r)
    return int((sizes[0] * sizes[1] * sizes[2])[wet].sum())


def particle_counts(scene: Scene, settings: fluid.Settings) -> tuple[int, int]:
    """(all particles, FLUID particles) that :func:`fluid_system` makes at t = 0."""
    ch = scene.channel
    dim = scene.dimension
    l0 = settings.spacing
    x_lo, extra = 0.0, 0
    inflow = make_inflow(scene)
    if inflow is not None:
        extra = inflow.buffer_count(l0, dim, settings.max_radius)
        x_lo = scene.inflow.x - inflow.buffer_length(l0, settings.max_radius)
    width = ch.width if dim == 3 else 0.0
    walls = fluid.tank_count((x_lo, 0.0, 0.0), (ch.length, width, 0.0), ch.height, l0, dim,
                             settings.wall_layers, settings.max_radius,
                             open_ends=(inflow is not None, False))
    water = water_count(scene, l0, scene.inflow.x if inflow else 0.0)
    bodies = sum(fluid.solid_box_count(block_size(scene, b), l0, dim) for b in scene.block)
    return water + extra + walls + bodies, water


def make_inflow(scene: Scene) -> fluid.Inflow | None:
    """The scene's inflow plane, or None."""
    if scene.inflow is None:
        return None
    return fluid.Inflow(x=scene.inflow.x, depth=scene.inflow.depth,
                        velocity=scene.inflow.velocity, y_range=(0.0, scene.channel.width))


def fluid_system(scene: Scene):
    """(state, solver) of the scene's fluid, blocks and channel."""
    settings = scene.settings
    ch = scene.channel
    dim = scene.dimension
    l0 = settings.spacing
    inflow = make_inflow(scene)
    parts = []
    x_lo = 0.0
    if inflow is not None:
        buffer, newest = fluid.initial_buffer(inflow, l0, dim, settings.max_radius)
        x_lo = scene.inflow.x - inflow.buffer_length(l0, settings.max_radius)
        parts.append(buffer)
    width = ch.width if dim == 3 else 0.0
    walls, domain = fluid.tank((x_lo, 0.0, 0.0), (ch.length, width, 0.0), ch.height, l0, dim,
                               settings.wall_layers, settings.max_radius,
                               open_ends=(inflow is not None, False))
    water = water_particles(scene, l0, scene.inflow.x if inflow else 0.0)
    bodies = [fluid.solid_box(block_center(scene, b), block_size(scene, b), l0, dim,
                              settings.wall_layers, body_id=k)
              for k, b in enumerate(scene.block)]
    state = fluid.concatenate([p for p in [water, *parts, walls, *bodies] if p.size])
    if inflow is not None:
        state.inflow_last_x = newest
    return state, fluid.Solver(settings, domain, inflow=inflow)


def rigid_world(scene: Scene):
    """(backend, handle per block name or None for fixed ones) for the dynamic blocks."""
    backend = rigid.make_backend(scene.rigid.backend, gravity=scene.fluid.gravity,
                                 dt=scene.numerics.dt, substeps=scene.rigid.substeps)
    ch = scene.channel
    width = ch.width if scene.dimension == 3 else 1.0
    y_mid = 0.5 * ch.width if scene.dimension == 3 else 0.0
    friction = dict(static_friction=ch.static_friction, dynamic_friction=ch.dynamic_friction,
                    fixed=True)
    span = ch.length + 2 * SLAB
    backend.add_box(rigid.BoxSpec(size=(span + 20.0, width + 2 * SLAB, SLAB),
                                  center=(0.5 * ch.length, y_mid, -0.5 * SLAB), name="floor",
                                  **friction))
    backend.add_box(rigid.BoxSpec(size=(SLAB, width, ch.height),
                                  center=(ch.length + 0.5 * SLAB, y_mid, 0.5 * ch.height),
                                  name="end_wall", **friction))
    if scene.inflow is None:
        backend.add_box(rigid.BoxSpec(size=(SLAB, width, ch.height),
                                      center=(-0.5 * SLAB, y_mid, 0.5 * ch.height),
                                      name="start_wall", **friction))
    if scene.dimension == 3:
        for name, y in (("wall_y0", -0.5 * SLAB), ("wall_y1", ch.width + 0.5 * SLAB)):
            backend.add_box(rigid.BoxSpec(size=(span, SLAB, ch.height),
                                          center=(0.5 * ch.length, y, 0.5 * ch.height),
                                          name=name, **friction))
    handles = {}
    for block in scene.block:
        handle = backend.add_box(block_spec(scene, block))
        handles[block.name] = handle if block.motion == "dynamic" else None
    return backend, handles


def face_index(rotation: np.ndarray, world_normal: np.ndarray) -> int:
    """The body-frame face (−x, +x, −y, +y, −z, +z → 0..5) whose outward normal is
    closest to ``world_normal``."""
    local = rotation.T @ world_normal
    axis = int(np.argmax(np.abs(local)))
    return 2 * axis + (1 if local[axis] > 0 else 0)
