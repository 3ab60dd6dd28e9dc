"""Walls without particles (``walls = "surfaces"``) side by side with the
particle walls they replace: still water (docs/results/validation.md)."""

import numpy as np
import pytest

from fluid import Kind, Settings, Solver, concatenate, fill_box, tank

RHO_G = 1000.0 * 9.81


def still_water(dimension, walls, spacing, depth, dt, duration, width=1.0):
    """(time-mean bottom-row pressure / ρg(h − l0/2), peak speed / √(gh),
    particles, fluid removed, lowest fluid height) of still water in a tank."""
    s = Settings(spacing=spacing, dimension=dimension, walls=walls)
    hi = (width, width if dimension == 3 else 0.0, 0.0)
    wall_particles, domain = tank((0, 0, 0), hi, 1.5 * depth, s.lattice)
    water = fill_box((0, 0, 0), (width, width, depth), s.lattice)
    state = concatenate([water, wall_particles]) if walls == "particles" else water
    solver = Solver(s, domain)
    bottom, peak = [], 0.0
    while state.time < duration - 1e-9:
        solver.step(state, dt)
        fluid = state.kind == Kind.FLUID
        peak = max(peak, float(np.linalg.norm(state.velocity[fluid], axis=1).max()))
        if state.time > duration / 3:
            bottom.append(state.pressure[fluid & (state.position[:, 2] < spacing)].mean())
    return (float(np.mean(bottom)) / (RHO_G * (depth - spacing / 2)),
            peak / np.sqrt(9.81 * depth), state.size, state.removed,
            float(state.position[state.kind == Kind.FLUID, 2].min()))


def test_2d_still_water_as_with_particle_walls():
    particles = still_water(2, "particles", 0.05, 0.5, 0.002, 1.0)
    surfaces = still_water(2, "surfaces", 0.05, 0.5, 0.002, 1.0)
    assert surfaces[0] == pytest.approx(1.0, abs=0.02)
    assert surfaces[1] <= particles[1] * 1.05
    assert surfaces[2] < 0.5 * particles[2]
    assert surfaces[3] == 0 and surfaces[4] > 0.0


@pytest.mark.parametrize("spacing,depth,dt", [
    pytest.param(0.1, 1.0, 0.004, id="ten_layers"),
    pytest.param(0.05, 0.6, 0.002, id="twelve_layers", marks=pytest.mark.slow),
])
def test_3d_still_water_as_with_particle_walls(spacing, depth, dt, record_property):
    """Ten layers deep, as the 2D check and the Cases' 1 m bore at l0 = 0.1 m,
    and twelve (slow). Shallower columns read the surfaces' bottom row higher
    (six and eight layers: docs/results/validation.md)."""
    particles = still_water(3, "particles", spacing, depth, dt, 1.5)
    surfaces = still_water(3, "surfaces", spacing, depth, dt, 1.5)
    for name, row in (("particles", particles), ("surfaces", surfaces)):
        record_property(f"{name}_bottom", row[0])
        record_property(f"{name}_peak", row[1])
    assert surfaces[0] == pytest.approx(1.0, abs=0.02)
    assert surfaces[1] <= particles[1] * 1.05
    assert surfaces[3] == 0 and surfaces[4] > 0.0


def test_particle_walls_stay_the_default():
    assert Settings().walls == "particles"
    with pytest.raises(ValueError, match="walls"):
        Settings(walls="mirrors")


def test_surface_walls_refuse_wall_particles():
    s = Settings(spacing=0.1, dimension=2, walls="surfaces")
    wall_particles, domain = tank((0, 0, 0), (1.0, 0.0, 0.0), 1.0, s.lattice)
    water = fill_box((0, 0, 0), (1.0, 0.0, 0.5), s.lattice)
    with pytest.raises(ValueError, match="no WALL particles"):
        Solver(s, domain).step(concatenate([water, wall_particles]), 0.002)


def _dam_break_criteria_met(out):
    early = out["height_error"][out["height_points"][:, 0] <= 2.0]
    return (out["mm_offset_error"].max() < 0.05 and abs(out["speed_error"]) < 0.05
            and early.max() < 0.10)


def test_the_dam_break_meets_its_criteria_with_surface_walls():
    """docs/explanation/cases.md's criteria 1, 2 and 4 at a/l0 = 20."""
    from cosim.studies.fluid_problems import run_dam_break
    assert _dam_break_criteria_met(run_dam_break(resolution=20, walls="surfaces"))


@pytest.mark.slow
def test_the_dam_break_meets_its_criteria_with_surface_walls_at_40(record_property):
    from cosim.studies.fluid_problems import run_dam_break
    out = run_dam_break(resolution=40, walls="surfaces")
    for name in ("mm_offset_error", "ko_mps_error"):
        record_property(f"max {name}", round(float(out[name].max()), 4))
    record_property("speed_error", round(out["speed_error"], 4))
    assert _dam_break_criteria_met(out) and out["ko_mps_error"].max() < 0.05


# ------------------------------------------------------------- fixed boxes
def hydrostatic_around(box_center, box_size, dimension, spacing=0.05, depth=1.0):
    """FLUID on the lattice of a 2 m tank to ``depth`` outside a box, each
    particle's pressure hydrostatic, ρg(depth − z)."""
    s = Settings(spacing=spacing, dimension=dimension)
    width = 2.0 if dimension == 3 else 0.0
    water = fill_box((0, 0, 0), (2.0, width, depth), s.lattice)
    half = 0.5 * np.asarray(box_size)
    inside = np.all(np.abs(water.position - box_center)[:, list(s.lattice.axes)]
                    < half[list(s.lattice.axes)], axis=1)
    water.take(np.flatnonzero(~inside))
    water.pressure[:] = RHO_G * (depth - water.position[:, 2])
    return water


@pytest.mark.parametrize("dimension", [2, 3])
def test_face_probes_give_archimedes_in_a_hydrostatic_field(dimension):
    """A linear pressure field is read exactly at every face patch (the
    Shepard average of pressures each extended hydrostatically), so the force
    on a submerged box is ρgV and its torque zero, to round-off."""
    from fluid.boundaries.surfaces import FaceProbes
    center, size = np.array([1.0, 1.0, 0.45]), np.array([0.4, 0.3, 0.5])
    water = hydrostatic_around(center, size, dimension)
    axes = np.array(Settings(spacing=0.05, dimension=dimension).lattice.axes)
    probes = FaceProbes(np.array([[*center, *size]]), 0.05, 2.1 * 0.05, axes, 1000.0,
                        (0.0, 0.0, -9.81))
    force, torque = probes.wrenches(water)
    volume = size[0] * size[2] * (size[1] if dimension == 3 else 1.0)
    assert force[0, 2] == pytest.approx(RHO_G * volume, rel=1e-9)
    assert np.abs(force[0, :2]).max() < 1e-9 * RHO_G * volume
    assert np.abs(torque).max() < 1e-9 * RHO_G * volume


def test_face_probes_read_a_dry_face_as_zero():
    """A box held 0.1 m above the floor and standing out of the water: its top
    and the dry part of its sides carry nothing, so the lift is the pressure
    on the bottom alone, 0.3 m deep."""
    from fluid.boundaries.surfaces import FaceProbes
    center, size = np.array([1.0, 1.0, 0.6]), np.array([0.4, 0.4, 1.0])
    water = hydrostatic_around(center, size, 3, depth=0.4)
    axes = np.array(Settings(spacing=0.05, dimension=3).lattice.axes)
    probes = FaceProbes(np.array([[*center, *size]]), 0.05, 2.1 * 0.05, axes, 1000.0,
                        (0.0, 0.0, -9.81))
    pressure = probes.pressures(water)
    top = probes.points[:, 2] > 1.09
    high = probes.points[:, 2] > 0.4 + 2.1 * 0.05
    assert np.all(pressure[top | high] == 0.0)
    force, _ = probes.wrenches(water)
    assert force[0, 2] == pytest.approx(RHO_G * 0.3 * size[0] * size[1], rel=1e-9)


@pytest.mark.parametrize("dimension", [2, 3])
def test_the_walls_hold_the_waters_pressure_not_one_particles(dimension):
    """The pressure a particle's walls hold (the Shepard average of its
    neighbours' carried hydrostatically to it): a hydrostatic field exactly,
    and of a spike at one particle only its own weight's share — a wall that
    copied the particle's pressure returned its noise to it whole, and left
    still water restless (docs/results/stability.md)."""
    from fluid.boundaries.surfaces import wall_pressure
    from fluid.pointwise import CPU as at
    s = Settings(spacing=0.05, dimension=dimension, walls="surfaces")
    width = 1.0 if dimension == 3 else 0.0
    _, domain = tank((0, 0, 0), (1.0, width, 0.0), 1.0, s.lattice)
    water = fill_box((0, 0, 0), (1.0, width, 0.5), s.lattice)
    solver = Solver(s, domain)
    solver.update_neighbors(water, reorder=False)
    water.pressure[:] = RHO_G * (0.5 - water.position[:, 2])
    re = solver.weight_n.re
    rows = water.neighbors.within().rows
    held = np.empty(water.size)
    args = (water.particles(), rows, solver.pressure_kinds)
    sums = solver.surfaces.near.sums(water.position)
    rest = (sums, re, s.spacing, s.density, np.array([0.0, 0.0, -9.81]), held)
    wall_pressure(*args, water.pressure, *rest)
    np.testing.assert_allclose(held, water.pressure, rtol=0, atol=1e-9 * RHO_G)
    i = int(np.argmin(np.linalg.norm(water.position - [0.025, 0.5 * width, 0.025], axis=1)))
    spike = water.pressure.copy()
    spike[i] += 1000.0
    wall_pressure(*args, spike, *rest)
    neighbours = at.number_density_at(water.position, rows.start, rows.index, i, re)
    own = at.weight_of(s.spacing, re)
    assert held[i] - water.pressure[i] == pytest.approx(1000.0 * own / (own + neighbours))
    assert held[i] - water.pressure[i] < 0.3 * 1000.0


def test_the_box_guard_turns_back_fluid_moving_into_a_box_and_only_that():
    from fluid.boundaries.surfaces import _guard_boxes
    box = np.array([[1.0, 0.0, 0.25, 0.5, 1.0, 0.5]])
    position = np.array([[0.72, 0.0, 0.2], [0.72, 0.0, 0.2], [0.5, 0.0, 0.2], [1.0, 0.0, 0.54]])
    velocity = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.3, 0.0, -2.0]])
    _guard_boxes(position, velocity, np.arange(4), box, np.array([0, 2]), 0.1 * 0.5, 0.2)
    # into the −x face: reversed times the restitution; away from it, or out
    # of reach, untouched; onto the top: its normal part reversed
    np.testing.assert_allclose(velocity, [[-0.2, 0, 0], [-1.0, 0, 0], [1.0, 0, 0],
                                          [0.3, 0, 0.4]])


def test_fixed_boxes_need_surface_walls():
    from fluid import Box
    s = Settings(spacing=0.1, dimension=2)
    _, domain = tank((0, 0, 0), (2.0, 0.0, 0.0), 1.0, s.lattice)
    with pytest.raises(ValueError, match="fixed_boxes need walls = 'surfaces'"):
        Solver(s, domain, fixed_boxes=[(0, Box((1.0, 0.5, 0.25), (0.5, 1.0, 0.5)))])
