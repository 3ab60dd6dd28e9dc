"""Test-wide settings."""

import pytest


@pytest.fixture(autouse=True, scope="session")
def _private_rate_cache(tmp_path_factory):
    """Runs record their rate for `cosim plan`'s wall-time estimate; the tests'
    runs go to a cache of their own, not the user's."""
    mp = pytest.MonkeyPatch()
    mp.setenv("COSIM_CACHE_DIR", str(tmp_path_factory.mktemp("cosim-cache")))
    yield
    mp.undo()
