"""Observed order, extrapolation and the round-off ensemble's shifted starts."""

import math

import pytest

import cosim
from cosim.studies.convergence import observed_order, shift_blocks


def test_observed_order_of_a_second_order_sequence():
    """f(h) = 1 + h² at h = 0.4, 0.2, 0.1: order 2, converged value 1."""
    order = observed_order(*(1.0 + h * h for h in (0.4, 0.2, 0.1)))
    assert order.monotone
    assert order.p == pytest.approx(2.0, rel=1e-12)
    assert order.extrapolated == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("values", [(1.0, 2.0, 1.5), (1.0, 1.1, 1.3)])
def test_observed_order_refuses_differences_that_do_not_shrink_with_one_sign(values):
    order = observed_order(*values)
    assert not order.monotone and math.isnan(order.p) and math.isnan(order.extrapolated)


def test_shift_blocks_moves_every_block_downstream_and_nothing_else():
    scene = cosim.case("case4", "quick")
    moved = shift_blocks(scene, 1e-6)
    assert len(moved.block) == len(scene.block) == 6
    for a, b in zip(scene.block, moved.block):
        assert b.center[0] - a.center[0] == pytest.approx(1e-6, rel=1e-6)
        assert b.center[1:] == a.center[1:]
        assert (b.name, b.size, b.density, b.motion) == (a.name, a.size, a.density, a.motion)
    assert moved.water == scene.water and moved.numerics == scene.numerics
    assert shift_blocks(scene, 0.0).block == scene.block
