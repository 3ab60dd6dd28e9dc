"""Each test runs in its own temporary folder (tests/conftest.py)."""

import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_a_test_starts_in_an_empty_folder_of_its_own(tmp_path):
    assert pathlib.Path.cwd() == tmp_path and not os.listdir(tmp_path)


def test_a_run_file_where_pytest_starts_changes_nothing(tmp_path):
    """The README's first command leaves case4_quick.h5 in the checkout; the
    test that runs Case 4 quick from the command line must not meet it."""
    start = tmp_path / "checkout"
    start.mkdir()
    left = start / "case4_quick.h5"
    left.write_bytes(b"an earlier run")
    test = "tests/cosim/test_reliability.py::test_memory_is_checked_before_allocating"
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "-c", str(ROOT / "pyproject.toml"), "--rootdir", str(ROOT),
                           str(ROOT / test)], cwd=start, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-2000:]
    assert sorted(os.listdir(start)) == ["case4_quick.h5"]
    assert left.read_bytes() == b"an earlier run"
