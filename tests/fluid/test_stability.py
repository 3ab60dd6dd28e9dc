"""Hard fluid cases stay numerically stable: a long hydrostatic run."""

import numpy as np
import pytest

from cosim.studies.fluid_problems import run_still_water
from tests.conftest import PINNED_THREADS

DEPTH = 0.5


#: a measured failure of the experimental, non-default surface walls from the
#: suite's start on PINNED_THREADS threads, kept so that it runs, strict so that
#: it reports the day it is mended; on fewer threads the same start stays under
#: every bound (docs/results/stability.md), and the case runs as a plain test
SURFACES_TANK_XFAIL = pytest.mark.xfail(
    strict=True, raises=AssertionError,
    reason="surface walls (numerics.walls = 'surfaces', experimental, not the default "
    "while a check of docs/results/validation.md is unmet): on "
    f"{PINNED_THREADS} Numba threads, from this start "
    "the fastest particle reaches 0.167 sqrt(gH) in 10 s against the 0.15 bound (the particle "
    "walls 0.117); from three starts 1e-4 l0 apart 0.111-0.133 against 0.113-0.139; every "
    "other bound is met (docs/results/stability.md)")


@pytest.mark.parametrize("walls", ["particles", "surfaces"])
def test_hydrostatic_tank_for_ten_seconds_does_not_drift(walls, pinned_threads, request,
                                                         record_property):
    if walls == "surfaces" and pinned_threads == PINNED_THREADS:
        request.applymarker(SURFACES_TANK_XFAIL)
    out = run_still_water(2, 0.05, DEPTH, 1.0, 0.002, 10.0, settle=0.5, walls=walls)
    assert out["lost"] == 0
    windows = np.array_split(out["bottom"] / out["expected"], 10)
    means = np.array([w.mean() for w in windows])
    speeds = np.array_split(out["speeds"], 5)
    settled = np.concatenate(windows[5:]) * out["expected"] / (1000 * 9.81 * DEPTH)
    for name, value in (("worst window error", np.abs(means - 1).max()),
                        ("trend", means[-3:].mean() - means[1:4].mean()),
                        ("noise / rho g h", settled.std()),
                        ("peak speed / sqrt(gH)", out["peak_speed"] / np.sqrt(9.81 * DEPTH)),
                        ("late / middle max speed", speeds[4].mean() / speeds[2].mean())):
        record_property(name, round(float(value), 4))
    # every 1 s window near ρg(h − l0/2), no trend (the figures: docs/results/stability.md)
    assert np.all(np.abs(means - 1) < 0.03)
    assert abs(means[-3:].mean() - means[1:4].mean()) < 0.015
    # bounded pressure noise: the bottom row's mean, once settled
    assert settled.std() < 0.05
    # no growing circulation, which plain MPS (gradient_correction = 0) shows
    # (the figures: docs/results/stability.md); the peak last, as the surface
    # walls' expected failure is of it alone
    assert speeds[4].mean() < 1.3 * speeds[2].mean()
    assert out["peak_speed"] < 0.15 * np.sqrt(9.81 * DEPTH)


@pytest.mark.slow
@pytest.mark.parametrize("walls", ["particles", "surfaces"])
def test_hydrostatic_tank_3d_for_five_seconds(walls, record_property):
    out = run_still_water(3, 0.1, 0.6, 1.0, 0.004, 5.0, settle=0.5, walls=walls)
    record_property("bottom pressure error", round(out["error"], 4))
    record_property("peak speed / sqrt(gH)", round(out["peak_speed"] / np.sqrt(9.81 * 0.6), 4))
    assert out["lost"] == 0
    assert out["error"] < 0.05
    assert out["peak_speed"] < 0.5 * np.sqrt(9.81 * 0.6)
