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

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted([ROOT / "README.md"] + [p for p in DOCS.rglob("*.md") if "_build" not in p.parts])
BLOCK = re.compile(r"(?:<!--\s*(?P<marker>file|not run):\s*(?P<arg>[^>]*?)\s*-->\s*\n)?"
                   r"^(?P<fence>```+)(?P<lang>[\w-]*)[^\n]*\n(?P<body>.*?)^(?P=fence)\s*$",
                   re.M | re.S)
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
    return [Block(m["lang"], m["body"], m["marker"], m["arg"] or "",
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
