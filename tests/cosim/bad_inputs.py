"""The catalogue of bad inputs a user can give the ``cosim`` command.

Each entry runs the command in a folder that already holds a finished run
(``done.h5`` with its ``.xdmf`` and checkpoint), a scene file (``s.toml``: the
2D tank with one block) and an earlier study report (``study/``); it must end
with one line on stderr that contains the expected text, the expected exit
status, no traceback, and every file of the folder byte-identical.

``tests/cosim/test_bad_inputs.py`` checks them; ``python -m tests.cosim.bad_inputs``
prints the table of docs/results/reliability.md (what the user sees, measured).
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import sys
from dataclasses import dataclass

#: the scene file of the folder
SCENE = "s.toml"


@dataclass(frozen=True)
class BadInput:
    """One mistake: what the user typed and what they must see."""

    what: str
    argv: tuple[str, ...]
    expect: str
    status: int = 2
    scene_edit: tuple[str, str] | None = None  # (old, new) text in s.toml before the run


def _set(*changes):
    return ("run", SCENE, "--quiet", "--out", "new.h5", *[a for c in changes
                                                           for a in ("--set", c)])


CATALOGUE = [
    # the files a run writes and resumes
    BadInput("run over a finished run", ("run", SCENE, "--out", "done.h5", "--quiet"),
             "done.h5 exists (from an earlier run): pass --overwrite"),
    BadInput("resume a run that is complete", ("run", "--resume", "done.h5", "--quiet"),
             "already reaches t = 0.01 s: nothing to resume"),
    BadInput("resume with --out", ("run", "--resume", "done.h5", "--out", "x.h5"),
             "--out x.h5 with --resume"),
    BadInput("resume with a scene", ("run", SCENE, "--resume", "done.h5"),
             "takes no scene"),
    BadInput("resume changing the physics",
             ("run", "--resume", "done.h5", "--set", "scene.end_time=0.02",
              "--set", "numerics.spacing=0.1"), "cannot change numerics.spacing"),
    BadInput("resume a file that does not exist", ("run", "--resume", "missing.h5"),
             "no run file missing.h5"),
    BadInput("resume a file that is not a run", ("run", "--resume", SCENE),
             "s.toml: not a readable run file"),
    BadInput("resume with another run's checkpoint", ("run", "--resume", "other.h5", "--set",
                                                      "scene.end_time=0.02"),
             "other.h5.ckpt: damaged, truncated or not this run's checkpoint"),
    BadInput("output in a missing folder", ("run", SCENE, "--out", "nowhere/r.h5"),
             "no directory nowhere"),
    BadInput("output is a folder", ("run", SCENE, "--out", "study"), "study is a directory"),
    BadInput("scene is a folder", ("run", "study"), "study is a directory, not a scene file"),
    BadInput("scene file missing", ("run", "nothing.toml"), "no scene 'nothing.toml'"),
    BadInput("scene file not TOML", ("run", "done.h5.xdmf"), "not valid TOML"),
    BadInput("scene file not text", ("run", "done.h5"), "not a scene file (not UTF-8 text)"),
    BadInput("run with neither scene nor --resume", ("run",), "run needs a scene"),
    BadInput("a preset with a scene file", ("run", SCENE, "--preset", "quick"),
             "presets belong to the Cases"),
    BadInput("an unknown preset", ("run", "case2", "--preset", "fast"),
             "invalid choice: 'fast'"),
    BadInput("an unknown backend", ("run", "case2", "--backend", "havok"),
             "invalid choice: 'havok'"),
    # memory
    BadInput("a spacing that cannot fit in memory",
             ("run", "case4", "--preset", "quick", "--set", "numerics.spacing=0.002"),
             "numerics.spacing: 0.002 m needs ≈"),
    # scene values
    BadInput("an unknown key", _set("numerics.beta=0.9"), "numerics.beta: unknown key"),
    BadInput("an unknown table", _set("colour.red=1"), "colour: unknown table"),
    BadInput("a --set without =", ("run", SCENE, "--set", "numerics.spacing"),
             "expected key=value"),
    BadInput("a --set of an unknown block", _set("block.b9.density=1"), "no block 'b9'"),
    BadInput("a word where a number goes", _set("numerics.spacing=fine"),
             "numerics.spacing: must be a number"),
    BadInput("dimension 4", _set("scene.dimension=4"), "scene.dimension: must be 2 or 3"),
    BadInput("end time 0", _set("scene.end_time=0"), "scene.end_time: must be > 0"),
    BadInput("dt longer than the end time", _set("numerics.dt=2.0"),
             "numerics.dt: 2.0 s is longer than scene.end_time"),
    BadInput("Courant number 0", _set("numerics.courant=0"), "numerics.courant: must be"),
    BadInput("Courant number above 1", _set("numerics.courant=1.5"),
             "numerics.courant: must lie in (0, 1]"),
    BadInput("negative spacing", _set("numerics.spacing=-0.1"), "numerics.spacing: must be"),
    BadInput("negative viscosity", _set("fluid.viscosity=-1"), "fluid.viscosity: must be"),
    BadInput("a water box thinner than the spacing", _set("water.0.max=[3.0, 1.0, 0.02]"),
             "water[0]: 0.02 m thick on axis z, thinner than numerics.spacing"),
    BadInput("a water box that yields no particle",
             _set("water.0.min=[1.3, 0.0, 0.1]", "water.0.max=[1.7, 1.0, 0.45]"),
             "water[0]: yields no fluid particle"),
    BadInput("water outside the channel", _set("water.0.max=[3.0, 1.0, 3.0]"),
             "water[0]: outside the channel"),
    BadInput("an inflow plane outside the channel",
             ("plan", "case2", "--preset", "quick", "--set", "inflow.x=17.0"),
             "inflow.x: 17.0 m is outside the channel"),
    BadInput("an inflow deeper than the walls",
             ("plan", "case2", "--preset", "quick", "--set", "inflow.depth=2.5"),
             "inflow.depth: 2.5 m is deeper than the channel walls"),
    BadInput("a block outside the channel", _set("block.b0.center=[2.9, 0.0, 0.25]"),
             "block[0].center: the block leaves the channel"),
    BadInput("a block too small for the spacing", _set("block.b0.size=[0.1, 1.0, 0.5]"),
             "block[0].size: 0.1 m is fewer than 3 particles across"),
    BadInput("a block of density 0", _set("block.b0.density=0"), "block[0].density: must be a finite number > 0"),
    BadInput("an unknown motion", _set('block.b0.motion="floating"'),
             "block[0].motion: must be 'dynamic' or 'fixed'"),
    BadInput("dynamic friction above static", _set("block.b0.dynamic_friction=0.5"),
             "block[0].dynamic_friction: 0.5 exceeds static_friction"),
    BadInput("negative friction", _set("channel.static_friction=-0.1"),
             "channel.static_friction: must be a finite number >= 0"),
    BadInput("an unknown rigid backend", _set('rigid.backend="havok"'), "rigid.backend: must be one of"),
    BadInput("zero rigid substeps", _set("rigid.substeps=0"), "rigid.substeps: must be 1 to"),
    BadInput("an empty scene file", ("run", "empty.toml", "--quiet", "--out", "new.h5"),
             "scene: nothing to simulate: no [[water]], no [inflow] and no dynamic [[block]]"),
    BadInput("an end time no step count holds", _set("scene.end_time=1e308"),
             "scene.end_time: scene.end_time = 1e+308 s at numerics.dt = 0.002 s takes more"),
    BadInput("a spacing no particle count holds", _set("numerics.spacing=1e-300"),
             "numerics.spacing: 1e-300 m fills the channel with more than the 1e+12"),
    BadInput("a channel longer than any", _set("channel.length=1e308"),
             "channel.length: 1e+308 m is longer than"),
    BadInput("water faster than any", _set("water.0.velocity=[1e308, 0.0, 0.0]"),
             "water[0].velocity: 1e+308 m/s needs more than 1e+06 Courant substeps"),
    BadInput("a block denser than any", _set("block.b0.density=1e308"),
             "block[0].density: 1e+308 kg/m³ is denser than"),
    BadInput("more rigid substeps than an engine counts", _set("rigid.substeps=100000000000000000000"),
             "rigid.substeps: must be 1 to 10000"),
    BadInput("more CG iterations than a counter holds",
             _set("numerics.max_iterations=100000000000000000000"),
             "numerics.max_iterations: must be an integer from 1 to 10^9"),
    BadInput("a frame interval of 0", _set("output.every=0"), "output.every: must be > 0"),
    BadInput("two blocks with one name", ("run", SCENE, "--quiet", "--out", "new.h5"),
             "block[1].name: 'b0' used twice",
             scene_edit=("[rigid]", '[[block]]\nname = "b0"\nsize = [0.5, 1.0, 0.5]\n'
                                    'center = [0.5, 0.0, 0.25]\n\n[rigid]')),
    # reading runs
    BadInput("contacts at a time that is not a number", ("contacts", "done.h5", "--time", "nan"),
             "must be a finite number of seconds"),
    BadInput("a plot at a time outside the run", ("plot", "done.h5", "--time", "3"),
             "time 3.0 s is outside the run's frames"),
    BadInput("contacts of a file that is not a run", ("contacts", SCENE, "--time", "0"),
             "s.toml: not a readable run file"),
    # the study
    BadInput("a study over an earlier report", ("study", "--from-rows",
                                                "study/accuracy_cost.json", "--out", "study"),
             "study/accuracy_cost.md exists (an earlier study): pass --overwrite"),
    BadInput("study rows that are not JSON", ("study", "--from-rows", SCENE, "--out", "s2"),
             "s.toml: not a study's rows (not JSON"),
    BadInput("study notes that do not exist", ("study", "--notes", "none.md"),
             "--notes none.md: no such file"),
    BadInput("a simulation that blows up",
             _set("numerics.courant=1.0", "numerics.dt=0.02", "water.0.velocity=[20.0, 0.0, 0.0]",
                  "scene.end_time=0.5"),
             "the simulation failed: fluid leaked through a closed wall", status=1),
]


def prepare(folder: str) -> None:
    """The folder every entry runs in: a finished run, a second run whose
    checkpoint is done.h5's, a scene file, an empty file, a study report."""
    import cosim
    from cosim.scene import to_toml
    from cosim.studies import accuracy_cost as study
    from cosim.studies.validation import tank_with_block
    scene = tank_with_block(0.5, 0.25, end_time=0.01)
    with open(os.path.join(folder, SCENE), "w") as fh:
        fh.write(to_toml(scene))
    open(os.path.join(folder, "empty.toml"), "w").close()
    for name in ("done.h5", "other.h5"):
        cosim.run(scene, out=os.path.join(folder, name), progress=False)
    shutil.copy(os.path.join(folder, "done.h5.ckpt"), os.path.join(folder, "other.h5.ckpt"))
    job = study.Job("still_water", (("spacing", 0.1),))
    rows = [study.Row(job, "ok", error=0.01, cost=1.0, particles=10, seconds=1.0)]
    os.makedirs(os.path.join(folder, "study"))
    study.write_report(rows, os.path.join(folder, "study", "accuracy_cost.md"), "header")


def snapshot(folder: str) -> dict:
    """Every file under ``folder`` → its bytes."""
    out = {}
    for root, _, files in os.walk(folder):
        for name in files:
            path = os.path.join(root, name)
            with open(path, "rb") as fh:
                out[os.path.relpath(path, folder)] = fh.read()
    return out


def attempt(entry: BadInput, folder: str) -> tuple[int, str]:
    """Run one entry in ``folder`` (the working directory); (status, stderr)."""
    from cosim.cli import main
    if entry.scene_edit is not None:
        path = os.path.join(folder, SCENE)
        with open(path) as fh:
            text = fh.read()
        with open(path, "w") as fh:
            fh.write(text.replace(*entry.scene_edit))
    err = io.StringIO()
    here = os.getcwd()
    os.chdir(folder)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                status = main(list(entry.argv))
            except SystemExit as stop:  # argparse's own errors
                status = stop.code
    finally:
        os.chdir(here)
    return status, err.getvalue()


def _shown(stderr: str) -> str:
    """The line the user sees, as the table shows it."""
    return stderr.strip().replace("|", "\\|")


def table() -> str:
    """The Markdown table of docs/results/reliability.md, measured now."""
    import tempfile
    rows = ["| # | mistake | command | exit | what the user sees | files kept |",
            "|---|---|---|---|---|---|"]
    for k, entry in enumerate(CATALOGUE, 1):
        with tempfile.TemporaryDirectory() as folder:
            prepare(folder)
            before = snapshot(folder)
            status, stderr = attempt(entry, folder)
            kept = all(snapshot(folder).get(name) == data for name, data in before.items()
                       if not (entry.scene_edit and name == SCENE))
        command = "cosim " + " ".join(entry.argv)
        rows.append(f"| {k} | {entry.what} | `{command}` | {status} | "
                    f"{_shown(stderr)} | {'yes' if kept else 'NO'} |")
    return "\n".join(rows)


if __name__ == "__main__":
    sys.stdout.write(table() + "\n")
