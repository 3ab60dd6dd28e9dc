"""Test-wide settings."""

import os

import pytest

# the GPU path's tests run under Numba's CUDA simulator unless the caller
# asks for the device (NUMBA_ENABLE_CUDASIM=0, benchmarks/gpu_check.py); it
# must be set before Numba is first imported
os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")

#: Numba threads of the chaotic runs whose peaks a test holds to a bound: the
#: order of the parallel sums is part of such a run's start (a peak moves with
#: the thread count, docs/results/stability.md), so the run is the same on
#: every machine that has them
PINNED_THREADS = 2


@pytest.fixture
def pinned_threads():
    """Run on PINNED_THREADS Numba threads, or as many as Numba has if fewer;
    the caller's count restored after. Yields the count used."""
    import numba  # not at the top: NUMBA_ENABLE_CUDASIM must be set first

    before = numba.get_num_threads()
    numba.set_num_threads(min(PINNED_THREADS, numba.config.NUMBA_NUM_THREADS))
    yield numba.get_num_threads()
    numba.set_num_threads(before)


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
