"""Slow validations: each Case's quick preset end to end (SPEC §1, F1–F4).

Run with ``pytest -m slow``; each Case takes a few minutes on 2 cores.
"""

import numpy as np
import pytest

import cosim
from cosim.cases import resolve
from fluid import Kind


def run_quick(case, tmp_path):
    summary = cosim.run(resolve(case, "quick"), out=str(tmp_path / f"{case}.h5"),
                        progress=False)
    assert not summary.interrupted
    assert summary.inside_blocks == 0
    return summary, cosim.open_run(summary.path)


def upstream_level(frame, x_lo, x_hi):
    """Mean free-surface height (m) of the fluid between x_lo and x_hi."""
    f = frame.kind == Kind.FLUID
    x = frame.position[:, 0]
    tops = [frame.position[f & (np.abs(x - c) < 0.1), 2].max()
            for c in np.arange(x_lo, x_hi, 0.2) if np.any(f & (np.abs(x - c) < 0.1))]
    return float(np.mean(tops))


@pytest.mark.slow
def test_case1_backwater_and_side_jets(tmp_path):
    summary, run = run_quick("case1", tmp_path)
    end = run.frame(run.times[-1])
    # F1: water stands higher just upstream of the fixed block than beside it
    assert upstream_level(end, 9.0, 9.9) > 1.1 * upstream_level(end, 6.0, 7.0)
    f = end.kind == Kind.FLUID
    behind = f & (end.position[:, 0] > 10.6) & (end.position[:, 0] < 11.5)
    speed = np.linalg.norm(end.velocity, axis=1)
    centre = behind & (np.abs(end.position[:, 1] - 2.45) < 0.5)
    sides = behind & ((end.position[:, 1] < 1.2) | (end.position[:, 1] > 3.7))
    assert speed[sides].mean() > 1.3 * speed[centre].mean()


@pytest.mark.slow
def test_case2_block_moves_downstream(tmp_path):
    summary, run = run_quick("case2", tmp_path)
    b = run.body("b0")
    assert b.position[-1, 0] - b.position[0, 0] > 0.3
    assert np.all(np.isfinite(b.position))


@pytest.mark.slow
def test_case3_blocks_move(tmp_path):
    summary, run = run_quick("case3", tmp_path)
    for name in ("b0", "b1", "b2"):
        assert run.body(name).position[-1, 0] > 10.25 + 0.3


@pytest.mark.slow
def test_case4_stacks_move_and_stay_numerically_sound(tmp_path):
    summary, run = run_quick("case4", tmp_path)
    for name in run.body_names:
        b = run.body(name)
        assert np.all(np.isfinite(b.position)) and b.position[-1, 0] > 10.25 + 0.3
