"""The PPE solvers: deflated CG against a direct solve and against Jacobi-PCG."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

import fluid
from fluid import ppe


@pytest.fixture(scope="module")
def dam_break_system():
    """The PPE of a 3D dam-break step (about 9,000 particles) and its positions."""
    s = fluid.Settings(spacing=0.04, dimension=3)
    walls, domain = fluid.tank((0, 0, 0), (1.0, 0.4, 0), 0.8, s.lattice)
    water = fluid.fill_box((0, 0, 0), (0.4, 0.4, 0.6), s.lattice)
    state = fluid.concatenate([water, walls])
    solver = fluid.Solver(s, domain)
    dt = 0.002
    for _ in range(3):
        solver.step(state, dt)
    return state, solver.pose_pressure_system(state, dt)


def test_subdomains_are_cells_numbered_without_gaps():
    position = np.array([[0.0, 0, 0], [0.12, 0, 0], [0.05, 0, 0.01], [0.31, 0, 0.2], [9, 9, 9]])
    agg = ppe.aggregate_rows(position, np.array([0, 1, 2, 3]), cell=0.1)
    assert agg.tolist() == [0, 1, 0, 2]
    with_nan = position.copy()
    with_nan[1, 0] = np.nan
    # a NaN gives one subdomain: the step goes on and the domain check names it
    assert ppe.aggregate_rows(with_nan, np.array([0, 1, 2]), cell=0.1).tolist() == [0, 0, 0]


# the deflated solve against Jacobi's on this system and larger: docs/results/performance.md
@pytest.mark.parametrize("cell,bound", [(3.0, 0.6), (6.0, 0.8)])
def test_deflated_cg_matches_a_direct_solve(dam_break_system, cell, bound):
    state, system = dam_break_system
    a = system.matrix()
    exact = spla.spsolve(a.tocsc(), system.source)
    agg = ppe.aggregate_rows(state.position, system.unknowns, cell * 0.04)
    deflation = ppe.Deflation(system.csr, agg)
    x = np.zeros_like(system.source)
    it, res = ppe.deflated_pcg(system.csr, system.source, 1.0 / system.diagonal, x,
                               ppe.Stop(1e-8, 500), deflation)
    assert res <= 1e-8
    assert np.linalg.norm(a @ x - system.source) <= 1.01e-8 * np.linalg.norm(system.source)
    assert np.abs(x - exact).max() <= 1e-6 * np.abs(exact).max()
    jacobi = np.zeros_like(system.source)
    it_jacobi, _ = ppe.pcg(system.csr, system.source, 1.0 / system.diagonal, jacobi,
                           ppe.Stop(1e-8, 2000))
    assert it < bound * it_jacobi


def test_coarse_factors_solve_the_coarse_system(dam_break_system):
    state, system = dam_break_system
    agg = ppe.aggregate_rows(state.position, system.unknowns, 0.24)
    deflation = ppe.Deflation(system.csr, agg)
    z = np.zeros((system.source.size, deflation.k))
    z[np.arange(system.source.size), agg] = 1.0
    coarse = z.T @ (system.matrix() @ z)
    g = np.random.default_rng(0).random(deflation.k)
    assert np.allclose(coarse @ deflation.solve(g), g, rtol=0, atol=1e-10 * np.abs(g).max())


def test_warm_start_at_the_solution_needs_no_iteration(dam_break_system):
    state, system = dam_break_system
    exact = spla.spsolve(system.matrix().tocsc(), system.source)
    agg = ppe.aggregate_rows(state.position, system.unknowns, 0.24)
    it, res = ppe.deflated_pcg(system.csr, system.source, 1.0 / system.diagonal, exact.copy(),
                               ppe.Stop(1e-6, 100), ppe.Deflation(system.csr, agg))
    assert it == 0 and res < 1e-6
