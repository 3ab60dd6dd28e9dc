"""The Cases' bore without a block against the exact shallow-water current (docs/results/validation.md)."""

import pytest

from cosim.studies.validation import run_free_bore


def test_the_current_behind_the_bore_at_l0_0_1():
    out = run_free_bore(0.1)
    # the figures: docs/results/validation.md
    assert abs(out["depth_error"]) < 0.04
    assert abs(out["velocity_error"]) < 0.08
    assert out["arrival"] == pytest.approx(out["expected"]["arrival"], abs=0.1)


@pytest.mark.slow
def test_the_current_converges_towards_the_shallow_water_state():
    coarse, fine = run_free_bore(0.1), run_free_bore(0.05)
    assert abs(fine["depth_error"]) < 0.03
    assert abs(fine["velocity_error"]) < abs(coarse["velocity_error"])
