"""The 2D dam break against Martin & Moyce (1952) and Koshizuka & Oka (1996).

Measured (docs/fluid.md): at a/l0 = 20 the front is within 14.1 % of Martin &
Moyce for T ≥ 1 and 17.2 % of Koshizuka & Oka; the column height within 3.3 %
up to τ = 2. At a/l0 = 40 the front runs further ahead (18.8 % / 19.4 %). The
issue's 5 % against Koshizuka & Oka is not met: the experiment itself lies
10.0 % from Koshizuka & Oka at T = 2.72 (docs/fluid.md)."""

import numpy as np
import pytest

from fluid.validation import run_dam_break


def early_height_error(out):
    return out["height_error"][out["height_points"][:, 0] <= 2.0]


def test_dam_break_quick_resolution():
    out = run_dam_break(resolution=20)
    assert out["mm_error"].max() < 0.15
    assert out["ko_error"].max() < 0.18
    assert early_height_error(out).max() < 0.10
    before_wall = (out["T"] > 0) & (out["T"] < 3.0)
    # the surge never falls back by more than the front particle's own spacing
    # (measured: at most 1.06 l0, when the leading particle lifts off)
    assert np.all(np.diff(out["Z"][before_wall]) > -1.5 / 20)


@pytest.mark.slow
def test_dam_break_fine_resolution(record_property):
    out = run_dam_break(resolution=40)
    for name in ("mm_error", "ko_error"):
        record_property(f"max {name}", round(float(out[name].max()), 4))
    record_property("max height error, tau <= 2", round(float(early_height_error(out).max()), 4))
    assert out["mm_error"].max() < 0.20
    assert out["ko_error"].max() < 0.20
    assert early_height_error(out).max() < 0.10
