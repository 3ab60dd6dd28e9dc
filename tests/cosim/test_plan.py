"""The effect plan: only what a scene calls for is built, and pybullet stays away."""

import math
import subprocess
import sys
from dataclasses import replace

import pytest

from cosim import Simulation
from cosim.cases import resolve
from cosim.cli import main
from cosim.plan import (DryFaceUplift, FluidAdvance, LightBodyWarning, RigidAdvance,
                        light_body_limit, light_body_warnings, make_plan)
from cosim.scene import scene_from_dict
from cosim.studies.validation import tank_with_block


def on(plan):
    return {s.name for s in plan.stages if s.on}


def test_plan_of_each_case():
    assert on(make_plan(resolve("case1"))) == {"fluid-3d", "viscosity", "dormancy", "inflow",
                                               "fixed-blocks"}
    for case in ("case2", "case3", "case4"):
        assert on(make_plan(resolve(case))) == {"fluid-3d", "viscosity", "dormancy", "inflow",
                                               "body-forces", "uplift", "rigid-pybullet",
                                               "pair-friction", "kinetic-friction"}
    off = resolve("case4", "paper", ["numerics.dormancy=false"])
    assert "dormancy" not in on(make_plan(off))


def test_plan_of_a_dry_scene_and_of_a_fluid_only_scene():
    dry = scene_from_dict({"scene": {"dimension": 3, "end_time": 1.0},
                           "block": [{"name": "b0", "size": [0.5, 1.5, 0.5],
                                      "center": [10.25, 2.45, 0.25]}]})
    assert on(make_plan(dry)) == {"rigid-pybullet", "kinetic-friction"}
    wet = scene_from_dict({"scene": {"dimension": 2, "end_time": 1.0},
                           "fluid": {"viscosity": 0.0},
                           "water": [{"min": [0, 0, 0], "max": [1.0, 1.0, 0.5]}]})
    assert on(make_plan(wet)) == {"fluid-2d"}


def test_the_plan_yields_the_coupling_stages_a_step_runs():
    assert make_plan(resolve("case1")).coupling == (FluidAdvance(moving_bodies=False),)
    assert make_plan(resolve("case4", "quick", ['rigid.backend="reference"',
                                                "rigid.substeps=2"])).coupling == (
        FluidAdvance(moving_bodies=True), DryFaceUplift(), RigidAdvance("reference", 2))
    no_uplift = make_plan(resolve("case2", "quick", ["numerics.uplift=false"]))
    assert no_uplift.coupling == (FluidAdvance(True), RigidAdvance("pybullet", 1))
    dry = scene_from_dict({"scene": {"dimension": 3, "end_time": 1.0},
                           "block": [{"name": "b0", "size": [0.5, 1.5, 0.5],
                                      "center": [10.25, 2.45, 0.25]}]})
    assert make_plan(dry).coupling == (RigidAdvance("pybullet", 1),)


def test_observers_see_every_step_after_the_margins():
    class Seen:
        def __init__(self):
            self.reports = []

        def observe(self, sim, report):
            self.reports.append((report.time, report.blocks["b0"].lift_off))

    sim = Simulation(tank_with_block(0.5, 0.25, end_time=0.02))
    seen = Seen()
    sim.observers.append(seen)
    reports = [sim.step() for _ in range(3)]
    assert [t for t, _ in seen.reports] == [r.time for r in reports]
    assert all(math.isfinite(m) for _, m in seen.reports)
    assert reports[-1].blocks["b0"].lift_off == sim.records(reports[-1].contacts)["b0"].lift_off


def test_equal_friction_needs_no_kinetic_correction():
    scene = resolve("case2", "paper", ["channel.dynamic_friction=0.4",
                                       "block.b0.dynamic_friction=0.4"])
    assert "kinetic-friction" not in on(make_plan(scene))
    assert "rigid-pybullet" in on(make_plan(scene))


def test_the_mujoco_plan_names_its_engine_and_its_kinetic_friction():
    """MuJoCo's sliding friction lifts a box, so the backend gives every sliding
    pair its μd N — μs = μd included; the reference backend never needs it."""
    for equal in ([], ["channel.dynamic_friction=0.4", "block.b0.dynamic_friction=0.4"]):
        plan = make_plan(resolve("case2", "paper", ['rigid.backend="mujoco"', *equal]))
        assert {"rigid-mujoco", "kinetic-friction"} <= on(plan)
        assert "rigid-pybullet" not in on(plan)
    plan = make_plan(resolve("case2", "paper", ['rigid.backend="reference"']))
    assert "kinetic-friction" not in on(plan) and "rigid-reference" in on(plan)


def test_running_case1_never_imports_pybullet(tmp_path):
    code = ("import sys, cosim; from cosim.cases import resolve; "
            "s = resolve('case1', 'quick', ['scene.end_time=0.01']); "
            "cosim.run(s, progress=False); print('pybullet' in sys.modules)")
    # the preset writes its output.path (case1_quick.h5) in the working directory
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=tmp_path)
    assert (tmp_path / "case1_quick.h5").exists()
    assert out.stdout.strip().splitlines()[-1] == "False"


def test_a_stage_name_the_plan_does_not_have_is_an_error():
    plan = make_plan(resolve("case1", "quick"))
    assert plan.has("fixed-blocks") and plan.fluid and not plan.rigid
    with pytest.raises(ValueError, match="no stage 'rigid-pybulet'"):
        plan.has("rigid-pybulet")


def light_box(density, dt):
    """The box of docs/results/stability.md, Light bodies, at a coupling step ``dt`` (s)."""
    box = tank_with_block(1.0, 1.35, density=density, height=0.3, size=0.6)
    return replace(box, numerics=replace(box.numerics, dt=dt))


def test_the_light_body_limits_follow_the_measured_table():
    assert light_body_limit(2.3, 1) == math.inf
    assert light_body_limit(0.3, 1) == light_body_limit(0.6, 2) == 0.004
    assert light_body_limit(0.3, 4) == light_body_limit(0.3, 8) == 0.008
    assert light_body_limit(0.2, 1) == 0.004 and light_body_limit(0.2, 4) == 0.002
    assert light_body_limit(0.1, 1) == 0.002 and light_body_limit(0.1, 4) is None
    assert light_body_limit(0.05, 1) is None


def test_a_light_block_past_its_measured_step_is_warned_about():
    """The Cases' blocks (2300 kg/m³) and a box of 300 at 2 ms are not; the box
    at 16 ms (docs/results/stability.md: it flies, with no error) and a box of 50 at any
    step are, naming the block and the longest stable step measured."""
    assert all(light_body_warnings(resolve(c, "paper")) == [] for c in ("case2", "case4"))
    assert light_body_warnings(light_box(300.0, 0.002)) == []
    fast = light_box(300.0, 0.016)
    (line,) = light_body_warnings(fast)
    assert "block 'b0' (300 kg/m³, 0.30 of the water's)" in line
    assert "numerics.dt = 0.016 s with 1 rigid substep(s)" in line
    assert "the longest step measured stable for it is 0.004 s" in line
    (line,) = light_body_warnings(light_box(50.0, 0.002))
    assert "no step measured was stable" in line
    dry = replace(fast, water=())
    assert light_body_warnings(dry) == []


def test_a_light_block_warns_when_built_and_in_cosim_plan(capsys):
    fast = light_box(300.0, 0.016)
    with pytest.warns(LightBodyWarning, match="block 'b0'"):
        Simulation(fast)
    assert main(["plan", "case2", "--preset", "quick", "--set", "block.b0.density=300"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [line for line in err if line.startswith("cosim: warning: block 'b0' (300")]
    assert len(err) == 1 and "numerics.dt = 0.005 s" in err[0]


def test_cosim_run_prints_a_light_block_warning_as_one_line(tmp_path, capsys):
    """Only the package's own warning gets the one-line form; the run then stops
    at once (end time one step)."""
    args = ["run", "case2", "--preset", "quick", "--quiet", "--out", str(tmp_path / "r.h5"),
            "--set", "block.b0.density=300", "--set", "scene.end_time=0.005"]
    assert main(args) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert [line for line in err if "warning" in line] == [
        line for line in err if line.startswith("cosim: warning: block 'b0' (300")]
    assert len([line for line in err if "warning" in line]) == 1
