"""Still water, a submerged fixed box, and mass conservation."""

import numpy as np
import pytest

import fluid
from fluid import Kind
from cosim.studies.fluid_problems import fluid_speeds, still_tank, submerged_box

RHO_G = 1000.0 * 9.81


def run_still(dimension, spacing, depth, width, dt, duration):
    """Run still water; return (max speed, time-averaged bottom-row pressure, state, n0)."""
    state, solver = still_tank(dimension, spacing, depth, width)
    count = state.count(Kind.FLUID)
    peak = 0.0
    bottom = []
    while state.time < duration - 1e-9:
        solver.step(state, dt)
        peak = max(peak, fluid_speeds(state).max())
        if state.time > duration / 3:
            f = state.kind == Kind.FLUID
            bottom.append(state.pressure[f & (state.position[:, 2] < spacing)].mean())
    return peak, float(np.mean(bottom)), state, count


@pytest.mark.parametrize("dimension,spacing,depth,dt,peak_bound", [
    (2, 0.05, 0.5, 0.002, 0.15),
    (3, 0.1, 0.6, 0.004, 0.3),
])
def test_still_water(dimension, spacing, depth, dt, peak_bound):
    peak, p_bottom, state, count = run_still(dimension, spacing, depth, 1.0, dt, 1.5)
    assert state.count(Kind.FLUID) == count and state.removed == 0
    assert p_bottom == pytest.approx(RHO_G * (depth - spacing / 2), rel=0.05)
    # spurious velocities in still water, larger in 3D (docs/results/validation.md)
    assert peak < peak_bound * np.sqrt(9.81 * depth)


def test_first_step_of_3d_still_water_holds_the_column_up():
    """Boundary particles out of the fluid's reach are left out of the PPE, not set
    to p = 0: as zeros they drained the floor's pressure out through the wall
    (docs/results/validation.md)."""
    depth, spacing, dt = 0.6, 0.1, 0.004
    state, solver = still_tank(3, spacing, depth, 1.0)
    solver.step(state, dt)
    f = state.kind == Kind.FLUID
    bottom = state.pressure[f & (state.position[:, 2] < spacing)].mean()
    assert bottom > 0.5 * RHO_G * (depth - spacing / 2)
    assert -state.velocity[f, 2].mean() < 0.55 * 9.81 * dt


def test_which_particles_are_unknowns_and_which_impose_pressure():
    """The PPE's three roles in a tank of still water: unknowns (interior fluid,
    wetted wall), imposed p = 0 (free surface, dry wall), left out (DUMMY, wall
    out of the fluid's reach); no particle has two."""
    depth, spacing = 0.5, 0.05
    state, solver = still_tank(2, spacing, depth, 1.0)
    solver.step(state, 0.002)
    solver.update_neighbors(state)
    roles = solver.free_surface(state)
    unknown, surface, imposed = roles.unknown, state.free_surface, roles.imposed
    kind, z = state.kind, state.position[:, 2]
    f, wall = kind == Kind.FLUID, kind == Kind.WALL
    assert not (unknown & imposed).any()
    assert not (unknown | imposed)[kind == Kind.DUMMY].any()
    assert np.array_equal(imposed[f], surface[f]) and np.array_equal(unknown[f], ~surface[f])
    assert surface[f & (z > depth - spacing)].all()
    assert not surface[f & (z < depth - 3 * spacing)].any()
    # the floor's first row under the water is wetted; the side walls' first
    # rows above the water are dry
    floor = wall & (z < 0) & (z > -spacing)
    assert unknown[floor].all()
    x = state.position[:, 0]
    first_row = ((x < 0) & (x > -spacing)) | ((x > 1.0) & (x < 1.0 + spacing))
    high = wall & first_row & (z > depth + 3 * spacing)
    assert high.any() and imposed[high].all()


@pytest.mark.parametrize("asymmetry,false_surface", [(0.08, False), (None, True)])
def test_rarefied_interior_particles_are_not_free_surface(asymmetry, false_surface):
    """In 2D still water a few interior particles fall below β n0 every few steps
    without the asymmetry test (docs/results/validation.md); as
    free surface they drop the pressure around them to 0 for a step."""
    depth, spacing = 0.5, 0.05
    state, solver = still_tank(2, spacing, depth, 1.0, surface_asymmetry=asymmetry)
    deep = 0
    for _ in range(600):
        solver.step(state, 0.002)
        deep += np.count_nonzero(state.free_surface & (state.position[:, 2] < depth - 3 * spacing))
    assert (deep > 0) == false_surface


@pytest.mark.parametrize("dimension", [2, 3])
def test_spray_is_free_surface_whatever_its_asymmetry(dimension):
    """Spray above still water — a pair and a row of three, 1.5 l0 apart —
    has far less than β n0 and, as |Σ w r/‖r‖| ≤ n*, an asymmetry below the
    threshold times n0: it is free surface at p = 0, not a pressure unknown
    whose row has next to no weight (docs/results/validation.md)."""
    spacing, depth = 0.1, 0.4
    state, solver = still_tank(dimension, spacing, depth, 1.0)
    y = 0.55 if dimension == 3 else 0.0
    x = np.array([0.25, 0.40, 0.60, 0.75, 0.90])
    spray = np.column_stack([x, np.full(5, y), np.full(5, depth + 0.35)])
    first = state.size
    state = fluid.concatenate([state, fluid.make_state(spray, np.full(5, Kind.FLUID))])
    solver.step(state, 0.002)
    drops = state.tag >= first  # the step may reorder the particles
    assert np.count_nonzero(drops) == 5
    assert state.free_surface[drops].all()
    assert np.all(state.pressure[drops] == 0.0)


def test_submerged_fixed_box_feels_archimedes_2d():
    size = (0.4, 0.4, 0.4)
    state, solver, frames = submerged_box(2, 0.05, 1.2, 2.0, (1.0, 0.0, 0.5), size)
    dt, forces = 0.002, []
    while state.time < 1.0 - 1e-9:
        info = solver.step(state, dt, frames)
        if state.time > 0.3:
            forces.append(info.force[0])
    mean = np.mean(forces, axis=0)
    buoyancy = RHO_G * size[0] * size[2]
    assert mean[2] == pytest.approx(buoyancy, rel=0.05)
    assert abs(mean[0]) < 0.05 * buoyancy


def test_uniform_pressure_gives_no_net_force_and_rigid_placement():
    s = fluid.Settings(spacing=0.1, dimension=3)
    box = fluid.solid_box((1.0, 1.0, 1.0), (0.5, 0.7, 0.3), s.lattice, body_id=0)
    assert np.allclose(box.body_area.sum(axis=0), 0.0)
    total = np.abs(box.body_area).sum(axis=0)
    assert np.allclose(total, 2 * np.array([0.7 * 0.3, 0.5 * 0.3, 0.5 * 0.7]))
    angle = 0.3
    c, s_ = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1.0]])
    frames = fluid.BodyFrames(np.array([[2.0, 1.0, 1.0]]), rotation[None], np.array([[1.0, 0, 0]]),
                              np.array([[0, 0, 2.0]]), np.array([True]))
    fluid.place_bodies(box, frames)
    arm = box.position - frames.center[0]
    assert np.allclose(arm, box.body_local @ rotation.T)
    assert np.allclose(box.velocity, [1.0, 0, 0] + np.cross([0, 0, 2.0], arm))


def test_frames_advanced_at_constant_velocity():
    frames = fluid.BodyFrames(np.array([[2.0, 1.0, 1.0]]), np.eye(3)[None],
                              np.array([[1.0, 0.0, -0.5]]), np.array([[0.0, 0.0, 2.0]]),
                              np.array([True]))
    later = frames.advanced(0.1)
    assert np.allclose(later.center, [[2.1, 1.0, 0.95]])
    c, s_ = np.cos(0.2), np.sin(0.2)
    assert np.allclose(later.rotation[0], [[c, -s_, 0], [s_, c, 0], [0, 0, 1.0]])
    assert frames.moving() and not fluid.BodyFrames.at_rest([[2.0, 1.0, 1.0]]).moving()


def test_a_moving_body_moves_through_the_substeps():
    # a box carried at 1 m/s through still water: each substep sees it v·dt/n
    # further on (held for the whole advance, its pressure alternated between
    # substeps: docs/explanation/method.md)
    state, solver, frames = submerged_box(2, 0.05, 0.6, 1.2, (0.6, 0.0, 0.3), (0.2, 1.0, 0.2))
    frames.velocity[0] = [1.0, 0.0, 0.0]
    fluid.place_bodies(state, frames)
    def body_positions():  # in tag order: the solver re-sorts particles by cell
        body = state.kind == Kind.BODY
        return state.position[body][np.argsort(state.tag[body])]

    start = body_positions()
    info = solver.advance(state, 0.03, frames)
    n = info.substeps
    assert n >= 2
    assert np.allclose(body_positions(), start + [1.0 * 0.03 * (n - 1) / n, 0.0, 0.0])
    assert np.allclose(state.velocity[state.kind == Kind.BODY], [1.0, 0.0, 0.0])
    assert np.allclose(frames.center, [[0.6, 0.0, 0.3]])  # the caller's frames are kept


def test_closed_tank_conserves_particles_and_splits_long_steps():
    state, solver = still_tank(2, 0.05, 0.3, 0.6)
    count = state.count(Kind.FLUID)
    state.velocity[state.kind == Kind.FLUID, 0] = 0.5
    info = solver.advance(state, 0.05)
    # u_max·Δt/l0 = (0.5 + g Δt)·0.05/0.05 ≈ 0.99 → five substeps at Courant 0.2
    assert info.substeps == 5
    assert state.time == pytest.approx(0.05)
    assert state.count(Kind.FLUID) == count


def test_nan_stops_the_run_naming_the_particle():
    state, solver = still_tank(2, 0.05, 0.3, 0.6)
    bad = np.flatnonzero(state.kind == Kind.FLUID)[7]
    state.velocity[bad, 2] = np.nan
    with pytest.raises(fluid.SimulationError, match="non-finite") as err:
        solver.step(state, 0.002)
    assert err.value.step == 1 and err.value.particle >= 0


def test_leak_through_closed_wall_is_an_error():
    state, solver = still_tank(2, 0.05, 0.3, 0.6)
    leaker = np.flatnonzero(state.kind == Kind.FLUID)[0]
    tag = int(state.tag[leaker])
    state.position[leaker] = (-0.2, 0.0, 0.1)
    with pytest.raises(fluid.SimulationError, match="leaked") as err:
        solver.step(state, 0.002)
    assert err.value.particle == tag


def test_over_the_wall_top_is_removed_and_counted():
    state, solver = still_tank(2, 0.05, 0.3, 0.6)
    flyer = np.flatnonzero(state.kind == Kind.FLUID)[0]
    state.position[flyer] = (-0.3, 0.0, 2.0)
    count = state.count(Kind.FLUID)
    info = solver.step(state, 0.002)
    assert info.removed == 1 and state.removed == 1
    assert state.count(Kind.FLUID) == count - 1


def test_inflow_delivers_depth_times_velocity():
    spacing, depth, speed = 0.05, 0.3, 1.0
    s = fluid.Settings(spacing=spacing, dimension=2)
    inflow = fluid.Inflow(x=0.0, depth=depth, velocity=speed)
    buffer = fluid.initial_buffer(inflow, s.lattice)
    upstream = inflow.buffer_length(s.lattice)
    walls, domain = fluid.tank((-upstream, 0, 0), (3.0, 0, 0), 0.8, s.lattice,
                               open_ends=(True, True))
    water = fluid.fill_box((0, 0, 0), (3.0, 0, depth), s.lattice, velocity=(speed, 0, 0))
    state = fluid.concatenate([water, buffer, walls])
    solver = fluid.Solver(s, domain, inflow=inflow)
    start = state.count(Kind.FLUID)
    while state.time < 1.0 - 1e-9:
        solver.step(state, 0.002)
    delivered = (state.count(Kind.FLUID) + state.removed - start) * spacing ** 2
    assert delivered == pytest.approx(depth * speed * state.time, rel=0.03)
    assert state.count(Kind.INFLOW) == buffer.size
