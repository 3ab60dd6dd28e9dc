"""Small fluid scenes shared by the tests: still-water tanks, submerged boxes, inflow."""

from __future__ import annotations

import numpy as np

import fluid
from fluid import Kind


def still_tank(dimension, spacing, depth, width, **settings):
    """A tank of still water, ``width`` square (3D) or long (2D), ``depth`` deep.

    Returns (state, solver)."""
    s = fluid.Settings(spacing=spacing, dimension=dimension, **settings)
    hi = (width, width if dimension == 3 else 0.0, 0.0)
    walls, domain = fluid.tank((0, 0, 0), hi, 1.5 * depth, spacing, dimension, s.wall_layers,
                               s.max_radius)
    water = fluid.fill_box((0, 0, 0), (width, width, depth), spacing, dimension)
    return fluid.concatenate([water, walls]), fluid.Solver(s, domain)


def submerged_box(dimension, spacing, depth, width, center, size, **settings):
    """A tank with a fixed box fully under water. Returns (state, solver, frames)."""
    s = fluid.Settings(spacing=spacing, dimension=dimension, **settings)
    hi = (width, width if dimension == 3 else 0.0, 0.0)
    walls, domain = fluid.tank((0, 0, 0), hi, 1.5 * depth, spacing, dimension, s.wall_layers,
                               s.max_radius)
    water = fluid.fill_box((0, 0, 0), (width, width, depth), spacing, dimension)
    lo = np.asarray(center) - 0.5 * np.asarray(size)
    inside = np.all((water.position >= lo) & (water.position <= lo + size), axis=1)
    if dimension == 2:
        inside = ((water.position[:, [0, 2]] >= lo[[0, 2]])
                  & (water.position[:, [0, 2]] <= (lo + size)[[0, 2]])).all(axis=1)
    water.take(np.flatnonzero(~inside))
    box = fluid.solid_box(center, size, spacing, dimension, s.wall_layers, body_id=0)
    frames = fluid.BodyFrames.at_rest([center])
    return fluid.concatenate([water, walls, box]), fluid.Solver(s, domain), frames


def fluid_speeds(state):
    """Speeds (m/s) of the FLUID particles."""
    f = state.kind == Kind.FLUID
    return np.linalg.norm(state.velocity[f], axis=1)
