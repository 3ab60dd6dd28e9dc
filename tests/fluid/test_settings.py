"""Every invalid setting raises a ValueError that names it."""

import pytest

import fluid

INVALID = [
    ("spacing", 0.0), ("spacing", -0.1), ("spacing", float("nan")),
    ("dimension", 1), ("dimension", 4),
    ("density", 0.0), ("viscosity", -1e-3),
    ("gravity", (0.0, 0.0)),
    ("radius_density", 0.9), ("radius_laplacian", 1.0),
    ("surface_beta", 0.0), ("surface_beta", 1.0), ("surface_beta", 1.2),
    ("gradient_correction", -0.1), ("gradient_correction", 1.0),
    ("surface_asymmetry", -0.1),
    ("surface_asymmetry", float("nan")),
    ("pressure_source", "weird"),
    ("relaxation_standard", -0.1), ("relaxation_mixed", 1.5),
    ("compressibility", 0.0), ("solver_tolerance", 0.0), ("max_iterations", 0),
    ("preconditioner", "ilu"), ("collision_distance", 1.2), ("restitution", 2.0),
    ("courant", 0.0), ("wall_layers", 0), ("neighbor_skin", -0.1),
    ("deflation_cell", 0.0), ("dormancy", "yes"), ("dormancy_margin", 0.0),
    ("dormancy_speed", -0.5), ("dormancy_after", float("nan")), ("dormancy_after", -1.0),
]


@pytest.mark.parametrize("name,value", INVALID)
def test_invalid_setting_is_named(name, value):
    with pytest.raises(ValueError, match=f"'{name}'"):
        fluid.Settings(**{name: value})


def test_defaults_are_valid_and_resolved():
    s = fluid.Settings()
    assert s.laplacian_radius == 2.1
    assert fluid.Settings(dimension=2).laplacian_radius == 3.1
    assert s.relaxation == s.relaxation_mixed


def test_non_positive_step_is_rejected():
    s = fluid.Settings(spacing=0.1, dimension=2)
    walls, domain = fluid.tank((0, 0, 0), (1, 0, 0), 1.0, s.lattice)
    solver = fluid.Solver(s, domain)
    with pytest.raises(ValueError, match="dt"):
        solver.advance(walls, 0.0)


def test_invalid_inflow_is_named():
    with pytest.raises(ValueError, match="'velocity'"):
        fluid.Inflow(x=0.0, depth=1.0, velocity=0.0)
    with pytest.raises(ValueError, match="'depth'"):
        fluid.Inflow(x=0.0, depth=-1.0, velocity=2.5)
