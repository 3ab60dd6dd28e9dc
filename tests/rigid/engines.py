"""Backends as pytest parameters: one whose engine is not installed is skipped
with the reason (rigid.unavailable), never dropped silently."""

import pytest

import rigid


def backend_param(name, *values, id=None, marks=()):
    """``pytest.param(name, *values)``, skipped where the engine of ``name`` is
    missing; ``marks`` are added."""
    why = rigid.unavailable(name)
    skip = pytest.mark.skipif(why is not None, reason=why or "")
    extra = marks if isinstance(marks, (tuple, list)) else (marks,)
    return pytest.param(name, *values, id=id, marks=(skip, *extra))


def names_with(feature):
    """Names of the backends declaring ``feature`` (one that cannot be made here
    is kept, to be skipped)."""
    return [name for name in rigid.backends()
            if rigid.unavailable(name) or feature in rigid.make_backend(name).features]


def backends_with(feature):
    """:func:`names_with` as parameters."""
    return [backend_param(name) for name in names_with(feature)]


ALL = [backend_param(name) for name in rigid.backends()]
