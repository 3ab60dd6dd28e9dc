"""Sphinx configuration of the cosim-mps documentation.

Built strictly: ``sphinx-build -W --keep-going -n -b html docs docs/_build``
(tests/test_docs.py runs it), so a broken link, a missing reference or any
warning fails the build.
"""

import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "docs" / "_ext"))

project = "cosim-mps"
author = "the cosim-mps authors"
copyright = "2026, " + author
release = version = "0.1.0"

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon",
              "sphinx.ext.mathjax", "cosim_docs"]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build", "results/accuracy_cost_notes.md"]  # the notes are the study's input
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
suppress_warnings = []

nitpicky = True
# Types of other packages: no inventory is fetched (the build runs offline).
nitpick_ignore_regex = [(r"py:.*", r"(numpy|np|scipy|h5py|collections\.abc|typing|pathlib"
                         r"|argparse|concurrent|distributed|matplotlib|enum)(\..*)?")]
autodoc_typehints = "description"
autodoc_member_order = "bysource"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True

html_theme = "furo"
html_title = "cosim-mps"
