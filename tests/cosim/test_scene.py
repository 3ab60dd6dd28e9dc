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


@pytest.mark.parametrize("case", CASES)
def test_cases_load_with_both_presets(case):
    paper = resolve(case, "paper")
    quick = resolve(case, "quick")
    assert paper.settings.spacing == 0.1 and paper.info.end_time == 5.5
    assert quick.channel.length < paper.channel.length
    blocks = {"case1": 1, "case2": 1, "case3": 3, "case4": 6}[case]
    assert len(paper.block) == blocks
