"""Sphinx directives that write reference pages from the code itself.

``{cosim-cli}`` prints the ``cosim`` command's help and each subcommand's,
from the argument parser the command runs (:func:`cosim.cli.build_parser`),
so the CLI reference cannot drift from the command.

The package's attribute comments read "what it is: more" in plain words;
napoleon would take "what it is" for a type, so it reads the Google
sections (Args, Returns, Attributes) of every other docstring only
(:func:`_napoleon_but_attributes`).
"""

from __future__ import annotations

import os

from docutils import nodes
from sphinx.util.docutils import SphinxDirective


def _help_texts() -> list[tuple[str, str]]:
    """(title, help text) of ``cosim`` and of each of its subcommands."""
    from cosim.cli import build_parser
    os.environ["COLUMNS"] = "92"  # argparse wraps at the terminal's width
    parser = build_parser()
    texts = [("cosim", parser.format_help())]
    for action in parser._subparsers._group_actions:
        for name, sub in action.choices.items():
            texts.append((f"cosim {name}", sub.format_help()))
    return texts


class CliHelp(SphinxDirective):
    """The help of the ``cosim`` command and its subcommands, one section each."""

    def run(self) -> list[nodes.Node]:
        out = []
        for title, text in _help_texts():
            section = nodes.section(ids=[nodes.make_id(title)])
            section += nodes.title(text=title)
            section += nodes.literal_block(text, text, language="text")
            out.append(section)
        return out


def _napoleon_but_attributes(app, what, name, obj, options, lines) -> None:
    """Napoleon's docstring handler, for what is not an attribute, a property or data."""
    from sphinx.ext.napoleon import _process_docstring
    if what not in ("attribute", "data", "property"):
        _process_docstring(app, what, name, obj, options, lines)


def setup(app):
    app.add_directive("cosim-cli", CliHelp)
    from sphinx.ext.napoleon import _process_docstring
    for listener in list(app.events.listeners["autodoc-process-docstring"]):
        if listener.handler is _process_docstring:
            app.disconnect(listener.id)
    app.connect("autodoc-process-docstring", _napoleon_but_attributes)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
