"""Every mistake of the catalogue: one line, the right exit status, no traceback,
and nothing the folder held before changed (docs/results/reliability.md)."""

import pytest

from .bad_inputs import CATALOGUE, SCENE, attempt, prepare, snapshot


@pytest.fixture(scope="module")
def prepared(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bad-inputs")
    prepare(str(folder))
    return folder, snapshot(str(folder))


@pytest.mark.parametrize("entry", CATALOGUE, ids=[e.what for e in CATALOGUE])
def test_a_bad_input_is_one_line_and_loses_nothing(entry, prepared, tmp_path):
    import shutil
    folder = tmp_path / "f"
    shutil.copytree(prepared[0], folder)
    status, stderr = attempt(entry, str(folder))
    assert status == entry.status, stderr
    assert entry.expect in stderr, stderr
    assert "Traceback" not in stderr
    assert stderr.startswith("cosim: error: ") and stderr.count("\n") == 1, stderr
    after = snapshot(str(folder))
    for name, data in prepared[1].items():
        if not (entry.scene_edit and name == SCENE):
            assert after[name] == data, name
