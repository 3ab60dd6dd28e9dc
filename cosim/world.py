"""The bodies a scene defines, as the rigid world and the fluid see them: each
block's box (size, centre, rigid spec) and the channel's fixed slabs. Pure
functions of the scene (docs/explanation/cases.md)."""

from __future__ import annotations

import numpy as np

import rigid

from .schema import Scene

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


def channel_bodies(scene: Scene) -> list[rigid.BoxSpec]:
    """The fixed boxes of the rigid world: the floor, the end wall, the start
    wall where there is no inflow, and the side walls in 3D (slabs of SLAB m)."""
    ch = scene.channel
    width = ch.width if scene.dimension == 3 else 1.0
    y_mid = 0.5 * ch.width if scene.dimension == 3 else 0.0
    friction = dict(static_friction=ch.static_friction, dynamic_friction=ch.dynamic_friction,
                    fixed=True)
    span = ch.length + 2 * SLAB
    out = [rigid.BoxSpec(size=(span + 20.0, width + 2 * SLAB, SLAB),
                         center=(0.5 * ch.length, y_mid, -0.5 * SLAB), name="floor", **friction),
           rigid.BoxSpec(size=(SLAB, width, ch.height),
                         center=(ch.length + 0.5 * SLAB, y_mid, 0.5 * ch.height),
                         name="end_wall", **friction)]
    if scene.inflow is None:
        out.append(rigid.BoxSpec(size=(SLAB, width, ch.height),
                                 center=(-0.5 * SLAB, y_mid, 0.5 * ch.height),
                                 name="start_wall", **friction))
    if scene.dimension == 3:
        for name, y in (("wall_y0", -0.5 * SLAB), ("wall_y1", ch.width + 0.5 * SLAB)):
            out.append(rigid.BoxSpec(size=(span, SLAB, ch.height),
                                     center=(0.5 * ch.length, y, 0.5 * ch.height),
                                     name=name, **friction))
    return out


def face_index(rotation: np.ndarray, world_normal: np.ndarray) -> int:
    """The body-frame face (−x, +x, −y, +y, −z, +z → 0..5) whose outward normal is
    closest to ``world_normal``."""
    local = rotation.T @ world_normal
    axis = int(np.argmax(np.abs(local)))
    return 2 * axis + (1 if local[axis] > 0 else 0)
