"""Running from Python and from the command line; output read back; Ctrl-C."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import cosim
from cosim.cli import main
from cosim.scene import to_toml

from .scenes import tank_with_block


def test_run_writes_a_file_users_can_read(tmp_path):
    scene = tank_with_block(0.5, 0.25, end_time=0.05)
    summary = cosim.run(scene, out=str(tmp_path / "r.h5"), progress=False)
    run = cosim.open_run(summary.path)
    assert run.complete and run.scene == scene
    assert np.allclose(run.times, [0.0])  # output.every = 0.1 s > the run
    body = run.body("b0")
    assert body.time.shape == (25,) and body.position.shape == (25, 3)
    assert body.time.dtype == np.float64
    frame = run.frame(0.0)
    assert frame.position.shape[1] == 3 and frame.kind.dtype == np.int8
    stack = run.contacts(0.05)
    assert {c.body_b for c in stack} | {c.body_a for c in stack} >= {"b0", "floor"}
    with pytest.raises(ValueError, match="outside the run"):
        run.frame(3.0)
    with pytest.raises(ValueError, match="no block 'b9'"):
        run.body("b9")


def test_command_line_plan_and_errors(tmp_path, capsys):
    assert main(["plan", "case2"]) == 0
    assert "[x] rigid-pybullet" in capsys.readouterr().out
    assert main(["plan", "case2", "--set", "block.b0.size=[0.1, 1.5, 0.5]"]) == 2
    assert "block[0].size" in capsys.readouterr().err
    assert main(["contacts", str(tmp_path / "missing.h5"), "--time", "1"]) == 2
    assert "not a readable run file" in capsys.readouterr().err


def test_ctrl_c_stops_cleanly_and_leaves_a_valid_file(tmp_path):
    scene_file = tmp_path / "long.toml"
    scene_file.write_text(to_toml(tank_with_block(0.5, 0.25, end_time=100.0)))
    out = tmp_path / "long.h5"
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", str(scene_file),
                             "--out", str(out), "--quiet"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not out.exists():
        time.sleep(0.2)
    time.sleep(3.0)  # some steps into the run
    proc.send_signal(signal.SIGINT)
    stdout, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in stdout
    run = cosim.open_run(out)
    assert not run.complete and run.body("b0").time.size > 0


def test_xdmf_points_at_datasets_of_the_right_shape(tmp_path):
    import xml.etree.ElementTree as ET

    import h5py

    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.2), ["output.every=0.1"])
    summary = cosim.run(scene, out=str(tmp_path / "x.h5"), progress=False)
    root = ET.parse(tmp_path / "x.xdmf").getroot()
    grids = root.findall("./Domain/Grid/Grid")
    assert [float(g.find("Time").get("Value")) for g in grids] == pytest.approx([0, 0.1, 0.2])
    with h5py.File(summary.path) as h5:
        for grid in grids:
            for item in grid.iter("DataItem"):
                name, path = item.text.split(":")
                assert name == "x.h5"
                dims = tuple(int(d) for d in item.get("Dimensions").split())
                data = h5[path]
                assert data.shape == dims
                assert data.dtype.itemsize == int(item.get("Precision"))


def test_plots_are_written_and_not_blank(tmp_path, capsys):
    import matplotlib.image

    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.1), ["output.every=0.05"])
    summary = cosim.run(scene, out=str(tmp_path / "p.h5"), progress=False)
    assert main(["plot", summary.path, "--time", "0.05"]) == 0
    assert main(["plot", summary.path, "--bodies"]) == 0
    written = capsys.readouterr().out.split()
    assert len(written) == 3
    for path in written:
        pixels = matplotlib.image.imread(path)
        assert pixels.std() > 0.05
