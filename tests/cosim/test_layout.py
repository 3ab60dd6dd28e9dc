"""The layering the package promises: fluid and rigid apart, each engine in its
own backend module, the scene schema at the bottom of cosim, the studies apart
from the core."""

import ast
import pathlib
import subprocess
import sys

RUN_AND_READ = """
import sys
import cosim
from cosim.cli import main
from cosim.cases import resolve
from cosim.scene import to_toml
scene = resolve('case2', 'quick', ['scene.end_time=0.01'])
open('s.toml', 'w').write(to_toml(scene))
assert main(['plan', 's.toml']) == 0
assert main(['run', 's.toml', '--out', 'r.h5', '--quiet']) == 0
run = cosim.open_run('r.h5')
run.frame(0.0); run.body('b0'); run.contacts(0.01)
print(sorted(m for m in sys.modules if m.startswith('cosim.studies')))
"""


def test_a_run_plan_and_read_never_import_the_studies(tmp_path):
    out = subprocess.run([sys.executable, "-c", RUN_AND_READ], capture_output=True, text=True,
                         check=True, cwd=tmp_path)
    assert out.stdout.strip().splitlines()[-1] == "[]"


ROOT = pathlib.Path(__file__).resolve().parents[2]


def _imports(path: pathlib.Path, top_level: bool) -> set[str]:
    """The modules a file imports (relative ones resolved), at module level only
    when ``top_level``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    nodes = tree.body if top_level else list(ast.walk(tree))
    found = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if not node.level:
                found.add(node.module)
                continue
            base = package.split(".")[:len(package.split(".")) - node.level + 1]
            if node.module:
                found.add(".".join(base + [node.module]))
            else:  # from . import a, b
                found |= {".".join(base + [a.name]) for a in node.names}
    return found


def _files(package: str):
    return sorted((ROOT / package).rglob("*.py"))


def test_the_packages_keep_their_layers():
    for path in _files("fluid"):
        assert not {m for m in _imports(path, False) if m.split(".")[0] in ("cosim", "rigid")}, path
    for path in _files("rigid"):
        assert not {m for m in _imports(path, False) if m.split(".")[0] in ("cosim", "fluid")}, path
    for path in _files("fluid") + _files("rigid") + _files("cosim"):
        engines = {m.split(".")[0] for m in _imports(path, False)} & {"pybullet", "mujoco"}
        assert engines <= {path.stem.removesuffix("_backend")}, path


def test_the_schema_is_the_bottom_and_the_core_never_loads_the_studies():
    assert not {m for m in _imports(ROOT / "cosim" / "schema.py", False)
                if m.startswith("cosim")}
    for path in _files("cosim"):
        if "studies" not in path.parts:
            assert not {m for m in _imports(path, True) if m.startswith("cosim.studies")}, path


#: cosim's core modules, each importing only modules after it (docs/architecture.md)
CORE_ORDER = ("cli", "cases", "run", "checkpoint", "plots", "output", "simulation", "estimate",
              "scene", "plan", "build", "friction", "world", "schema", "margins", "uplift")


def test_the_core_modules_import_in_one_direction():
    assert {p.stem for p in (ROOT / "cosim").glob("*.py")} == {"__init__", *CORE_ORDER}
    for k, name in enumerate(CORE_ORDER):
        imported = {m.split(".")[1] for m in _imports(ROOT / "cosim" / f"{name}.py", False)
                    if m.startswith("cosim.") and m.split(".")[1] in CORE_ORDER}
        assert imported <= set(CORE_ORDER[k + 1:]), (name, imported - set(CORE_ORDER[k + 1:]))
