"""The column-load comparison (cosim.studies.loads): clock alignment, peak, quasi-steady force."""

import numpy as np
import pytest

from cosim.studies.loads import compare, experiment, onset, yeh_petroff


def test_the_experiment_ships_with_the_package():
    ref = experiment()
    assert ref.shape[1] == 2 and ref.shape[0] > 300
    assert onset(ref[:, 0], ref[:, 1]) == pytest.approx(0.343, abs=0.01)
    assert ref[:, 1].max() == pytest.approx(33.1, abs=0.5)


def test_a_shifted_copy_of_the_experiment_compares_as_equal():
    """The experiment resampled every ms and started 0.2 s earlier: the shift
    found is the 0.2 s, and peak, quasi-steady force and impulse match to a few %."""
    ref = experiment()
    order = np.argsort(ref[:, 0], kind="stable")
    t = np.arange(0.0, 2.5, 0.001)
    force = np.interp(t + 0.2, ref[order, 0], ref[order, 1])
    out = compare(t, force)
    assert out["shift"] == pytest.approx(0.2, abs=0.01)  # the 10 ms mean moves the onset
    assert abs(out["peak_error"]) < 0.05 and abs(out["steady_error"]) < 0.03
    assert abs(out["impulse_error"]) < 0.03
    assert out["impulse_experiment"] == pytest.approx(13.39, abs=0.01)


def test_the_flume_scene():
    scene = yeh_petroff(0.02)
    assert scene.block[0].motion == "fixed" and scene.numerics.fixed_block_forces
    assert scene.water[1].max[2] == 0.02  # the film: one layer where 0.01 m is too thin
    assert yeh_petroff(0.01).water[1].max[2] == 0.01
