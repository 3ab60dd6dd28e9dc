"""The scene contract: every validation error names its key; overrides; TOML round trip."""

import pytest

from cosim.cases import CASES, resolve
from cosim.scene import SceneError, load_scene, override, scene_from_dict, to_toml


def base():
    return {
        "scene": {"name": "s", "dimension": 3, "end_time": 1.0},
        "numerics": {"spacing": 0.1},
        "channel": {"length": 20.0, "width": 5.0, "height": 2.0},
        "water": [{"min": [0, 0, 0], "max": [5.0, 5.0, 1.0]}],
        "block": [{"name": "b0", "size": [0.5, 1.5, 0.5], "center": [10.25, 2.45, 0.25]},
                  {"name": "b1", "size": [0.5, 1.5, 0.5], "center": [10.25, 0.85, 0.25]}],
    }


def broken(path, value):
    data = base()
    target = data
    *head, last = path
    for key in head:
        target = target[key]
    target[last] = value
    return data


ERRORS = [
    (broken(["scene", "colour"], "red"), "scene.colour"),
    (broken(["numerics", "spacing"], "fine"), "numerics.spacing"),
    (broken(["numerics", "beta"], 0.9), "numerics.beta"),
    (broken(["scene", "end_time"], 0.0), "scene.end_time"),
    (broken(["scene", "dimension"], 4), "scene.dimension"),
    (broken(["block", 0, "center"], [19.9, 2.45, 0.25]), r"block\[0\].center"),
    (broken(["block", 1, "center"], [10.25, 2.0, 0.25]), r"block\[1\]: overlaps block\[0\]"),
    (broken(["block", 0, "size"], [0.5, -1.5, 0.5]), r"block\[0\].size"),
    (broken(["block", 0, "size"], [0.2, 1.5, 0.5]), r"block\[0\].size.*fewer than 3"),
    (broken(["block", 0, "density"], 0.0), r"block\[0\].density"),
    (broken(["block", 0, "dynamic_friction"], 0.5), r"block\[0\].dynamic_friction"),
    (broken(["block", 0, "motion"], "floating"), r"block\[0\].motion"),
    (broken(["water", 0, "max"], [5.0, 5.0, 3.0]), r"water\[0\]: outside the channel"),
    (broken(["channel", "dynamic_friction"], 0.9), "channel.dynamic_friction"),
    (broken(["rigid"], {"backend": "havok"}), "rigid.backend"),
    (broken(["colour"], {}), "colour: unknown table"),
    (broken(["friction"], [{"pair": ["block", "sand"], "static": 0.4, "dynamic": 0.3}]),
     r"friction\[0\].pair: 'sand' is neither a kind"),
    (broken(["friction"], [{"pair": ["block"], "static": 0.4, "dynamic": 0.3}]),
     r"friction\[0\].pair: must be two names"),
    (broken(["friction"], [{"pair": ["floor", "wall"], "static": 0.4, "dynamic": 0.3}]),
     r"friction\[0\].pair: floor and wall are fixed"),
    (broken(["friction"], [{"pair": ["b0", "b0"], "static": 0.4, "dynamic": 0.3}]),
     r"friction\[0\].pair: pairs block 'b0' with itself"),
    (broken(["friction"], [{"pair": ["block", "floor"], "static": 0.3, "dynamic": 0.4}]),
     r"friction\[0\].dynamic: 0.4 exceeds static 0.3"),
    (broken(["friction"], [{"pair": ["block", "floor"], "static": -0.1, "dynamic": 0.0}]),
     r"friction\[0\].static: must be a finite number >= 0"),
    (broken(["friction"], [{"pair": ["block", "floor"], "static": 0.4}]),
     r"friction\[0\].dynamic: required"),
    (broken(["friction"], [{"pair": ["block", "floor"], "static": 0.4, "dynamic": 0.3},
                           {"pair": ["floor", "block"], "static": 0.5, "dynamic": 0.3}]),
     r"friction\[1\].pair: the same pair as friction\[0\]"),
    (broken(["friction"], [{"pair": ["b0", "block"], "static": 0.4, "dynamic": 0.3},
                           {"pair": ["b1", "block"], "static": 0.5, "dynamic": 0.3}]),
     r"friction\[1\].pair: sets b0–b1 as friction\[0\] does"),
    (broken(["block", 0, "name"], "floor"), r"block\[0\].name: 'floor' is the name of"),
    (broken(["numerics", "fixed_blocks"], "boxes"), "numerics.fixed_blocks: must be one of"),
    (broken(["numerics", "fixed_blocks"], "surfaces"),
     'numerics.fixed_blocks: "surfaces" needs numerics.walls = "surfaces"'),
]


@pytest.mark.parametrize("data,key", ERRORS)
def test_validation_error_names_the_key(data, key):
    with pytest.raises(SceneError, match=key):
        scene_from_dict(data)


def test_override_and_toml_round_trip(tmp_path):
    scene = scene_from_dict(base())
    changed = override(scene, ["numerics.spacing=0.125", "block.b1.density=500",
                               "scene.name=other"])
    assert changed.settings.spacing == 0.125 and changed.block[1].density == 500.0
    path = tmp_path / "s.toml"
    path.write_text(to_toml(changed))
    assert load_scene(path) == changed
    with pytest.raises(SceneError, match="block.b9"):
        override(scene, ["block.b9.density=1"])
    every = override(scene, ["block.*.static_friction=0.16", "block.*.dynamic_friction=0.12"])
    assert len(every.block) > 1
    assert all((b.static_friction, b.dynamic_friction) == (0.16, 0.12) for b in every.block)
    with pytest.raises(SceneError, match="dynamic_friction"):  # 0.5 exceeds μs = 0.4
        override(scene, ["block.*.dynamic_friction=0.5"])


def test_friction_table_takes_the_most_specific_entry():
    from cosim.friction import friction_table
    data = base()
    data["friction"] = [{"pair": ["block", "block"], "static": 0.25, "dynamic": 0.2},
                        {"pair": ["wall", "block"], "static": 0.1, "dynamic": 0.1},
                        {"pair": ["b1", "floor"], "static": 0.6, "dynamic": 0.5}]
    table = friction_table(scene_from_dict(data))
    pair = lambda a, b: table[frozenset((a, b))]  # noqa: E731
    assert (pair("b0", "b1").static, pair("b0", "b1").source) == (0.25, "friction[0]")
    assert (pair("b0", "wall_y0").static, pair("b1", "end_wall").dynamic) == (0.1, 0.1)
    assert (pair("b1", "floor").static, pair("b1", "floor").source) == (0.6, "friction[2]")
    assert pair("b0", "floor").source == "default" and pair("b0", "floor").static == 0.4
    assert frozenset(("floor", "wall_y0")) not in table
    by_name = dict(data, friction=data["friction"] + [{"pair": ["b0", "b1"], "static": 0.05,
                                                       "dynamic": 0.05}])
    assert friction_table(scene_from_dict(by_name))[frozenset(("b0", "b1"))].static == 0.05
    changed = override(scene_from_dict(data), ["friction.0.static=0.3"])
    assert changed.friction[0].static == 0.3


@pytest.mark.parametrize("case", CASES)
def test_cases_load_with_both_presets(case):
    paper = resolve(case, "paper")
    quick = resolve(case, "quick")
    assert paper.settings.spacing == 0.1 and paper.info.end_time == 5.5
    assert quick.channel.length < paper.channel.length
    blocks = {"case1": 1, "case2": 1, "case3": 3, "case4": 6}[case]
    assert len(paper.block) == blocks


def test_a_case_with_its_interface_changed_builds_its_rigid_world():
    """Case 4 with block–block 0.16 / 0.12 by [[friction]]: PyBullet gets every
    pair exactly (blocks 0.4, floor and walls 1.0); one interface alone cannot
    be given, and the run says so in one line before any work."""
    import subprocess
    import sys

    import pybullet

    from cosim.build import rigid_world
    backend, handles = rigid_world(resolve("case4", "paper", ["friction.0.static=0.16",
                                                              "friction.0.dynamic=0.12"]))
    lateral = {name: pybullet.getDynamicsInfo(b, -1, physicsClientId=backend._c)[1]
               for b, name in backend._names.items()}
    assert lateral["b0"] * lateral["b3"] == pytest.approx(0.16, rel=1e-9)
    assert lateral["b0"] * lateral["floor"] == pytest.approx(0.4, rel=1e-9)
    assert lateral["b5"] * lateral["wall_y1"] == pytest.approx(0.4, rel=1e-9)
    done = subprocess.run([sys.executable, "-m", "cosim.cli", "run", "case4", "--preset", "quick",
                           "--out", "never.h5", "--set", 'friction.0.pair=["b0", "b3"]',
                           "--set", "friction.0.static=0.2", "--set", "friction.0.dynamic=0.1"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    errors = [line for line in done.stderr.splitlines() if line.startswith("cosim: error")]
    assert len(errors) == 1 and "[[friction]]: cannot be given in pybullet" in errors[0]
    assert "'b0'" in done.stderr or "'b3'" in done.stderr
