"""The 2D dam break against Martin & Moyce (1952) and Koshizuka & Oka (1996),
with the criteria of docs/explanation/cases.md:

1. Martin & Moyce's front with the release offset ΔT = 0.25 (T ≥ 1) within 5 %;
2. the late front speed dZ/dT (T 1.5–3.3) within 5 % of theirs;
3. Koshizuka & Oka's MPS computation (T 0.9–2.9, no offset) within 5 % at
   a/l0 = 40;
4. the column height within 10 % (τ ≤ 2).

The figures each level measures: docs/results/validation.md."""

import numpy as np
import pytest

from cosim.studies.fluid_problems import run_dam_break


def early_height_error(out):
    return out["height_error"][out["height_points"][:, 0] <= 2.0]


def test_dam_break_quick_resolution():
    out = run_dam_break(resolution=20)
    assert out["mm_offset_error"].max() < 0.05
    assert abs(out["speed_error"]) < 0.05
    assert early_height_error(out).max() < 0.10
    before_wall = (out["T"] > 0) & (out["T"] < 3.0)
    # the surge never falls back by more than the front particle's own spacing
    assert np.all(np.diff(out["Z"][before_wall]) > -1.5 / 20)


@pytest.mark.slow
def test_dam_break_fine_resolution(record_property):
    out = run_dam_break(resolution=40)
    for name in ("mm_offset_error", "ko_mps_error", "mm_error", "ko_experiment_error"):
        record_property(f"max {name}", round(float(out[name].max()), 4))
    record_property("speed_error", round(out["speed_error"], 4))
    record_property("max height error, tau <= 2", round(float(early_height_error(out).max()), 4))
    assert out["mm_offset_error"].max() < 0.05
    assert abs(out["speed_error"]) < 0.05
    assert out["ko_mps_error"].max() < 0.05
    assert early_height_error(out).max() < 0.10
