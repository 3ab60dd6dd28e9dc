"""Dormant regions (fluid.boundaries.dormancy): still water far from a disturbance sleeps,
costs nothing, and wakes before the disturbance reaches it."""

import numpy as np
import pytest

import fluid
from fluid import Kind
from cosim.studies.fluid_problems import still_tank

L0 = 0.05


def surge_channel(dormancy: bool):
    """A 2D channel 6 m long with 0.2 m of still water and, at its left end, a
    0.5 m deep slug moving at 1.5 m/s: (state, solver)."""
    s = fluid.Settings(spacing=L0, dimension=2, dormancy=dormancy)
    walls, domain = fluid.tank((0, 0, 0), (6.0, 0, 0), 1.0, s.lattice)
    water = fluid.fill_boxes([fluid.WaterBox((0, 0, 0), (6.0, 0, 0.2)),
                              fluid.WaterBox((0, 0, 0), (0.6, 0, 0.5), (1.5, 0, 0))],
                             s.lattice)
    return fluid.concatenate([water, walls]), fluid.Solver(s, domain)


def front(state, level=0.3):
    """x (m) of the surge front: the furthest column of width l0 whose highest
    FLUID particle lies above ``level`` (m); spray does not move it."""
    f = state.kind == Kind.FLUID
    column = np.floor(state.position[f, 0] / L0).astype(int)
    top = np.full(column.max() + 1, -np.inf)
    np.maximum.at(top, column, state.position[f, 2])
    return (np.flatnonzero(top > level).max() + 0.5) * L0


def run_to(state, solver, t, dt=0.004):
    infos = []
    while state.time < t - 1e-9:
        infos.extend(solver.advance(state, dt).steps)
    return infos


@pytest.fixture(scope="module")
def runs():
    out = {}
    for dormancy in (False, True):
        state, solver = surge_channel(dormancy)
        early = run_to(state, solver, 0.2)
        snapshot = state.copy()
        asleep_early = ~state.awake
        late = run_to(state, solver, 1.2)
        out[dormancy] = dict(state=state, solver=solver, early=early, late=late,
                             snapshot=snapshot, asleep_early=asleep_early)
    return out


def test_far_still_water_sleeps_and_wakes_ahead_of_the_surge(runs):
    on = runs[True]
    tags_early = set(on["snapshot"].tag[~on["snapshot"].awake])
    assert len(tags_early) > 0.5 * on["state"].size
    state = on["state"]
    asleep = ~state.awake
    assert asleep.sum() < len(tags_early)  # some woke as the surge came
    # nothing asleep lies within the margin of the surge front
    assert state.position[asleep, 0].min() > front(state) + 10 * L0
    # a sleeping particle has not moved and keeps its pressure
    still = np.isin(on["snapshot"].tag, state.tag[asleep])
    by_tag = np.argsort(state.tag)
    later = by_tag[np.searchsorted(state.tag[by_tag], on["snapshot"].tag[still])]
    assert np.array_equal(state.position[later], on["snapshot"].position[still])
    assert np.array_equal(state.pressure[later], on["snapshot"].pressure[still])


def test_the_surge_is_the_same_without_dormancy(runs):
    """Within one spacing: the still water of the run without dormancy is not
    still (docs/results/validation.md), the
    sleeping water is."""
    off, on = runs[False]["state"], runs[True]["state"]
    assert abs(front(on) - front(off)) <= 1.01 * L0
    # at 0.2 s about half the water sleeps
    assert runs[True]["early"][-1].unknowns < 0.6 * runs[False]["early"][-1].unknowns


def test_sleeping_particles_have_no_rows_and_no_unknowns(runs):
    state = runs[True]["state"]
    rows = np.diff(state.neighbors.start)
    assert not rows[~state.awake].any()
    assert (state.kind[~state.awake] != Kind.BODY).all()


def test_still_water_sleeps_entirely_and_keeps_its_pressure():
    state, solver = still_tank(2, L0, 0.4, 1.0, dormancy=True, dormancy_after=0.1)
    infos = run_to(state, solver, 0.1, 0.002)
    frozen = state.pressure.copy()
    infos = run_to(state, solver, 0.2, 0.002)
    assert not state.awake.any()
    assert infos[-1].unknowns == 0
    assert np.array_equal(state.pressure, frozen)


def test_a_copy_goes_on_exactly_as_the_run(runs):
    state, solver = surge_channel(True)
    run_to(state, solver, 0.1)
    twin = state.copy()
    run_to(state, solver, 0.3)
    run_to(twin, solver, 0.3)
    assert np.array_equal(state.position, twin.position)
    assert np.array_equal(state.awake, twin.awake)
