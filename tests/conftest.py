"""Test-wide settings."""

import os

import pytest

# the GPU path's tests run under Numba's CUDA simulator unless the caller
# asks for the device (NUMBA_ENABLE_CUDASIM=0, benchmarks/gpu_check.py); it
# must be set before Numba is first imported
os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")


@pytest.fixture(autouse=True, scope="session")
def _private_rate_cache(tmp_path_factory):
    """Runs record their rate for `cosim plan`'s wall-time estimate; the tests'
    runs go to a cache of their own, not the user's."""
    mp = pytest.MonkeyPatch()
    mp.setenv("COSIM_CACHE_DIR", str(tmp_path_factory.mktemp("cosim-cache")))
    yield
    mp.undo()


@pytest.fixture(autouse=True)
def _own_folder(tmp_path, monkeypatch):
    """Every test runs in its own temporary folder: nothing a user has in the
    folder pytest was started from (a run file of the README's first command)
    can change a result, and nothing a test writes lands there."""
    monkeypatch.chdir(tmp_path)
