"""The current that meets the blocks, read from a run file
(cosim.studies.findings.approach_flow)."""

import numpy as np
import pytest

import cosim
from cosim.scene import scene_from_dict
from cosim.studies.findings import APPROACH_BAND, approach_flow

G = 9.81


def current_on_block(block_x, depth=0.4, speed=1.0):
    """A 2D channel 3 m long: water ``depth`` deep moving at ``speed`` from x = 0
    to 0.1 m short of a fixed 0.3 m block centred at ``block_x``."""
    return scene_from_dict({
        "scene": {"name": "current", "dimension": 2, "end_time": 0.02},
        "numerics": {"spacing": 0.05, "dt": 0.002},
        "channel": {"length": 3.0, "width": 1.0, "height": 1.0},
        "water": [{"min": [0, 0, 0], "max": [block_x - 0.25, 1.0, depth],
                   "velocity": [speed, 0, 0]}],
        "block": [{"name": "b0", "size": [0.3, 1.0, 0.3], "center": [block_x, 0.0, 0.15],
                   "motion": "fixed"}],
        "output": {"every": 0.01},
    })


@pytest.fixture(scope="module", params=[2.75, 1.65], ids=["inside", "cut"])
def run(request, tmp_path_factory):
    """The current's run file: its box x = 0.6–2.1 m, or cut at the channel's
    start to x = 0–0.95 m."""
    out = tmp_path_factory.mktemp("current") / "current.h5"
    cosim.run(current_on_block(request.param), out=str(out), progress=False)
    return cosim.open_run(out)


def test_a_uniform_current_reads_its_depth_speed_and_flux(run):
    flow = approach_flow(run, 0.0, 0.02)
    assert flow["frames"] == 3
    assert flow["depth"] == pytest.approx(0.4, rel=1e-9)
    assert flow["velocity"] == pytest.approx(1.0, abs=0.02)
    assert flow["flux"] == pytest.approx(0.4 * 1.0 + 0.5 * G * 0.4 ** 2, rel=0.02)
    wet = flow["heights"] < 0.4 - 1e-9
    assert np.allclose(flow["heights"][:4], APPROACH_BAND * np.arange(4))
    # (the cut box reaches the upstream end wall, which starts to stop the water)
    assert np.allclose(flow["profile"][wet], 1.0, atol=0.03)
    assert np.isnan(flow["profile"][~wet]).all()


def test_no_frame_in_the_window_is_an_error(run):
    with pytest.raises(ValueError, match="no frame between 5 and 6 s"):
        approach_flow(run, 5.0, 6.0)
