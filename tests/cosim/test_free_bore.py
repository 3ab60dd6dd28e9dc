"""The Cases' bore without a block against the exact shallow-water current (docs/results/validation.md)."""

import pytest

from cosim.studies.validation import run_free_bore


def test_the_current_behind_the_bore_at_l0_0_1():
    out = run_free_bore(0.1)
    # the figures: docs/results/validation.md
    assert abs(out["depth_error"]) < 0.04
    assert abs(out["velocity_error"]) < 0.08
    assert abs(out["momentum_flux_error"]) < 0.15
    assert out["arrival"] == pytest.approx(out["expected"]["arrival"], abs=0.1)


@pytest.mark.slow
def test_the_current_converges_towards_the_shallow_water_state(record_property):
    """From l0 = 0.1 to 0.05 m the volume and the momentum the current
    carries come nearer the exact ones. Its velocity alone is bounded, not
    asserted to converge: between these two spacings it moves by less than
    the depth does, and in either direction (the figures:
    docs/results/validation.md)."""
    coarse, fine = run_free_bore(0.1), run_free_bore(0.05)
    for name in ("depth_error", "velocity_error", "volume_flux_error", "momentum_flux_error"):
        record_property(name, (round(coarse[name], 4), round(fine[name], 4)))
    assert abs(fine["depth_error"]) < 0.03
    assert abs(fine["velocity_error"]) < 0.08
    assert abs(fine["volume_flux_error"]) < abs(coarse["volume_flux_error"])
    assert abs(fine["momentum_flux_error"]) < abs(coarse["momentum_flux_error"])
