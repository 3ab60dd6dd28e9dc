"""Small coupled validation scenes, shared by the tests and the stability
benchmark (2D unless named 3D; l0 = 0.05 m unless given).

- :func:`tank_with_block`: a block in still water (Archimedes, floating, resting);
- :func:`bore_on_block`: the paper's 1 m bore at 2.5 m/s hitting a block, in 2D;
- :func:`run_free_bore`: that bore without the block, against the exact
  shallow-water solution (cosim.studies.fluid_problems.shallow_water_bore);
- :func:`column_on_block`: a closed tank where a column collapses onto a free block;
- :func:`gaps_3d`: two blocks 0.1 m from each other and from the side walls;
- :func:`drop_light_box`: a light box dropped into water, run and measured;
- :func:`mechanical_energy`, :func:`water_level`: what the checks measure.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from fluid import Kind, SimulationError
from .fluid_problems import shallow_water_bore
from .references import G

from ..scene import override, scene_from_dict
from ..simulation import Simulation

#: the scene changes of each wall model the validations compare: the particle
#: walls; the surface walls with the blocks of particles; and with the fixed
#: blocks box surfaces too (docs/results/validation.md)
WALL_MODELS = {"particles": [], "surfaces": ['numerics.walls="surfaces"'],
               "boxes": ['numerics.walls="surfaces"', 'numerics.fixed_blocks="surfaces"']}
#: m: :func:`bore_on_block`'s block has started to move once it is this far
#: from its start (its onset time is the first step beyond it)
BLOCK_ONSET = 1e-3


def tank_with_block(depth, block_z, density=2300.0, motion="dynamic", uplift=True,
                    backend="pybullet", size=0.5, end_time=1.0, fixed_forces=False,
                    height=None):
    """A 3 m 2D tank, water ``depth`` m, one block ``size`` wide and ``height`` tall
    (default: square) centred at x = 1.5."""
    return scene_from_dict({
        "scene": {"name": "tank", "dimension": 2, "end_time": end_time},
        "numerics": {"spacing": 0.05, "dt": 0.002, "uplift": uplift,
                     "fixed_block_forces": fixed_forces},
        "channel": {"length": 3.0, "width": 1.0, "height": 1.5},
        "water": [{"min": [0, 0, 0], "max": [3.0, 1.0, depth]}],
        "block": [{"name": "b0", "size": [size, 1.0, height or size],
                   "center": [1.5, 0.0, block_z],
                   "density": density, "motion": motion}],
        "rigid": {"backend": backend},
    })


def bore_on_block(spacing=0.05, dt=0.002, end_time=2.0, motion="fixed", density=2300.0,
                  substeps=1, length=16.0):
    """The paper's bore in 2D: 1 m deep at 2.5 m/s, fed at x = 0 over a 0.1 m
    layer, hitting a 0.5 m block standing on the floor at x = 4.25–4.75 m of a
    channel ``length`` m long closed by an end wall. The bore is reflected
    there: at 16 m the reflection has not slowed a free block by 3.5 s
    (l0 = 0.1 m); at 7 m it stops the block by 2 s (docs/results/convergence.md)."""
    return scene_from_dict({
        "scene": {"name": "bore", "dimension": 2, "end_time": end_time},
        "numerics": {"spacing": spacing, "dt": dt, "fixed_block_forces": True},
        "channel": {"length": length, "width": 1.0, "height": 2.5},
        "water": [{"min": [0, 0, 0], "max": [length, 1.0, 0.1]},
                  {"min": [0, 0, 0], "max": [2.0, 1.0, 1.0], "velocity": [2.5, 0, 0]}],
        "inflow": {"x": 0.0, "depth": 1.0, "velocity": 2.5},
        "block": [{"name": "b0", "size": [0.5, 1.0, 0.5], "center": [4.5, 0.0, 0.25],
                   "density": density, "motion": motion}],
        "rigid": {"substeps": substeps},
    })


#: where and when the free bore's current is compared: 4 m beyond the
#: release, once the front has passed (exact 0.87 s; the broken front, a
#: rise 1–2 m long, by ≈ 1.3 s) and well before the rarefaction's tail
#: (exact 2.83 s; smeared, it deepens the current from ≈ 2.0 s)
FREE_BORE_STATION = 6.0
FREE_BORE_WINDOW = (1.4, 2.0)


def run_free_bore(spacing: float = 0.1, dt: float = 0.002, station: float = FREE_BORE_STATION,
                  window=FREE_BORE_WINDOW, walls: str = "particles") -> dict:
    """:func:`bore_on_block`'s bore with no block: the current at ``station``
    (m) over the ``window`` (s), against the shallow-water solution.

    The depth is the water's volume over a 0.5 m column at the station
    (particles × l0² / 0.5 m: spray counts as water, air pockets do not),
    the velocity the mean streamwise velocity of those particles (the depth
    average). Returns ``depth``, ``velocity`` (means over the window, m and
    m/s), ``arrival`` (s: the column first holds the mean of the film and
    h*), the exact ``expected`` (the dict of
    cosim.studies.fluid_problems.shallow_water_bore, ``arrival`` added), the relative
    errors ``depth_error``, ``velocity_error``, ``volume_flux_error`` (of h u)
    and ``momentum_flux_error`` (of h u² + g h²/2, what a block downstream
    meets), the fluxes from the window's mean depth and velocity, and the
    ``wall_s``. ``walls`` is the scene's ``numerics.walls``.
    """
    scene = replace(override(bore_on_block(spacing, dt, window[1], motion="fixed"),
                             [f'numerics.walls="{walls}"']), block=[])
    water = scene.water
    depth0, film = water[1].max[2], water[0].max[2]
    exact = shallow_water_bore(depth0, scene.inflow.velocity, film)
    exact["arrival"] = (station - water[1].max[0]) / exact["bore_speed"]
    sim = Simulation(scene)
    half = 0.25
    depths, speeds, arrival = [], [], None
    started = time.perf_counter()
    while sim.time < window[1] - 1e-9:
        sim.step()
        wet = sim.state.kind == Kind.FLUID
        column = wet & (np.abs(sim.state.position[:, 0] - station) < half)
        depth = column.sum() * spacing ** 2 / (2 * half)
        if arrival is None and depth > 0.5 * (film + exact["depth"]):
            arrival = sim.time
        if sim.time >= window[0]:
            depths.append(depth)
            speeds.append(float(sim.state.velocity[column, 0].mean()))
    depth, velocity = float(np.mean(depths)), float(np.mean(speeds))
    h, u = exact["depth"], exact["velocity"]
    return {"depth": depth, "velocity": velocity, "arrival": arrival, "expected": exact,
            "depth_error": depth / h - 1.0,
            "velocity_error": velocity / u - 1.0,
            "volume_flux_error": depth * velocity / (h * u) - 1.0,
            "momentum_flux_error": (depth * velocity ** 2 + 0.5 * G * depth ** 2)
            / (h * u ** 2 + 0.5 * G * h ** 2) - 1.0,
            "wall_s": time.perf_counter() - started}


def column_on_block(spacing=0.05, dt=0.002, end_time=5.0, density=1200.0):
    """A closed 2D tank 2 m long: a water column 0.6 m wide and 1 m high at the
    left wall collapses onto a free 0.3 m block resting on the floor at x = 1.3 m."""
    return scene_from_dict({
        "scene": {"name": "column", "dimension": 2, "end_time": end_time},
        "numerics": {"spacing": spacing, "dt": dt},
        "channel": {"length": 2.0, "width": 1.0, "height": 1.5},
        "water": [{"min": [0, 0, 0], "max": [0.6, 1.0, 1.0]}],
        "block": [{"name": "b0", "size": [0.3, 1.0, 0.3], "center": [1.3, 0.0, 0.15],
                   "density": density}],
    })


def gaps_3d(spacing=0.1, dt=0.005, end_time=2.0, motion="dynamic"):
    """A 3D channel 1.3 m wide with two 0.5 m blocks side by side at x = 3–3.5 m,
    0.1 m from each side wall and from each other; a 0.6 m bore at 2.5 m/s."""
    return scene_from_dict({
        "scene": {"name": "gaps", "dimension": 3, "end_time": end_time},
        "numerics": {"spacing": spacing, "dt": dt},
        "channel": {"length": 5.0, "width": 1.3, "height": 1.5},
        "water": [{"min": [0, 0, 0], "max": [5.0, 1.3, 0.1]},
                  {"min": [0, 0, 0], "max": [1.5, 1.3, 0.6], "velocity": [2.5, 0, 0]}],
        "inflow": {"x": 0.0, "depth": 0.6, "velocity": 2.5},
        "block": [{"name": "b0", "size": [0.5, 0.5, 0.5], "center": [3.25, 0.35, 0.25],
                   "motion": motion},
                  {"name": "b1", "size": [0.5, 0.5, 0.5], "center": [3.25, 0.95, 0.25],
                   "motion": motion}],
    })


def mechanical_energy(sim) -> dict:
    """Mechanical energy (J; J/m in 2D) of a simulation, z measured from the floor.

    Returns ``fluid_kinetic``, ``fluid_potential`` (FLUID particles of mass
    ρ l0^d), ``blocks`` (½Mv² + ½ωᵀIω + Mgz of the dynamic blocks, I of a
    uniform box) and ``total``."""
    scene, state = sim.scene, sim.state
    g = -scene.fluid.gravity[2]
    out = {"fluid_kinetic": 0.0, "fluid_potential": 0.0, "blocks": 0.0}
    if state is not None:
        f = state.kind == Kind.FLUID
        m = scene.fluid.density * sim.scene.settings.spacing ** scene.dimension
        out["fluid_kinetic"] = 0.5 * m * float((state.velocity[f] ** 2).sum())
        out["fluid_potential"] = m * g * float(state.position[f, 2].sum())
    for k in sim.dynamic:
        size = sim.sizes[k]
        mass = sim.blocks[k].density * float(np.prod(size))
        inertia = mass / 12.0 * np.array([size[1] ** 2 + size[2] ** 2,
                                          size[0] ** 2 + size[2] ** 2,
                                          size[0] ** 2 + size[1] ** 2])
        rot = sim.frames.rotation[k]
        v, w = sim.frames.velocity[k], rot.T @ sim.frames.angular_velocity[k]
        out["blocks"] += (0.5 * mass * float(v @ v) + 0.5 * float(inertia @ w ** 2)
                          + mass * g * float(sim.frames.center[k][2]))
    out["total"] = sum(out.values())
    return out


def water_level(state, spacing: float, x_ranges) -> float:
    """Free-surface height (m): the mean over l0-wide columns in ``x_ranges``
    ([(x0, x1), …]) of the highest FLUID particle's upper edge."""
    wet = state.kind == Kind.FLUID
    tops = [state.position[wet & (np.abs(state.position[:, 0] - x) < 0.5 * spacing), 2].max()
            for lo, hi in x_ranges for x in np.arange(lo, hi, spacing)]
    return float(np.mean(tops)) + 0.5 * spacing


def drop_light_box(density: float = 300.0, dt: float = 0.002, substeps: int = 1,
                   end_time: float = 3.0, drop: float = 0.2, walls: str = "particles") -> dict:
    """A 0.6 × 0.3 m box of ``density`` released ``drop`` m above still water 1 m
    deep (the 3 m tank of :func:`tank_with_block`): the hard case of staggered
    coupling, a body much lighter than the water it moves. ``walls`` is the
    tank's wall model (``numerics.walls``).

    Returns ``status`` ("stable", or the error that stopped the run),
    ``time`` (s reached), ``draught`` (mean over the last third, m) and
    ``expected`` (ρs/ρ · 0.3 m), ``heave`` (standard deviation of the centre's
    height over the last third, m), ``peak_speed`` (the box's, m/s) and
    ``impact_speed`` (√(2g·drop), m/s).
    """
    height = 0.3
    scene = tank_with_block(1.0, 1.0 + drop + height / 2, density=density, size=0.6,
                            height=height, end_time=end_time)
    scene = override(scene, WALL_MODELS[walls])
    scene = replace(scene, numerics=replace(scene.numerics, dt=dt),
                    rigid=replace(scene.rigid, substeps=substeps))
    sim = Simulation(scene)
    l0 = sim.scene.settings.spacing
    heights, draughts, peak = [], [], 0.0
    status = "stable"
    try:
        while sim.time < end_time - 1e-9:
            sim.step()
            z = float(sim.frames.center[0][2])
            peak = max(peak, float(np.linalg.norm(sim.frames.velocity[0])))
            if sim.time > 2.0 * end_time / 3.0:
                heights.append(z)
                level = water_level(sim.state, l0, [(0.3, 0.8), (2.2, 2.7)])
                draughts.append(level - (z - height / 2))
    except SimulationError as err:
        status = str(err)
    return {"status": status, "time": sim.time,
            "draught": float(np.mean(draughts)) if draughts else float("nan"),
            "expected": density / scene.fluid.density * height,
            "heave": float(np.std(heights)) if heights else float("nan"),
            "peak_speed": peak, "impact_speed": float(np.sqrt(2 * 9.81 * drop))}
