"""The paper's Cases 1–4 (examples/caseN.toml) and their presets.

``paper`` is the scene file as it stands (SPEC §1). ``quick`` is coarser, shorter
and in a shorter channel, so that each Case runs in a few minutes on 2 cores
and still shows its behaviour: the bore reaches the blocks (x = 10 m) at about
1.1 s and the preset runs 1.5 s past that.
"""

from __future__ import annotations

import pathlib

from .scene import Scene, load_scene, override

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"
CASES = ("case1", "case2", "case3", "case4")

#: Block–block friction 0.16 / 0.12 with block–floor and block–wall kept at
#: 0.4 / 0.3: what PyBullet's product law gives for blocks at 0.4 on a floor at
#: 1.0 (SPEC §4), and a reading of the paper's Table 1, which gives friction
#: "between wall and block" only. Under it Case 4's upper blocks fall (F4).
LOW_INTERFACE_FRICTION = ["channel.static_friction=1.0", "channel.dynamic_friction=0.75",
                          "block.*.static_friction=0.16", "block.*.dynamic_friction=0.12"]

PRESETS = {
    "paper": [],
    "quick": ["numerics.spacing=0.125", "channel.length=16.0", "water.0.max=[16.0, 5.0, 0.1]",
              "scene.end_time=2.6", "output.every=0.1"],
}


def case_path(name: str) -> pathlib.Path:
    """The scene file of a Case."""
    return EXAMPLES / f"{name}.toml"


def resolve(name_or_path: str, preset: str = "paper", assignments=()) -> Scene:
    """A Case by name (case1..case4) or a scene file, with a preset and overrides."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset '{preset}'; choose one of {tuple(PRESETS)}")
    path = case_path(name_or_path) if name_or_path in CASES else pathlib.Path(name_or_path)
    if not path.exists():
        raise ValueError(f"no scene '{name_or_path}': not a Case ({', '.join(CASES)}) "
                         f"and no such file")
    scene = load_scene(path)
    changes = (PRESETS[preset] if name_or_path in CASES else []) + list(assignments)
    return override(scene, changes) if changes else scene
