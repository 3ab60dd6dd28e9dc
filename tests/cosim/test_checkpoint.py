"""Checkpoints are data only and verified before use (cosim.checkpoint): damage,
truncation, forgery, another engine's state, or a file from before checksums
are refused in one line naming the file, and every file stays byte-identical."""

import os
import pickle
import random

import h5py
import numpy as np
import pytest

import cosim
from cosim import checkpoint
from cosim.cli import main
from cosim.output import CHECKPOINT_HASHES
from cosim.run import checkpoint_path, run_files
from cosim.studies.validation import tank_with_block


def _bytes(paths):
    return {p: open(p, "rb").read() for p in paths if os.path.exists(p)}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A tiny 2D run (a tank with one block, 0.1 s) and its checkpoint's bytes."""
    out = str(tmp_path_factory.mktemp("ckpt") / "r.h5")
    cosim.run(tank_with_block(0.5, 0.25, end_time=0.1), out=out, progress=False)
    with open(checkpoint_path(out), "rb") as fh:
        return out, fh.read()


def _refused(out, capsys, expect):
    """Resuming ``out`` ends with one line containing ``expect`` and changes no file."""
    before = _bytes(run_files(out))
    assert main(["run", "--resume", out, "--set", "scene.end_time=0.12", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert expect in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert checkpoint_path(out) in err
    assert _bytes(run_files(out)) == before


@pytest.fixture
def copy(finished, tmp_path):
    """A copy of the finished run in this test's folder: (run file, checkpoint bytes)."""
    out, data = finished
    mine = str(tmp_path / "r.h5")
    for src, dst in zip(run_files(out), run_files(mine)):
        with open(src, "rb") as fh, open(dst, "wb") as to:
            to.write(fh.read())
    return mine, data


def test_the_format_holds_only_data(finished):
    out, data = finished
    with np.load(checkpoint_path(out), allow_pickle=False) as archive:
        assert all(not archive[name].dtype.hasobject for name in archive.files)
    snapshot = checkpoint.load(data, out, [checkpoint.digest(data)])
    assert snapshot["format"] == checkpoint.FORMAT and snapshot["engine"] == "pybullet"
    assert snapshot["engine_version"] == checkpoint.engine_version("pybullet")
    assert snapshot["scene"] == cosim.open_run(out).scene
    assert checkpoint.dump(snapshot) == data  # what is read is what was written


@pytest.mark.parametrize("seed", range(12))
def test_damage_anywhere_is_refused(copy, capsys, seed):
    out, data = copy
    where = random.Random(seed).randrange(len(data) - 32)
    damaged = data[:where] + bytes(random.Random(seed).randrange(256) for _ in range(32)) \
        + data[where + 32:]
    assert damaged != data
    with open(checkpoint_path(out), "wb") as fh:
        fh.write(damaged)
    _refused(out, capsys, "damaged, truncated or not this run's checkpoint")


@pytest.mark.parametrize("keep", [0, 1, 100, 0.5, 0.999])
def test_a_truncated_checkpoint_is_refused(copy, capsys, keep):
    out, data = copy
    with open(checkpoint_path(out), "wb") as fh:
        fh.write(data[:int(keep * len(data)) if isinstance(keep, float) else keep])
    _refused(out, capsys, "damaged, truncated or not this run's checkpoint")


class _Payload:
    """What an attacker pickles: unpickling it runs a command."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_checkpoint_built_to_run_code_runs_none(copy, capsys, tmp_path):
    """Even with the run file edited to accept it, a pickle is not a checkpoint
    and is never unpickled."""
    out, _ = copy
    marker = tmp_path / "ran"
    forged = pickle.dumps(_Payload(marker))
    with open(checkpoint_path(out), "wb") as fh:
        fh.write(forged)
    with h5py.File(out, "a") as f:
        f.attrs[CHECKPOINT_HASHES] = f'["{checkpoint.digest(forged)}"]'
    _refused(out, capsys, f"not a {checkpoint.FORMAT} checkpoint")
    assert not marker.exists()


def test_another_engine_version_is_refused(copy, capsys, monkeypatch):
    out, _ = copy
    monkeypatch.setattr(checkpoint, "engine_version", lambda backend: "0.0.1")
    _refused(out, capsys, "holds the state of pybullet")


def test_a_run_file_without_checksums_is_refused(copy, capsys):
    out, _ = copy
    with h5py.File(out, "a") as f:
        del f.attrs[CHECKPOINT_HASHES]
    _refused(out, capsys, "keeps no checksum")


def test_a_sound_checkpoint_resumes(copy):
    out, _ = copy
    assert main(["run", "--resume", out, "--set", "scene.end_time=0.12", "--quiet"]) == 0
    assert cosim.open_run(out).complete
