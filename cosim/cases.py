"""The paper's Cases 1–4 and their presets (docs/explanation/cases.md).

The scene files ship with the package (``cosim/scenes/caseN.toml``; the
``examples/`` folder links to them), so :func:`case` works from any directory.
``paper`` is the scene file as it stands. ``quick`` is coarser, shorter and in
a shorter channel, so that each Case runs in a few minutes on 2 cores and still
shows its behaviour: the bore reaches the blocks (x = 10 m) at about 1.1 s and
the preset runs 1.5 s past that. It writes ``caseN_quick.h5``, not the paper
run's file. Presets belong to the Cases: a scene file takes ``--set`` instead.
"""

from __future__ import annotations

import pathlib

from .scene import Scene, SceneError, load_scene, override

SCENES = pathlib.Path(__file__).resolve().parent / "scenes"
CASES = ("case1", "case2", "case3", "case4")

#: the overrides each preset applies to a Case. At the quick preset's spacing the
#: paper's 0.1 m film is one particle layer, 0.125 m deep: the preset says so
#: (a water box thinner than the spacing is refused), and the film carries 25 %
#: more water than the paper's.
PRESETS = {
    "paper": [],
    "quick": ["numerics.spacing=0.125", "channel.length=16.0",
              "water.0.max=[16.0, 5.0, 0.125]", "scene.end_time=2.6", "output.every=0.1"],
}


def case_path(name: str) -> pathlib.Path:
    """The scene file of a Case."""
    return SCENES / f"{name}.toml"


def case(name: str, preset: str = "paper", assignments=()) -> Scene:
    """A Case (``case1`` … ``case4``) with a preset and ``--set``-style overrides.

    >>> scene = case("case2", preset="quick")
    """
    if name not in CASES:
        raise SceneError(f"no Case '{name}': choose one of {', '.join(CASES)}")
    if preset not in PRESETS:
        raise SceneError(f"unknown preset '{preset}': choose one of {', '.join(PRESETS)}")
    changes = list(PRESETS[preset])
    if preset != "paper":
        changes.append(f'output.path="{name}_{preset}.h5"')
    changes += list(assignments)
    scene = load_scene(case_path(name))
    return override(scene, changes) if changes else scene


def resolve(name_or_path: str, preset: str | None = None, assignments=()) -> Scene:
    """A Case by name (with ``preset``, default ``paper``) or a scene file (which
    takes no preset: its overrides are ``assignments``)."""
    if name_or_path in CASES:
        return case(name_or_path, preset or "paper", assignments)
    if preset is not None:
        raise SceneError(f"--preset {preset}: presets belong to the Cases ({', '.join(CASES)}); "
                         f"give a scene file its changes with --set")
    path = pathlib.Path(name_or_path)
    if path.is_dir():
        raise SceneError(f"{name_or_path} is a directory, not a scene file")
    if not path.exists():
        raise SceneError(f"no scene '{name_or_path}': not a Case ({', '.join(CASES)}) "
                         f"and no such file")
    scene = load_scene(path)
    return override(scene, list(assignments)) if assignments else scene
