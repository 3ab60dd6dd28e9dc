"""Boundary parts (fluid.boundaries): the kind table they compile, and what
the step reports of its neighbour lists."""

import numpy as np
import pytest

import fluid
from cosim.studies.fluid_problems import still_tank
from fluid import Kind
from fluid.boundaries import (FLUID_ROLE, INFLOW_ROLE, WALL_ROLE, KindRole, default_table,
                              kind_table)
from fluid.kinds import (P_FREE_SURFACE, P_IMPOSED, P_NONE, P_WETTED, ROW_ALWAYS, ROW_NEAR_WATER,
                         ROW_NEVER)


def test_the_default_table_gives_each_kind_its_role():
    t = default_table()
    assert t.row.tolist() == [ROW_ALWAYS, ROW_NEAR_WATER, ROW_NEVER, ROW_NEAR_WATER, ROW_NEVER]
    assert t.pressure.tolist() == [P_FREE_SURFACE, P_WETTED, P_NONE, P_WETTED, P_IMPOSED]
    assert t.water.tolist() == [True, False, False, False, True]
    assert t.moves.tolist() == t.contained.tolist() == [True, False, False, False, True]
    assert t.sleeps.tolist() == [True, True, True, False, False]
    assert t.in_pressure().tolist() == [True, True, False, True, True]


def test_a_kind_no_part_owns_takes_no_part():
    t = kind_table([FLUID_ROLE, WALL_ROLE])
    assert t.row[Kind.INFLOW] == ROW_NEVER and t.pressure[Kind.INFLOW] == P_NONE
    assert not (t.water[Kind.BODY] or t.moves[Kind.INFLOW] or t.contained[Kind.INFLOW])


def test_two_parts_that_disagree_on_a_kind_are_refused():
    other = KindRole(Kind.INFLOW, ROW_ALWAYS, P_IMPOSED)
    with pytest.raises(ValueError, match="INFLOW"):
        kind_table([INFLOW_ROLE, other])
    assert kind_table([INFLOW_ROLE, INFLOW_ROLE]).row[Kind.INFLOW] == ROW_NEVER


def test_a_solver_has_one_part_per_boundary():
    s = fluid.Settings(spacing=0.05, dimension=2, dormancy=True)
    walls, domain = fluid.tank((0, 0, 0), (1.0, 0, 0), 0.6, s.lattice)
    solver = fluid.Solver(s, domain, inflow=fluid.Inflow(x=0.2, depth=0.3, velocity=1.0))
    assert [p.name for p in solver.boundaries] == ["walls", "bodies", "inflow", "domain",
                                                    "dormancy"]
    assert solver.kinds.pressure[Kind.INFLOW] == P_IMPOSED


def test_the_step_reports_its_list_capacity_and_overflow():
    """A row slot too small for the rows is reported as overflow, and the list
    (so the step) is the one the right capacity gives."""
    states = []
    for capacity in (None, 4):
        state, solver = still_tank(2, 0.05, 0.3, 0.6)
        if capacity is not None:
            solver.list_capacity = capacity
        info = solver.step(state, 0.002)
        assert info.list_capacity == solver.list_capacity and info.rebuilt >= 1
        rows = np.diff(state.neighbors.start)
        assert info.list_overflow == (np.count_nonzero(rows > capacity) if capacity else 0)
        states.append(state)
    assert states[1].neighbors.overflow > 0
    assert np.array_equal(states[0].position, states[1].position)
    assert np.array_equal(states[0].pressure, states[1].pressure)


def test_a_parts_state_travels_with_a_copy():
    s = fluid.Settings(spacing=0.05, dimension=2)
    inflow = fluid.Inflow(x=0.0, depth=0.2, velocity=1.0)
    buffer = fluid.initial_buffer(inflow, s.lattice)
    upstream = inflow.buffer_length(s.lattice)
    walls, domain = fluid.tank((-upstream, 0, 0), (1.0, 0, 0), 0.5, s.lattice,
                               open_ends=(True, True))
    state = fluid.concatenate([buffer, walls])
    solver = fluid.Solver(s, domain, inflow=inflow)
    solver.step(state, 0.002)
    copy = state.copy()
    assert copy.boundary == state.boundary and "inflow" in copy.boundary
    solver.step(copy, 0.002)
    assert copy.boundary["inflow"]["last_x"] != state.boundary["inflow"]["last_x"]
