"""The run file's schema (cosim.output's fields) drives the writer, the reader,
the XDMF index and the size estimate; files written before a field existed
stay readable."""

import math
import pathlib

import h5py
import numpy as np
import pytest

import cosim
from cosim.output import (BODY_FIELDS, CONTACT_FIELDS, CONTACT_MARGINS, FRAME_BYTES_PER_PARTICLE,
                          FRAME_FIELDS, xdmf_path)
from cosim.studies.validation import tank_with_block

DOCS = pathlib.Path(__file__).resolve().parents[2] / "docs" / "reference" / "run-file.md"


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "r.h5"
    cosim.run(tank_with_block(0.5, 0.25, end_time=0.02), out=str(out), progress=False)
    return out


def test_every_field_is_documented():
    layout = DOCS.read_text(encoding="utf-8")
    for field in FRAME_FIELDS + BODY_FIELDS + CONTACT_FIELDS + CONTACT_MARGINS:
        assert field.name in layout, field.name


def test_the_file_holds_the_schema(run_file):
    with h5py.File(run_file, "r") as f:
        frame = f["frames"]["000000"]
        n = frame["kind"].shape[0]
        assert [name for name in frame if name != "blocks"] == sorted(x.name for x in FRAME_FIELDS)
        assert sum(frame[x.name].dtype.itemsize * math.prod(frame[x.name].shape[1:])
                   for x in FRAME_FIELDS) == FRAME_BYTES_PER_PARTICLE
        for x in FRAME_FIELDS:
            assert frame[x.name].shape == (n, *x.shape) and frame[x.name].dtype == x.dtype
        body = f["bodies"]["b0"]
        for x in BODY_FIELDS:
            assert body[x.name].shape[1:] == x.shape and body[x.name].dtype == x.dtype
        for x in CONTACT_FIELDS + CONTACT_MARGINS:
            assert f["contacts"][x.name].dtype == x.dtype
    index = pathlib.Path(xdmf_path(str(run_file))).read_text()
    for x in FRAME_FIELDS:
        assert (f'Attribute Name="{x.name}"' in index) == (x.xdmf is not None)


def test_a_file_from_before_the_margins_reads_them_as_nan(run_file, tmp_path):
    old = tmp_path / "old.h5"
    old.write_bytes(run_file.read_bytes())
    with h5py.File(old, "a") as f:
        for x in BODY_FIELDS + CONTACT_MARGINS:
            if x.since is not None:
                for group in (f["bodies"]["b0"], f["contacts"]):
                    if x.name in group:
                        del group[x.name]
    new, before = cosim.open_run(run_file), cosim.open_run(old)
    body, body_before = new.body("b0"), before.body("b0")
    assert np.array_equal(body.position, body_before.position)
    assert np.isnan(body_before.tipping).all() and body_before.tipping.shape == body.tipping.shape
    assert np.isnan(body_before.lift_off).all()
    tipping, lift_off = before.margins(0.02)["b0"]
    assert np.isnan(tipping).all() and tipping.shape == (4,) and math.isnan(lift_off)
    assert all(math.isnan(u) for u in before.utilisation(0.02))
    assert len(before.utilisation(0.02)) == len(new.utilisation(0.02)) > 0


def test_a_run_is_readable_while_it_runs(tmp_path):
    """Readers in another process, while the run writes: every read succeeds
    and sees whole steps and frames, the command line's readers too, and the
    XDMF index names only frames the file holds."""
    import subprocess
    import sys
    import time
    import xml.etree.ElementTree as ElementTree

    from cosim.cli import main
    from cosim.scene import to_toml
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=3.0), ["output.every=0.01"])
    (tmp_path / "s.toml").write_text(to_toml(scene))
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", "s.toml", "--out", "r.h5",
                             "--quiet"], cwd=tmp_path, stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not (tmp_path / "r.h5.xdmf").exists():
            time.sleep(0.05)
        reads, last = 0, -1.0
        until = time.time() + 4.0
        while time.time() < until and proc.poll() is None:
            run = cosim.open_run(tmp_path / "r.h5")
            frame = run.frame(run.times[-1])
            body = run.body("b0")
            assert frame.position.shape[0] == frame.kind.shape[0] > 0
            assert body.time.shape[0] == body.tipping.shape[0] == body.position.shape[0]
            if body.time.size == 0:  # frame 0 is written before the first step
                continue
            assert body.time[-1] >= last and run.contacts(body.time[-1])
            assert len(run.utilisation(body.time[-1])) == len(run.contacts(body.time[-1]))
            last = body.time[-1]
            reads += 1
        assert proc.poll() is None and reads >= 10, (reads, proc.stderr)
        assert main(["contacts", str(tmp_path / "r.h5"), "--time", "0.02"]) == 0
        assert main(["plot", str(tmp_path / "r.h5"), "--time", "0.02"]) == 0
        index = ElementTree.parse(tmp_path / "r.h5.xdmf")
        keys = {g.get("Name") for g in index.iter("Grid") if g.get("GridType") == "Uniform"
                and g.find("Topology").get("TopologyType") == "Polyvertex"}
        with h5py.File(tmp_path / "r.h5", "r", locking=False) as f:
            assert keys and keys <= set(f["frames"])
    finally:
        proc.kill()
        proc.wait(timeout=60)


def test_the_steps_kept_in_memory_are_written_whole_and_in_order(tmp_path, monkeypatch):
    """The writer keeps step rows in memory (cosim.output.PENDING_STEPS): a run
    whose rows are written three steps at a time holds the same histories and
    contacts as one whose rows are written every step, and a checkpoint is
    accepted only once every step before it is in the file."""
    import cosim.output as output

    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.05),
                           ["output.checkpoint_every=0.02"])
    accepted = []
    real = output.RunWriter.accept_checkpoints.__wrapped__.__wrapped__

    def accept(writer, hashes):
        real(writer, hashes)
        accepted.append((len(writer._pending), writer.file["bodies"]["b0"]["time"][-1]))

    monkeypatch.setattr(output.RunWriter, "accept_checkpoints",
                        output._as_os_error(output._writing(accept)))
    files = {}
    for every in (1, 3):
        monkeypatch.setattr(output, "PENDING_STEPS", every)
        files[every] = cosim.run(scene, out=str(tmp_path / f"{every}.h5"), progress=False).path
    assert cosim.open_run(files[1]).body("b0").time.size == 25
    with h5py.File(files[1], "r", locking=False) as one, \
            h5py.File(files[3], "r", locking=False) as three:
        tables = [f"bodies/b0/{f.name}" for f in BODY_FIELDS] + [
            f"contacts/{f.name}" for f in CONTACT_FIELDS + CONTACT_MARGINS] + [
            "contacts/time", "contacts/offset"]
        for table in tables:
            a, b = one[table][()], three[table][()]
            assert a.shape == b.shape and a.shape[0] > 0, table
            assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), table
    # checkpoints at 0.02 and 0.04 s and at the end, every step before each written
    assert all(pending == 0 for pending, _ in accepted)
    assert sorted({round(float(t), 3) for _, t in accepted}) == [0.02, 0.04, 0.05]
