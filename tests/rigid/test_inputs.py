"""Bad input raises ValueError naming the field; an engine stays unimported unless its
backend is asked for, and a missing one is named."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import rigid
from rigid import BoxSpec

from .engines import ALL

BAD_SPECS = [
    (dict(size=(0.0, 1.0, 1.0)), "size"), (dict(size=(1.0, -1.0, 1.0)), "size"),
    (dict(size=(1.0, 1.0)), "size"), (dict(density=0.0), "density"),
    (dict(mass=-5.0), "mass"), (dict(static_friction=-0.1), "static_friction"),
    (dict(static_friction=0.3, dynamic_friction=0.4), "dynamic_friction"),
    (dict(orientation=(0.0, 0.0, 0.0, 2.0)), "orientation"),
    (dict(center=(0.0, float("nan"), 0.0)), "center"),
]


@pytest.mark.parametrize("change,field", BAD_SPECS)
def test_bad_box_spec_is_named(change, field):
    spec = dict(size=(1.0, 1.0, 1.0), center=(0.0, 0.0, 0.0)) | change
    with pytest.raises(ValueError, match=f"'{field}'"):
        BoxSpec(**spec)


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("force,torque,field", [
    ((np.nan, 0, 0), (0, 0, 0), "force"), ((0, 0, 0), (0, np.inf, 0), "torque"),
    ((0, 0), (0, 0, 0), "force")])
def test_bad_wrench_is_named(name, force, torque, field):
    backend = rigid.make_backend(name)
    body = backend.add_box(BoxSpec(size=(1, 1, 1), center=(0, 0, 1)))
    with pytest.raises(ValueError, match=f"'{field}'"):
        backend.apply_wrench(body, force, torque)


def test_unknown_backend_and_bad_settings():
    with pytest.raises(ValueError, match="unknown rigid backend 'bullet'"):
        rigid.make_backend("bullet")
    with pytest.raises(ValueError, match="'substeps'"):
        rigid.make_backend("reference", substeps=0)
    with pytest.raises(ValueError, match="'dt'"):
        rigid.make_backend("reference", dt=-1.0)


@pytest.mark.parametrize("name", ALL)
def test_duplicate_names_are_refused(name):
    backend = rigid.make_backend(name)
    backend.add_box(BoxSpec(size=(1, 1, 1), center=(0, 0, 1), name="b0"))
    with pytest.raises(ValueError, match="'b0'"):
        backend.add_box(BoxSpec(size=(1, 1, 1), center=(3, 0, 1), name="b0"))


@pytest.mark.parametrize("name", ALL)
def test_each_backend_imports_only_its_own_engine(name):
    code = (f"import sys, rigid; b = rigid.make_backend({name!r}); "
            "b.add_box(rigid.BoxSpec(size=(1, 1, 1), center=(0, 0, 1))); b.step(); "
            "print(' '.join(e.package for e in rigid.REGISTRY.values() "
            "if e.package and e.package in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.split() == [p for p in [rigid.engine(name).package] if p]


def test_a_missing_engine_is_named_with_how_to_install_it(monkeypatch):
    monkeypatch.setitem(rigid.REGISTRY, "mujoco",
                        dataclasses.replace(rigid.engine("mujoco"), package="no_such_engine_pkg"))
    assert "no_such_engine_pkg" in rigid.unavailable("mujoco")
    with pytest.raises(ImportError, match=r"'mujoco' needs the no_such_engine_pkg package.*"
                                          r"\[mujoco\]"):
        rigid.make_backend("mujoco")
    assert rigid.unavailable("pybullet") is None and rigid.unavailable("reference") is None


def test_contact_stack_orients_supports_by_the_normal():
    up = np.array([0.0, 0.0, 1.0])
    contacts = [
        rigid.Contact("b0", "floor", np.zeros(3), up, 100.0, np.zeros(3), 0.0),
        rigid.Contact("b0", "b3", np.zeros(3), -up, 40.0, np.zeros(3), 0.2),
        rigid.Contact("b0", "b1", np.zeros(3), np.array([0.0, 1.0, 0.0]), 5.0, np.zeros(3),
                      0.0),
    ]
    stack = rigid.contact_stack(contacts)
    assert stack.supporters_of("b0") == ["floor"]
    assert stack.supporters_of("b3") == ["b0"]
    assert stack.load_on("b0") == 40.0 and stack.load_on("floor") == 100.0
    assert [c.body_b for c in stack.side] == ["b1"]
    assert stack.text().splitlines() == ["floor", "└── b0 (100.0 N)",
                                         "    └── b3 (40.0 N, slipping)", "side: b0 | b1 (5.0 N)"]
