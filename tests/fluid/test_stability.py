"""Hard fluid cases stay numerically stable: a long hydrostatic run."""

import numpy as np
import pytest

from cosim.studies.fluid_problems import run_still_water

DEPTH = 0.5


def test_hydrostatic_tank_for_ten_seconds_does_not_drift():
    out = run_still_water(2, 0.05, DEPTH, 1.0, 0.002, 10.0, settle=0.5)
    assert out["lost"] == 0
    windows = np.array_split(out["bottom"] / out["expected"], 10)
    means = np.array([w.mean() for w in windows])
    # every 1 s window near ρg(h − l0/2), no trend (the figures: docs/results/stability.md)
    assert np.all(np.abs(means - 1) < 0.03)
    assert abs(means[-3:].mean() - means[1:4].mean()) < 0.015
    # bounded pressure noise: the bottom row's mean, once settled
    settled = np.concatenate(windows[5:]) * out["expected"] / (1000 * 9.81 * DEPTH)
    assert settled.std() < 0.05
    # no growing circulation, which plain MPS (gradient_correction = 0) shows
    # (the figures: docs/results/stability.md)
    speeds = np.array_split(out["speeds"], 5)
    assert out["peak_speed"] < 0.15 * np.sqrt(9.81 * DEPTH)
    assert speeds[4].mean() < 1.3 * speeds[2].mean()


@pytest.mark.slow
def test_hydrostatic_tank_3d_for_five_seconds(record_property):
    out = run_still_water(3, 0.1, 0.6, 1.0, 0.004, 5.0, settle=0.5)
    record_property("bottom pressure error", round(out["error"], 4))
    record_property("peak speed / sqrt(gH)", round(out["peak_speed"] / np.sqrt(9.81 * 0.6), 4))
    assert out["lost"] == 0
    assert out["error"] < 0.05
    assert out["peak_speed"] < 0.5 * np.sqrt(9.81 * 0.6)
