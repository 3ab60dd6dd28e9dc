"""The documentation builds strictly, its snippets run, and what it promises holds.

- The Sphinx site (docs/) builds with every warning an error, nitpicky: a
  broken link, a missing reference or a docstring Sphinx cannot read fails.
- Every ``python`` and ``bash`` block of the README and docs/ runs, in order,
  one namespace and one temporary folder per page. A block after
  ``<!-- file: NAME -->`` is written to NAME instead (a scene file a later
  block reads); a block after ``<!-- not run: WHY -->`` is skipped, and WHY
  must say why.
- Every ``docs/…`` path the code, the tests or the README cite exists.
- The scene-key reference lists exactly the schema's keys, with their types
  and defaults, and the loader refuses each value it says is refused.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import re
import subprocess
import sys
import textwrap

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted([ROOT / "README.md"] + [p for p in DOCS.rglob("*.md") if "_build" not in p.parts])
BLOCK = re.compile(r"(?:<!--\s*(?P<marker>file|not run):\s*(?P<arg>[^>]*?)\s*-->\s*\n)?"
                   r"^(?P<indent>[ ]*)(?P<fence>```+)(?P<lang>[\w-]*)[^\n]*\n(?P<body>.*?)"
                   r"^(?P=indent)(?P=fence)\s*$", re.M | re.S)
RUN_LANGS = ("python", "bash")


@dataclasses.dataclass
class Block:
    """One fenced code block of a page: its language, text, marker and line."""

    lang: str
    body: str
    marker: str | None
    arg: str
    line: int


def blocks(page: pathlib.Path) -> list[Block]:
    """The fenced blocks of a Markdown page, in order."""
    text = page.read_text(encoding="utf-8")
    return [Block(m["lang"], textwrap.dedent(m["body"]), m["marker"], m["arg"] or "",
                  text.count("\n", 0, m.start("fence")) + 1) for m in BLOCK.finditer(text)]


def _runnable(page) -> bool:
    return any(b.lang in RUN_LANGS or b.marker == "file" for b in blocks(page))


def _label(page) -> str:
    return str(page.relative_to(ROOT))


@pytest.mark.parametrize("page", [p for p in PAGES if _runnable(p)], ids=_label)
def test_the_snippets_of_a_page_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__snippet__"}
    env = dict(os.environ, PATH=f"{pathlib.Path(sys.executable).parent}{os.pathsep}"
               f"{os.environ.get('PATH', '')}", MPLBACKEND="Agg")
    for b in blocks(page):
        where = f"{_label(page)}:{b.line}"
        if b.marker == "not run":
            assert len(b.arg.split()) >= 3, f"{where}: say why the block is not run"
            continue
        if b.marker == "file":
            (tmp_path / b.arg).write_text(b.body, encoding="utf-8")
            continue
        if b.lang == "python":
            exec(compile(b.body, where, "exec"), namespace)
        elif b.lang == "bash":
            done = subprocess.run(["bash", "-euo", "pipefail", "-c", b.body], cwd=tmp_path,
                                  env=env, capture_output=True, text=True, timeout=600)
            assert done.returncode == 0, f"{where} failed:\n{done.stdout}\n{done.stderr}"


def test_no_snippet_is_left_unmarked():
    """A shell or Python block in another spelling (sh, console, py) would never run."""
    odd = [f"{_label(p)}:{b.line} ({b.lang})" for p in PAGES for b in blocks(p)
           if b.lang in ("sh", "shell", "console", "py", "python3", "pycon") and not b.marker]
    assert not odd, odd


def test_the_site_builds_without_a_warning(tmp_path):
    done = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-n", "-q",
                           "-b", "html", str(DOCS), str(tmp_path / "html")],
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-4000:]
    assert (tmp_path / "html" / "reference" / "api.html").exists()


CITED = re.compile(r"docs/[\w/.-]+?\.(?:md|png|json)")


def test_every_cited_docs_path_exists():
    sources = [p for d in ("cosim", "fluid", "rigid", "tests", "benchmarks", "examples")
               for p in (ROOT / d).rglob("*") if p.suffix in (".py", ".toml")]
    missing = sorted({f"{_label(p)}: {m}" for p in sources + [ROOT / "README.md"]
                      for m in CITED.findall(p.read_text(encoding="utf-8"))
                      if not (ROOT / m).exists()})
    assert not missing, missing


ROW = re.compile(r"^\| `(?P<key>[a-z_]+\.[a-z_]+)` \| (?P<type>[^|]+) \| (?P<default>[^|]+) \|"
                 r"(?:[^|]*\|){3} `(?P<refused>[^`]+)` \|$", re.M)
TYPES = {"float": "float", "int": "int", "bool": "bool", "str": "string", "Vector": "3 floats",
         "Pair": "2 names"}
#: a small scene with one of every table, which every refused value breaks in one key
BASE = {"scene": {"dimension": 2, "end_time": 0.1}, "numerics": {"spacing": 0.05},
        "channel": {"length": 3.0, "height": 1.0},
        "water": [{"min": [0.0, 0.0, 0.0], "max": [0.6, 1.0, 0.5]}],
        "inflow": {"x": 0.0, "depth": 0.4, "velocity": 1.0},
        "block": [{"name": "cube", "size": [0.2, 1.0, 0.2], "center": [1.5, 0.5, 0.1]}],
        "friction": [{"pair": ["block", "floor"], "static": 0.4, "dynamic": 0.3}]}


def _documented_keys() -> dict:
    text = (DOCS / "reference" / "scene.md").read_text(encoding="utf-8")
    return {m["key"]: m for m in ROW.finditer(text)}


def _schema_keys() -> dict:
    """``table.key`` → (type, default) of every key a scene file may set."""
    import fluid
    from cosim import schema
    out = {}
    tables = {"scene": schema.SceneInfo, "fluid": schema.FluidProps, "channel": schema.Channel,
              "water": schema.Water, "inflow": schema.InflowSpec, "block": schema.Block,
              "friction": schema.Friction, "rigid": schema.RigidSpec, "output": schema.OutputSpec}
    for table, cls in tables.items():
        for f in dataclasses.fields(cls):
            out[f"{table}.{f.name}"] = (TYPES[f.type], f.default)
    for f in dataclasses.fields(schema.Numerics):
        if f.name != "fluid":
            out[f"numerics.{f.name}"] = (TYPES[f.type], f.default)
    settings = {f.name: f for f in dataclasses.fields(fluid.Settings)}
    for name in schema.NUMERIC_KEYS:
        default = settings[name].default
        kind = {bool: "bool", int: "int", str: "string"}.get(type(default), "float")
        out[f"numerics.{name}"] = (kind, default)
    return out


def _toml_value(text: str):
    import tomllib
    return tomllib.loads(f"v = {text}")["v"]


def test_the_scene_reference_lists_every_key_with_its_type_and_default():
    documented, schema = _documented_keys(), _schema_keys()
    assert sorted(documented) == sorted(schema)
    for key, (kind, default) in schema.items():
        row = documented[key]
        assert row["type"].strip() == kind, key
        shown = row["default"].strip()
        if default is dataclasses.MISSING:
            assert shown == "—", key
        elif default is None:
            assert shown == "none", key
        else:
            value = _toml_value(shown.strip("`"))
            expected = list(default) if isinstance(default, tuple) else default
            assert value == expected, (key, shown, default)


def test_the_scene_reference_refuses_what_it_says_it_refuses():
    from cosim.scene import SceneError, scene_from_dict
    from cosim.schema import assign
    scene_from_dict(BASE)  # the base itself is sound
    for key, row in _documented_keys().items():
        table, name = key.split(".")
        target = f"{table}.0.{name}" if isinstance(BASE.get(table), list) else key
        data = assign(copy_of(BASE), [f"{target}={row['refused']}"])
        with pytest.raises(SceneError) as err:
            scene_from_dict(data)
        named = f"{table}[0]" if isinstance(BASE.get(table), list) else key
        assert str(err.value).startswith(named), (key, str(err.value))


def copy_of(data: dict) -> dict:
    import copy
    return copy.deepcopy(data)


#: "measured" and, within a few words on its line, a number with a unit
MEASURED = re.compile(r"\bmeasured\b[^;\n]{0,40}?[−+-]?\d[\d.,]*\s?"
                      r"(?:%|m/s|kPa|kN|ms|s\b|m\b|min\b|×|MB|B\b|ρ|l0)", re.I)


def _comments_and_docstrings(path: pathlib.Path):
    """(line, text) of every comment and docstring of a Python file."""
    import ast
    import io
    import tokenize
    source = path.read_text(encoding="utf-8")
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            yield tok.start[0], tok.string
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = ast.get_docstring(node, clean=False)
            if doc:
                yield node.body[0].lineno, doc


def test_code_comments_and_docstrings_state_no_measured_figures():
    """Measured numbers live on the results pages, once; code points there."""
    found = [f"{_label(p)}:{line}: {MEASURED.search(text)[0]!r}"
             for d in ("cosim", "fluid", "rigid", "tests")
             for p in sorted((ROOT / d).rglob("*.py"))
             for line, text in _comments_and_docstrings(p) if MEASURED.search(text)]
    assert not found, "\n".join(found)
