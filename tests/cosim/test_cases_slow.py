"""Slow validations: each Case's quick preset end to end (docs/explanation/cases.md, F1–F4), and the
column load against Yeh & Petroff (docs/results/f4.md, docs/results/loads.md).

Run with ``pytest -m slow``; each Case takes a few minutes on 2 cores.
"""

import numpy as np
import pytest

import cosim
import rigid
from cosim.cases import resolve
from cosim.studies.findings import LOW_INTERFACE_FRICTION, stack_outcome
from fluid import Kind
from tests.conftest import PINNED_THREADS


#: the quick presets' 1 m bore front runs at about U + 2√(gh) = 8.8 m/s
FRONT_SPEED = 2.5 + 2 * np.sqrt(9.81 * 1.0)


def run_quick(case, tmp_path, changes=()):
    """Run a Case's quick preset, checking every step: no fluid inside a block,
    no fluid far faster than the bore front, non-negative pressure, blocks never
    sunk into the floor."""
    worst = {"inside": 0, "speed": 0.0, "min_pressure": 0.0, "lowest": np.inf}

    def check(sim, report):
        s = sim.state
        worst["inside"] = max(worst["inside"], sim.particles_inside_blocks())
        speed = np.linalg.norm(s.velocity[s.kind == Kind.FLUID], axis=1).max()
        worst["speed"] = max(worst["speed"], speed)
        worst["min_pressure"] = min(worst["min_pressure"], s.pressure.min())
        worst["lowest"] = min(worst["lowest"], sim.frames.center[:, 2].min())

    summary = cosim.run(resolve(case, "quick", changes), out=str(tmp_path / f"{case}.h5"),
                        progress=False, callback=check)
    assert not summary.interrupted
    assert worst["inside"] == 0
    assert worst["speed"] < 1.25 * FRONT_SPEED
    assert worst["min_pressure"] >= 0.0
    assert worst["lowest"] > 0.25 - 0.01  # 0.5 m blocks: centre 0.25 m above the floor
    return summary, cosim.open_run(summary.path)


def water_level(frame, x_lo, x_hi, y_lo, y_hi):
    """Mean over x slabs of the highest FLUID particle (m) in a plan-view rectangle."""
    f = frame.kind == Kind.FLUID
    p = frame.position
    inside = f & (p[:, 1] > y_lo) & (p[:, 1] < y_hi)
    tops = [p[inside & (np.abs(p[:, 0] - x) < 0.07), 2].max()
            for x in np.arange(x_lo, x_hi, 0.125)
            if np.any(inside & (np.abs(p[:, 0] - x) < 0.07))]
    return float(np.mean(tops))


@pytest.mark.slow
def test_case1_backwater_and_side_jets(tmp_path, record_property):
    summary, run = run_quick("case1", tmp_path)
    end = run.frame(run.times[-1])
    # F1: water stands higher in front of the fixed block (y 1.7–3.2) than beside it
    front, beside = water_level(end, 9.3, 9.95, 1.7, 3.2), water_level(end, 9.3, 9.95, 0.0, 1.5)
    record_property("water level in front m", round(front, 3))
    record_property("water level beside m", round(beside, 3))
    assert front > 1.1 * beside
    # …and behind it the flow is slow on the centre line, fast along the side walls
    f = end.kind == Kind.FLUID
    behind = f & (end.position[:, 0] > 10.6) & (end.position[:, 0] < 11.6)
    speed = np.linalg.norm(end.velocity, axis=1)
    centre = behind & (np.abs(end.position[:, 1] - 2.45) < 0.5)
    sides = behind & ((end.position[:, 1] < 1.2) | (end.position[:, 1] > 3.7))
    record_property("speed behind, sides m/s", round(float(speed[sides].mean()), 3))
    record_property("speed behind, centre m/s", round(float(speed[centre].mean()), 3))
    assert speed[sides].mean() > 1.3 * speed[centre].mean()


@pytest.mark.slow
def test_case2_block_moves_downstream(tmp_path, record_property):
    summary, run = run_quick("case2", tmp_path)
    b = run.body("b0")
    record_property("displacement m", round(float(b.position[-1, 0] - b.position[0, 0]), 3))
    assert b.position[-1, 0] - b.position[0, 0] > 0.3
    assert np.all(np.isfinite(b.position))


#: a measured miss of the experimental, non-default surface walls (the
#: test's one assertion), kept so that it runs and strict so that it reports
#: the day it is mended. It is no round-off: over three starts the gap is
#: +5.1 % with half-spreads under 1 %, so it is marked on any thread count
SURFACES_CASE2_XFAIL = pytest.mark.xfail(
    strict=True, raises=AssertionError,
    reason="surface walls (numerics.walls = 'surfaces', experimental, not the default "
    "while a check of docs/results/validation.md is unmet): on "
    f"{PINNED_THREADS} Numba threads the block slides "
    "1.769 m against the particle walls' 1.699 m (+4.1 %), outside the 2 %; over three "
    "starts +5.1 %, with the block's late slide 8 % faster in a current 4.5 % faster over the "
    "surface floor. What is met instead: the gap is the current's, which the free bore puts "
    "nearer the exact one over the surface floor, and in Case 4 it closes with the spacing "
    "(+3.5 % at 0.125 m, +2.6 % at 0.1 m; docs/results/validation.md)")


@pytest.mark.slow
@SURFACES_CASE2_XFAIL
def test_case2_with_surface_walls_slides_as_with_particle_walls(tmp_path, pinned_threads,
                                                                record_property):
    """The block's slide at 2.6 s within 2 % of the particle walls' (the figures:
    docs/results/validation.md, walls without particles)."""
    slides = {}
    for walls in ("particles", "surfaces"):
        folder = tmp_path / walls
        folder.mkdir()
        summary, run = run_quick("case2", folder, [f'numerics.walls="{walls}"'])
        b = run.body("b0")
        slides[walls] = float(b.position[-1, 0] - b.position[0, 0])
        record_property(f"{walls} displacement m", round(slides[walls], 3))
    assert slides["surfaces"] == pytest.approx(slides["particles"], rel=0.02)


@pytest.mark.slow
def test_case3_blocks_move(tmp_path, record_property):
    summary, run = run_quick("case3", tmp_path)
    for name in ("b0", "b1", "b2"):
        b = run.body(name)
        record_property(f"{name} displacement m",
                        round(float(b.position[-1, 0] - b.position[0, 0]), 3))
        assert b.position[-1, 0] > 10.25 + 0.3


def largest_yaw(body) -> float:
    """Degrees: the largest turn about the vertical over a body's history."""
    x, y, z, w = body.orientation.T
    return float(np.degrees(np.abs(np.arctan2(2 * (w * z + x * y),
                                              1 - 2 * (y * y + z * z)))).max())


@pytest.mark.slow
@pytest.mark.skipif(rigid.unavailable("mujoco") is not None,
                    reason=rigid.unavailable("mujoco") or "")
def test_case3_under_both_engines(tmp_path, record_property):
    """The engines agree on how far Case 3's blocks go and differ on how much
    they turn while sliding: MuJoCo's Coulomb friction lets them, PyBullet's
    holds them (the figures: docs/results/f4.md, F3; docs/results/engines.md)."""
    runs = {}
    for engine in ("pybullet", "mujoco"):
        (tmp_path / engine).mkdir()
        runs[engine] = run_quick("case3", tmp_path / engine, [f'rigid.backend="{engine}"'])[1]
    for name in ("b0", "b1", "b2"):
        moved = {e: float(r.body(name).position[-1, 0] - r.body(name).position[0, 0])
                 for e, r in runs.items()}
        yaw = {e: largest_yaw(r.body(name)) for e, r in runs.items()}
        record_property(f"{name} displacement pybullet / mujoco m",
                        f"{moved['pybullet']:.3f} / {moved['mujoco']:.3f}")
        record_property(f"{name} largest yaw pybullet / mujoco deg",
                        f"{yaw['pybullet']:.2f} / {yaw['mujoco']:.2f}")
        assert moved["mujoco"] == pytest.approx(moved["pybullet"], rel=0.04)
        assert yaw["pybullet"] < 0.5
        assert yaw["mujoco"] > 1.0


@pytest.mark.slow
@pytest.mark.parametrize("walls", ["particles", "surfaces"])
def test_case4_stacks_move_and_stay_numerically_sound(walls, tmp_path, record_property):
    summary, run = run_quick("case4", tmp_path, [f'numerics.walls="{walls}"'])
    for name in run.body_names:
        b = run.body(name)
        record_property(f"{name} displacement m",
                        round(float(b.position[-1, 0] - b.position[0, 0]), 3))
        assert np.all(np.isfinite(b.position)) and b.position[-1, 0] > 10.25 + 0.3
    # at the end the floor carries the six blocks: more than a third of their dry
    # weight (the water lifts them by ρ/ρs = 43 % when submerged), never more than it
    weight = 6 * 2300.0 * 9.81 * 0.5 * 1.5 * 0.5
    floor = rigid.contact_stack(run.contacts(run.times[-1])).load_on("floor")
    record_property("end floor load / dry weight", round(floor / weight, 3))
    assert 0.3 * weight < floor < 1.05 * weight
    # F4 at the Cases' friction: the upper blocks stay, and their margins say
    # how close they came (docs/results/f4.md)
    for upper in stack_outcome(run)["uppers"]:
        for key in ("min_tipping", "min_lift_off", "max_utilisation"):
            record_property(f"{upper['name']} {key}", round(upper[key], 3))
        assert not upper["fell"] and upper["min_tipping"] > 1.0 and upper["min_lift_off"] > 1.0


@pytest.mark.slow
def test_case4_upper_blocks_fall_in_front_with_a_slippery_interface(tmp_path, record_property):
    """F4 under LOW_INTERFACE_FRICTION (block–block 0.16 / 0.12 by [[friction]];
    every other pair stays 0.4 / 0.3), in a 22 m channel run to 4.4 s: in the quick preset's
    16 m channel the bore reflected by the end wall comes back to the stacks
    before they fall. The upper blocks must pass their bases' front edges,
    fall and land in front of them (when and where: docs/results/f4.md). With the
    Cases' 0.4 / 0.3 on every pair they stay on their bases (docs/reference/scene.md)."""
    summary, run = run_quick("case4", tmp_path,
                             LOW_INTERFACE_FRICTION + ["scene.end_time=4.4", "channel.length=22.0",
                                                       "water.0.max=[22.0, 5.0, 0.125]"])
    for upper, base in (("b3", "b0"), ("b4", "b1"), ("b5", "b2")):
        u, b = run.body(upper), run.body(base)
        ahead = u.position[:, 0] - b.position[:, 0]
        fell = np.flatnonzero(u.position[:, 2] < 0.6)
        if fell.size:
            record_property(f"{upper} falls at s", round(float(u.time[fell[0]]), 3))
        record_property(f"{upper} lands ahead of {base} m", round(float(ahead[-1]), 3))
        assert fell.size and 2.0 < u.time[fell[0]] < 4.4  # it fell, and when
        assert u.position[-1, 2] < 0.5  # …down to the floor
        assert ahead[-1] > 0.5  # …in front of its base
        assert b.position[-1, 2] == pytest.approx(0.25, abs=0.02)  # the base stays upright
    for upper in stack_outcome(run)["uppers"]:  # the interface let go before it fell
        record_property(f"{upper['name']} max utilisation", round(upper["max_utilisation"], 3))
        assert upper["fell"] and upper["max_utilisation"] > 0.99


@pytest.mark.slow
def test_the_readme_python_example_runs_from_any_directory(tmp_path, record_property):
    """The README's Python block, as written, in a folder of its own."""
    import pathlib
    import re
    import subprocess
    import sys
    import time
    readme = (pathlib.Path(__file__).resolve().parents[2] / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    started = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], cwd=tmp_path, check=True,
                   capture_output=True, text=True)
    seconds = time.perf_counter() - started
    record_property("seconds", round(seconds, 1))
    run = cosim.open_run(tmp_path / "case2.h5")
    # the end time the README's override asks for, not one written here again
    end_time = float(re.search(r"scene\.end_time=([0-9.]+)", code).group(1))
    assert run.complete and run.scene.info.end_time == end_time
    assert run.body("b0").time[-1] == pytest.approx(end_time)


@pytest.mark.slow
def test_f2_the_wake_of_the_moving_block_is_faster(tmp_path, record_property):
    """F2: the water behind Case 2's moving block runs faster than behind
    Case 1's fixed one at the same times; beside the blocks the gap speeds agree within 10 %
    (docs/results/f4.md)."""
    from cosim.studies.findings import flow_speeds
    _, fixed = run_quick("case1", tmp_path)
    _, moving = run_quick("case2", tmp_path)
    for t in (1.8, 2.2, 2.6):
        a, b = flow_speeds(fixed, "b0", t), flow_speeds(moving, "b0", t)
        record_property(f"wake m/s at {t} s fixed, moving", (round(a["wake"], 2),
                                                             round(b["wake"], 2)))
        record_property(f"gap m/s at {t} s fixed, moving", (round(a["gap"], 2),
                                                            round(b["gap"], 2)))
        assert b["wake"] > 1.15 * a["wake"]
        assert b["gap"] == pytest.approx(a["gap"], rel=0.1)


@pytest.mark.slow
def test_column_load_against_yeh_and_petroff(tmp_path, record_property):
    """The bore on a square column at l0 = 0.014 m: peak within 20 %
    and quasi-steady force within 15 % of the experiment once the clocks are
    aligned at the onset (the figures: docs/results/loads.md)."""
    from cosim.studies.loads import compare, yeh_petroff
    summary = cosim.run(yeh_petroff(0.014), out=str(tmp_path / "yp.h5"), progress=False)
    body = cosim.open_run(summary.path).body("column")
    out = compare(body.time, body.force[:, 0])
    for key in ("shift", "peak_error", "steady_error"):
        record_property(key, round(out[key], 4))
    assert abs(out["peak_error"]) < 0.20 and abs(out["steady_error"]) < 0.15
    assert 0.0 < out["shift"] < 0.2
