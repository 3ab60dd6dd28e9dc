"""Running from Python and from the command line; output read back; Ctrl-C."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import cosim
from cosim.cli import main
from cosim.scene import to_toml
from cosim.studies.validation import tank_with_block

from ..rigid.engines import backend_param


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
    summary = cosim.run(tank_with_block(0.5, 0.25, end_time=0.05), out=str(tmp_path / "c.h5"),
                        progress=False)
    assert main(["contacts", summary.path, "--time", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "of μs N" in out and "b0: tipping x+" in out and "lift-off" in out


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
    live = cosim.open_run(out)  # the writer holds HDF5's lock: read what it flushed
    assert not live.complete and live.body("b0").time.size > 0
    live.close()
    proc.send_signal(signal.SIGINT)
    stdout, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in stdout
    run = cosim.open_run(out)
    assert not run.complete and run.body("b0").time.size > 0
    last = float(run.body("b0").time[-1])
    assert run.reaches(last) and not run.reaches(100.0)  # it answers for what it holds


def test_xdmf_points_at_datasets_of_the_right_shape(tmp_path):
    import xml.etree.ElementTree as ET

    import h5py

    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.2), ["output.every=0.1"])
    summary = cosim.run(scene, out=str(tmp_path / "x.h5"), progress=False)
    root = ET.parse(tmp_path / "x.h5.xdmf").getroot()
    grids = root.findall("./Domain/Grid[@Name='particles']/Grid")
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
    assert main(["plot", summary.path, "--margins"]) == 0
    written = [w for w in capsys.readouterr().out.split() if w.endswith(".png")]
    assert len(written) == 4
    for path in written:
        pixels = matplotlib.image.imread(path)
        assert pixels.std() > 0.05


@pytest.mark.parametrize("backend", [backend_param("pybullet"), backend_param("mujoco")])
def test_killed_run_resumes_to_the_same_final_state(tmp_path, backend):
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.6, backend=backend),
                           ["output.every=0.1", "output.checkpoint_every=0.05"])
    reference = cosim.run(scene, out=str(tmp_path / "ref.h5"), progress=False)
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(to_toml(scene))
    out = tmp_path / "killed.h5"
    ckpt = tmp_path / "killed.h5.ckpt"
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", str(scene_file),
                             "--out", str(out), "--quiet"])
    deadline = time.time() + 120
    while time.time() < deadline and not ckpt.exists():
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    killed = cosim.open_run(out)
    assert not killed.complete and len(killed.times) >= 1  # frames survived the kill
    written = len(killed.times)
    killed.close()
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    resumed, ref = cosim.open_run(out), cosim.open_run(reference.path)
    assert resumed.complete and len(resumed.times) == len(ref.times) >= written
    assert np.array_equal(resumed.times, ref.times)
    for t in ref.times:
        a, b = resumed.frame(t), ref.frame(t)
        assert np.array_equal(a.position, b.position) and np.array_equal(a.pressure, b.pressure)
    for field in ("time", "position", "orientation", "force"):
        assert np.array_equal(getattr(resumed.body("b0"), field), getattr(ref.body("b0"), field))


def test_resume_errors_leave_files_alone(tmp_path):
    out = tmp_path / "r.h5"
    cosim.run(tank_with_block(0.5, 0.25, end_time=0.01), out=str(out), progress=False)
    before = out.read_bytes()
    other = tank_with_block(0.5, 0.25, end_time=0.02, density=1800.0)
    with pytest.raises(ValueError, match="cannot change block.b0.density"):
        cosim.run(other, out=str(out), resume=True)
    with pytest.raises(ValueError, match="no run file"):
        cosim.run(None, out=str(tmp_path / "none.h5"), resume=True)
    assert out.read_bytes() == before


def test_run_or_resume_runs_resumes_and_reads(tmp_path, monkeypatch):
    run_module = sys.modules["cosim.run"]
    out = str(tmp_path / "study.h5")
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.06),
                           ["output.checkpoint_every=0.01"])
    steps = []

    def stop_at_step_10(sim, report):  # Ctrl-C, as a user would press it
        steps.append(sim.time)
        if len(steps) == 10:
            os.kill(os.getpid(), signal.SIGINT)

    full_run = run_module.run
    monkeypatch.setattr(run_module, "run",
                        lambda *a, **k: full_run(*a, callback=stop_at_step_10, **k))
    with pytest.raises(cosim.RunStopped, match="study.h5: stopped at t = 0.020 s"):
        cosim.run_or_resume(out, lambda: scene)
    monkeypatch.undo()
    stopped = cosim.open_run(out)
    assert not stopped.complete and stopped.reaches(0.02) and not stopped.reaches(0.03)
    stopped.close()
    assert cosim.run_or_resume(out, lambda: scene, until=0.02) is None  # it holds 0.02 s
    made = []
    summary = cosim.run_or_resume(out, lambda: made.append(1) or scene)
    assert summary.time == pytest.approx(0.06) and not made  # resumed, not run anew
    assert cosim.open_run(out).complete
    assert cosim.run_or_resume(out, lambda: made.append(1) or scene) is None and not made
    monkeypatch.setattr(run_module, "run",
                        lambda *a, **k: full_run(*a, callback=stop_at_step_10, **k))
    steps.clear()
    other = str(tmp_path / "other.h5")
    with pytest.raises(cosim.RunStopped):
        cosim.run_or_resume(other, lambda: scene)
    monkeypatch.undo()
    os.remove(other + ".ckpt")  # lost: the unfinished file cannot go on
    with open(other, "rb") as fh:
        before = fh.read()
    with pytest.raises(cosim.RunError, match="other.h5 exists"):
        cosim.run_or_resume(other, lambda: scene)
    with open(other, "rb") as fh:
        assert fh.read() == before  # refused, not overwritten


def test_every_field_round_trips(tmp_path):
    import json

    import h5py

    seen = []
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.1), ["output.every=0.1"])
    summary = cosim.run(scene, out=str(tmp_path / "rt.h5"), progress=False,
                        callback=lambda sim, report: seen.append(
                            (report.time, report.blocks["b0"], report.contacts,
                             report.utilisation)))
    run = cosim.open_run(summary.path)
    state = summary.simulation.state
    frame = run.frame(0.1)
    for name in ("position", "velocity", "pressure", "kind", "body_id", "tag"):
        assert np.array_equal(getattr(frame, name), getattr(state, name))
    body = run.body("b0")
    assert np.array_equal(body.time, [t for t, *_ in seen])
    for name in ("position", "orientation", "velocity", "angular_velocity", "force", "torque",
                 "tipping", "lift_off"):
        assert np.array_equal(getattr(body, name), [getattr(r, name) for _, r, *_ in seen])
    t, _, contacts, use = seen[-1]
    assert run.utilisation(t) == use and len(use) == len(contacts)
    pairs = run.pairs()
    floor = pairs[("b0", "floor")] if ("b0", "floor") in pairs else pairs[("floor", "b0")]
    assert floor.time.size == len(seen) and floor.utilisation[-1] in use
    back = run.contacts(t)
    assert [(c.body_a, c.body_b) for c in back] == [(c.body_a, c.body_b) for c in contacts]
    for a, b in zip(back, contacts):
        assert np.array_equal(a.point, b.point) and a.normal_force == b.normal_force
        assert np.array_equal(a.friction_force, b.friction_force)
    with h5py.File(summary.path) as h5:
        settings = json.loads(h5.attrs["fluid_settings"])
    assert settings["spacing"] == 0.05 and settings["surface_beta"] == 0.97


def test_corrupt_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5 at all")
    with pytest.raises(ValueError, match="not a readable run file"):
        cosim.open_run(bad)


def test_dry_scene_runs_without_a_fluid_solver(tmp_path):
    from cosim.scene import scene_from_dict

    scene = scene_from_dict({"scene": {"dimension": 3, "end_time": 0.5},
                             "block": [{"name": "b0", "size": [0.5, 1.5, 0.5],
                                        "center": [10.25, 2.45, 0.75]}]})
    summary = cosim.run(scene, out=str(tmp_path / "dry.h5"), progress=False)
    assert summary.simulation.solver is None and summary.particles == 0
    assert summary.simulation.records()["b0"].position[2] == pytest.approx(0.25, abs=1e-3)
    assert cosim.open_run(summary.path).body("b0").time.size == 100


def test_a_step_reports_its_wall_time_by_stage():
    import time

    from cosim.simulation import Simulation
    from fluid.solver import STAGES
    sim = Simulation(tank_with_block(0.5, 0.25, end_time=0.1))
    sim.step()
    started = time.perf_counter()
    report = sim.step()
    wall = time.perf_counter() - started
    assert set(report.seconds) == {*STAGES, "coupling", "rigid"}
    assert all(v >= 0 for v in report.seconds.values())
    assert report.seconds["solve"] > 0 and report.seconds["rigid"] > 0
    assert sum(report.seconds.values()) <= wall
