"""Standard validation problems of the MPS solver alone (no rigid engine).

Each ``run_*`` function builds its scene, runs it and returns the measured
quantities, their relative errors against the reference and the cost (wall
seconds, particles, steps), so that the tests, the examples and the
accuracy–cost study (``cosim study``) share one definition of each problem:

- :func:`run_dam_break`: the 2D dam break against Martin & Moyce's (1952)
  experiment and Koshizuka & Oka's (1996) experiment and MPS computation
  (:mod:`cosim.studies.references`, docs/explanation/cases.md);
- :func:`run_still_water`: hydrostatic bottom pressure ρgh and its noise;
- :func:`run_submerged_box`: the pressure force on a fixed submerged box, ρgV;
- :func:`shallow_water_bore`: the exact shallow-water solution of a deep
  current released onto a shallow still layer (the bore of the Cases).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import brentq

from fluid import (BodyFrames, Kind, Settings, Solver, concatenate, fill_box, solid_box, tank,
                   tank_domain)

from .references import (G, KO_EXPERIMENT, KO_MPS, KO_MPS_WINDOW, MM_FRONT, MM_HEIGHT,
                         RELEASE_OFFSET, SPEED_WINDOW)


# ------------------------------------------------------------------ scenes
def _tank(s: Settings, hi, wall_height):
    """(the tank's wall particles as a list — empty when its walls are
    surfaces — and the Domain) around [0, hi]."""
    if s.walls == "surfaces":
        return [], tank_domain((0, 0, 0), hi, wall_height, s.lattice)
    walls, domain = tank((0, 0, 0), hi, wall_height, s.lattice)
    return [walls], domain


def still_tank(dimension, spacing, depth, width, **settings):
    """A tank of still water, ``width`` square (3D) or long (2D), ``depth`` deep (m).

    Returns (state, solver)."""
    s = Settings(spacing=spacing, dimension=dimension, **settings)
    hi = (width, width if dimension == 3 else 0.0, 0.0)
    walls, domain = _tank(s, hi, 1.5 * depth)
    water = fill_box((0, 0, 0), (width, width, depth), s.lattice)
    return concatenate([water, *walls]), Solver(s, domain)


def submerged_box(dimension, spacing, depth, width, center, size, **settings):
    """A tank with a fixed box (body 0) fully under water.

    Returns (state, solver, frames)."""
    s = Settings(spacing=spacing, dimension=dimension, **settings)
    hi = (width, width if dimension == 3 else 0.0, 0.0)
    walls, domain = _tank(s, hi, 1.5 * depth)
    water = fill_box((0, 0, 0), (width, width, depth), s.lattice)
    lo = np.asarray(center) - 0.5 * np.asarray(size)
    axes = list(s.lattice.axes)
    inside = ((water.position[:, axes] >= lo[axes])
              & (water.position[:, axes] <= (lo + size)[axes])).all(axis=1)
    water.take(np.flatnonzero(~inside))
    box = solid_box(center, size, s.lattice, body_id=0)
    frames = BodyFrames.at_rest([center])
    return concatenate([water, *walls, box]), Solver(s, domain), frames


def dam_break_setup(resolution: int = 40, width: float = 0.25, **settings):
    """The dam-break scene, a column ``width`` × 2 ``width`` (m) in a tank 5
    ``width`` long, ``resolution`` particles across: (state, solver)."""
    spacing = width / resolution
    s = Settings(spacing=spacing, dimension=2, **settings)
    walls, domain = _tank(s, (5 * width, 0, 0), 2.5 * width)
    water = fill_box((0, 0, 0), (width, 0, 2 * width), s.lattice)
    return concatenate([water, *walls]), Solver(s, domain)


def fluid_speeds(state) -> np.ndarray:
    """Speeds (m/s) of the FLUID particles, shape (n_fluid,)."""
    f = state.kind == Kind.FLUID
    return np.linalg.norm(state.velocity[f], axis=1)


# ---------------------------------------------------------------- problems
def dam_break_measure(state, solver):
    """(front x, column height) of the current dam-break state, in metres.

    The front is the furthest FLUID particle with at least half the full number
    density in reach (spray ahead of the surge does not count); the column height
    is the highest FLUID particle within one spacing of the back wall.
    """
    f = state.kind == Kind.FLUID
    connected = f & (state.number_density >= 0.5 * solver.weight_n.n0)
    front = state.position[connected, 0].max()
    back = f & (state.position[:, 0] < solver.settings.spacing)
    height = state.position[back, 2].max() if back.any() else 0.0
    return front, height


def run_dam_break(resolution: int = 40, width: float = 0.25, end_T: float = 3.4,
                  step_courant: float = 0.2, **settings) -> dict:
    """Run the dam break; return its histories and errors against the references.

    Args:
        resolution: particles across the column width a.
        width: a (m).
        end_T: end of the run in T = t√(2g/a) (at least τ = 4.6 for the column).
        step_courant: the step is ``step_courant`` l0 over the free-fall speed
            √(4ga); ``settings['courant']`` may still split it.
        settings: overrides of :class:`fluid.Settings`.

    Returns:
        dict with ``T``, ``Z`` (front), ``tau``, ``H`` (column) and the front's
        relative errors (arrays over the reference points):

        - ``mm_offset_error``: against Martin & Moyce for T ≥ 1, the simulation
          read at T − :data:`RELEASE_OFFSET`;
        - ``speed_error``: the late front speed dZ/dT (least squares over
          :data:`SPEED_WINDOW`) over Martin & Moyce's, minus 1 (signed float);
        - ``ko_mps_error``: against Koshizuka & Oka's MPS computation in
          :data:`KO_MPS_WINDOW`, no offset;
        - ``mm_error`` (T ≥ 1) and ``ko_experiment_error``: against the two
          experiments with no offset (reported: the released column runs ahead);
        - ``height_error``: the column height against Martin & Moyce;

        and ``particles``, ``fluid``, ``steps``, ``seconds`` (wall),
        ``simulated`` (s).
    """
    state, solver = dam_break_setup(resolution, width, **settings)
    scale_T = np.sqrt(2 * G / width)
    end_time = max(end_T / scale_T, 7.4 / np.sqrt(G / width) * 0.62)
    dt = step_courant * solver.settings.spacing / np.sqrt(2 * G * 2 * width)
    times, fronts, heights = [0.0], [width], [2 * width]
    steps = 0
    clock = time.perf_counter()
    while state.time < end_time - 1e-12:
        steps += solver.advance(state, dt).substeps
        front, height = dam_break_measure(state, solver)
        times.append(state.time)
        fronts.append(front)
        heights.append(height)
    seconds = time.perf_counter() - clock
    t = np.array(times)
    T, Z = t * scale_T, np.array(fronts) / width
    tau, H = t * np.sqrt(G / width), np.array(heights) / (2 * width)
    ko = KO_EXPERIMENT[KO_EXPERIMENT[:, 0] <= T[-1]]
    ko_mps = KO_MPS[(KO_MPS[:, 0] >= KO_MPS_WINDOW[0]) & (KO_MPS[:, 0] <= KO_MPS_WINDOW[1])]
    mm = MM_FRONT[(MM_FRONT[:, 0] >= 1.0) & (MM_FRONT[:, 0] <= T[-1])]
    mh = MM_HEIGHT[MM_HEIGHT[:, 0] <= tau[-1]]
    return {
        "T": T, "Z": Z, "tau": tau, "H": H,
        "mm_offset_error": np.abs(np.interp(mm[:, 0] - RELEASE_OFFSET, T, Z) / mm[:, 1] - 1),
        "speed_error": front_speed(T, Z) / front_speed(*MM_FRONT.T) - 1,
        "ko_mps_error": np.abs(np.interp(ko_mps[:, 0], T, Z) / ko_mps[:, 1] - 1),
        "ko_experiment_error": np.abs(np.interp(ko[:, 0], T, Z) / ko[:, 1] - 1),
        "mm_error": np.abs(np.interp(mm[:, 0], T, Z) / mm[:, 1] - 1),
        "height_error": np.abs(np.interp(mh[:, 0], tau, H) / mh[:, 1] - 1),
        "height_points": mh,
        "particles": state.size, "fluid": state.count(Kind.FLUID), "steps": steps,
        "seconds": seconds, "simulated": state.time,
    }


def front_speed(T: np.ndarray, Z: np.ndarray, window=SPEED_WINDOW) -> float:
    """dZ/dT of a front history (least-squares line over the T window)."""
    inside = (T >= window[0]) & (T <= window[1])
    return float(np.polyfit(T[inside], Z[inside], 1)[0])


def run_still_water(dimension: int = 2, spacing: float = 0.05, depth: float = 0.5,
                    width: float = 1.0, dt: float = 0.002, duration: float = 1.5,
                    settle: float | None = None, **settings) -> dict:
    """Still water in a closed tank: the bottom pressure against ρg(h − l0/2).

    The bottom row's mean pressure is sampled every step after ``settle`` s
    (default a third of the run). Returns ``pressure`` (its time mean, Pa),
    ``expected`` (Pa), ``error`` (relative), ``noise`` (standard deviation of the
    sampled row mean over ρgh), ``peak_speed`` (m/s, all steps), ``speeds`` (the
    maximum speed of each step, (steps,)), ``lost`` (FLUID particles gone),
    ``particles``, ``steps``, ``seconds``, ``simulated``.
    """
    state, solver = still_tank(dimension, spacing, depth, width, **settings)
    rho_g = solver.settings.density * -solver.settings.gravity[2]
    settle = duration / 3 if settle is None else settle
    count = state.count(Kind.FLUID)
    speeds, bottom = [], []
    steps = 0
    clock = time.perf_counter()
    while state.time < duration - 1e-9:
        steps += solver.advance(state, dt).substeps
        speeds.append(fluid_speeds(state).max())
        if state.time > settle:
            f = state.kind == Kind.FLUID
            bottom.append(state.pressure[f & (state.position[:, 2] < spacing)].mean())
    seconds = time.perf_counter() - clock
    expected = rho_g * (depth - spacing / 2)
    mean = float(np.mean(bottom))
    return {
        "pressure": mean, "expected": expected, "error": abs(mean / expected - 1),
        "noise": float(np.std(bottom)) / (rho_g * depth), "bottom": np.array(bottom),
        "peak_speed": float(max(speeds)), "speeds": np.array(speeds),
        "lost": count - state.count(Kind.FLUID), "particles": state.size, "steps": steps,
        "seconds": seconds, "simulated": state.time,
    }


def run_submerged_box(dimension: int = 2, spacing: float = 0.05, depth: float = 1.2,
                      width: float = 2.0, size=(0.4, 0.4, 0.4), dt: float = 0.002,
                      duration: float = 1.0, settle: float = 0.3, **settings) -> dict:
    """A fixed box centred 0.5 m above the floor of still water: the time-mean
    pressure force (after ``settle`` s) against ρgV.

    Returns ``force`` ((3,), N; per metre of width in 2D), ``buoyancy`` (ρgV),
    ``error`` (relative, vertical), ``sideways`` (|F_x|/ρgV), ``particles``,
    ``steps``, ``seconds``, ``simulated``.
    """
    size = np.asarray(size, dtype=float)
    state, solver, frames = submerged_box(dimension, spacing, depth, width,
                                          (0.5 * width, 0.5 * width if dimension == 3 else 0.0,
                                           0.5), size, **settings)
    rho_g = solver.settings.density * -solver.settings.gravity[2]
    forces = []
    steps = 0
    clock = time.perf_counter()
    while state.time < duration - 1e-9:
        info = solver.advance(state, dt, frames)
        steps += info.substeps
        if state.time > settle:
            forces.append(info.force[0])
    seconds = time.perf_counter() - clock
    mean = np.mean(forces, axis=0)
    volume = size[0] * size[2] * (size[1] if dimension == 3 else 1.0)
    buoyancy = rho_g * volume
    return {
        "force": mean, "buoyancy": buoyancy, "error": abs(mean[2] / buoyancy - 1),
        "sideways": abs(mean[0]) / buoyancy, "particles": state.size, "steps": steps,
        "seconds": seconds, "simulated": state.time,
    }


def shallow_water_bore(depth: float, velocity: float, film: float, g: float = G) -> dict:
    """The exact shallow-water (Riemann) solution of water ``depth`` m deep
    moving at ``velocity`` m/s released onto a still layer ``film`` m deep
    (Stoker's dam break on a wet bed, with a moving reservoir).

    Between a rarefaction going back into the deep water and a bore running
    into the layer lies a uniform state (h*, u*), the current that meets a
    block downstream. Returns ``depth`` h* (m), ``velocity`` u* (m/s),
    ``bore_speed`` (m/s, the front's), ``tail_speed`` and ``head_speed``
    (m/s, the rarefaction's edges; the uniform state lies between the tail
    and the bore). For the Cases' bore (1 m at 2.5 m/s onto 0.1 m):
    h* = 0.612 m, u* = 3.865 m/s, bore 4.62 m/s, tail +1.42 m/s.
    """
    if not film > 0 or not depth > film:
        raise ValueError(f"shallow_water_bore needs depth > film > 0, got {depth} and {film}")

    def wave(h, side):
        # velocity jump across the left (side = depth) or right (film) wave
        if h <= side:
            return 2.0 * (np.sqrt(g * h) - np.sqrt(g * side))
        return (h - side) * np.sqrt(0.5 * g * (h + side) / (h * side))

    if wave(depth, film) <= velocity:
        raise ValueError(f"shallow_water_bore: at {velocity} m/s the deep water is shocked, "
                         f"not rarefied (solved here only below {wave(depth, film):.3g} m/s)")
    star = brentq(lambda h: wave(h, depth) + wave(h, film) - velocity, film, depth)
    u_star = velocity - wave(star, depth)
    return {"depth": float(star), "velocity": float(u_star),
            "bore_speed": float(star * u_star / (star - film)),
            "tail_speed": float(u_star - np.sqrt(g * star)),
            "head_speed": float(velocity - np.sqrt(g * depth))}
