"""Runs that never lose data, and errors a user can act on (docs/results/reliability.md).

Tiny 2D scenes (a 3 m tank with one block, 1,250 particles), seconds each.
"""

import contextlib
import dataclasses
import errno
import json
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import cosim
from cosim.cli import main
from cosim.run import checkpoint_path, run_files, run_lock
from cosim.scene import to_toml
from cosim.studies.validation import tank_with_block


def _bytes(paths):
    return {str(p): (open(p, "rb").read() if os.path.exists(p) else None) for p in paths}


def _scene_file(tmp_path, scene, name="s.toml"):
    path = tmp_path / name
    path.write_text(to_toml(scene))
    return str(path)


def _same_run(a: str, b: str) -> None:
    """Two run files hold bit-identical frames, bodies and contacts."""
    ra, rb = cosim.open_run(a), cosim.open_run(b)
    assert ra.complete and rb.complete
    assert np.array_equal(ra.times, rb.times)
    for t in ra.times:
        fa, fb = ra.frame(t), rb.frame(t)
        for name in ("position", "velocity", "pressure", "tag"):
            assert np.array_equal(getattr(fa, name), getattr(fb, name)), (t, name)
    for field in ("time", "position", "orientation", "velocity", "force", "torque"):
        assert np.array_equal(getattr(ra.body("b0"), field), getattr(rb.body("b0"), field))
    last = float(ra.body("b0").time[-1])
    assert [c.normal_force for c in ra.contacts(last)] == \
        [c.normal_force for c in rb.contacts(last)]
    ra.close()
    rb.close()


def _run_id(data: bytes) -> str:
    """The run id of a run file held as bytes."""
    import io

    import h5py
    with h5py.File(io.BytesIO(data), "r") as f:
        return f.attrs["run_id"]


# ----------------------------------------------------------- data never lost
def test_an_existing_run_is_never_overwritten_without_the_flag(tmp_path, capsys):
    scene_file = _scene_file(tmp_path, tank_with_block(0.5, 0.25, end_time=0.01))
    out = str(tmp_path / "x.h5")
    assert main(["run", scene_file, "--out", out, "--quiet"]) == 0
    files = run_files(out)
    before = _bytes(files)
    assert all(before.values())
    assert main(["run", scene_file, "--out", out, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{out} exists" in err and "--overwrite" in err and "Traceback" not in err
    assert _bytes(files) == before
    with pytest.raises(cosim.RunError, match="overwrite=True"):
        cosim.run(tank_with_block(0.5, 0.25, end_time=0.01), out=out, progress=False)
    assert _bytes(files) == before
    for leftover in files[1:]:  # an orphaned .xdmf or checkpoint is protected too
        alone = str(tmp_path / "alone.h5")
        with open(f"{alone}{leftover[len(out):]}", "wb") as fh:
            fh.write(b"earlier")
        with pytest.raises(cosim.RunError, match="exists"):
            cosim.run(tank_with_block(0.5, 0.25, end_time=0.01), out=alone, progress=False)
        os.remove(f"{alone}{leftover[len(out):]}")
    assert main(["run", scene_file, "--out", out, "--quiet", "--overwrite"]) == 0
    assert cosim.open_run(out).run_id != _run_id(before[out])


def test_checkpoints_are_named_after_the_whole_file(tmp_path):
    scene = tank_with_block(0.5, 0.25, end_time=0.01)
    for name in ("col.h5", "col.hdf5"):
        cosim.run(scene, out=str(tmp_path / name), progress=False)
    assert (tmp_path / "col.h5.ckpt").exists() and (tmp_path / "col.hdf5.ckpt").exists()
    assert (tmp_path / "col.h5.xdmf").exists() and (tmp_path / "col.hdf5.xdmf").exists()


def test_resume_refuses_another_runs_checkpoint_and_changes_nothing(tmp_path, capsys):
    a, b = str(tmp_path / "a.h5"), str(tmp_path / "b.h5")
    cosim.run(tank_with_block(0.5, 0.25, end_time=0.02), out=a, progress=False)
    stopped = tank_with_block(0.5, 0.25, end_time=0.02)
    cosim.run(cosim.override(stopped, ["scene.end_time=0.01"]), out=b, progress=False)
    with open(checkpoint_path(a), "rb") as fh, open(checkpoint_path(b), "wb") as out:
        out.write(fh.read())  # a's checkpoint beside b: same scene, another run
    before = _bytes(run_files(b))
    assert main(["run", "--resume", b, "--set", "scene.end_time=0.03", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "not this run's checkpoint" in err and "nothing changed" in err
    assert _bytes(run_files(b)) == before


def test_a_finished_run_extends_bit_identically(tmp_path, capsys):
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.04), ["output.every=0.01"])
    direct = str(tmp_path / "direct.h5")
    cosim.run(scene, out=direct, progress=False)
    out = str(tmp_path / "ext.h5")
    cosim.run(cosim.override(scene, ["scene.end_time=0.02"]), out=out, progress=False)
    assert main(["run", "--resume", out, "--quiet"]) == 2  # complete: nothing to resume
    assert "already reaches t = 0.02 s" in capsys.readouterr().err
    assert main(["run", "--resume", out, "--set", "scene.end_time=0.04", "--quiet"]) == 0
    _same_run(direct, out)
    assert cosim.open_run(out).scene.info.end_time == 0.04


def test_an_extension_killed_before_its_next_checkpoint_resumes(tmp_path):
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.4),
                           ["output.every=0.01", "output.checkpoint_every=5.0"])
    direct = str(tmp_path / "direct.h5")
    cosim.run(scene, out=direct, progress=False)
    out = str(tmp_path / "ext.h5")
    cosim.run(cosim.override(scene, ["scene.end_time=0.02"]), out=out, progress=False)
    ckpt = checkpoint_path(out)
    written = os.stat(ckpt).st_mtime_ns
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", "--resume", out,
                             "--set", "scene.end_time=0.4", "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and os.stat(ckpt).st_mtime_ns == written:
        time.sleep(0.01)
    time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert not cosim.open_run(out).complete
    assert main(["run", "--resume", out, "--quiet"]) == 0  # goes on to 0.4 s
    _same_run(direct, out)


def test_a_checkpoint_whose_scene_does_not_match_its_hash_is_refused(tmp_path, capsys):
    """A forger who edits the scene of a checkpoint and makes the run file
    accept the edited file still meets the scene hash."""
    import h5py

    from cosim import checkpoint
    from cosim.output import CHECKPOINT_HASHES
    out = str(tmp_path / "r.h5")
    cosim.run(tank_with_block(0.5, 0.25, end_time=0.01), out=out, progress=False)
    with open(checkpoint_path(out), "rb") as fh:
        data = fh.read()
    snapshot = checkpoint.load(data, out, [checkpoint.digest(data)])
    snapshot["scene"] = cosim.override(snapshot["scene"], ["block.b0.density=900"])
    forged = checkpoint.dump(snapshot)
    with open(checkpoint_path(out), "wb") as fh:
        fh.write(forged)
    with h5py.File(out, "a") as f:
        f.attrs[CHECKPOINT_HASHES] = json.dumps([checkpoint.digest(forged)])
    before = _bytes(run_files(out))
    assert main(["run", "--resume", out, "--set", "scene.end_time=0.02", "--quiet"]) == 2
    assert "does not match its hash" in capsys.readouterr().err
    assert _bytes(run_files(out)) == before


def test_a_resumed_run_may_change_only_its_end_time_and_output(tmp_path, capsys):
    out = str(tmp_path / "r.h5")
    cosim.run(tank_with_block(0.5, 0.25, end_time=0.01), out=out, progress=False)
    before = _bytes(run_files(out))
    assert main(["run", "--resume", out, "--set", "scene.end_time=0.02",
                 "--set", "numerics.spacing=0.1", "--set", "block.b0.density=900",
                 "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "cannot change block.b0.density, numerics.spacing" in err
    assert main(["run", "--resume", out, "--out", str(tmp_path / "o.h5"), "--quiet"]) == 2
    assert "--out" in capsys.readouterr().err
    assert _bytes(run_files(out)) == before
    assert main(["run", "--resume", out, "--set", "scene.end_time=0.02",
                 "--set", "output.every=0.005", "--quiet"]) == 0


def test_a_second_run_aimed_at_a_file_in_use_is_refused(tmp_path, capsys):
    scene_file = _scene_file(tmp_path, tank_with_block(0.5, 0.25, end_time=0.01))
    out = str(tmp_path / "busy.h5")
    with run_lock(out):
        assert main(["run", scene_file, "--out", out, "--quiet"]) == 2
        assert "is in use by another run" in capsys.readouterr().err
        assert main(["run", scene_file, "--out", out, "--quiet", "--overwrite"]) == 2
    assert not os.path.exists(out)
    assert main(["run", scene_file, "--out", out, "--quiet"]) == 0
    assert not os.path.exists(f"{out}.lock")


def _run_until_killed(scene_file, out, delay):
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", scene_file, "--out", out,
                             "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not os.path.exists(checkpoint_path(out)):
        if proc.poll() is not None:
            break
        time.sleep(0.01)
    time.sleep(delay)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    return proc.returncode


def test_kill_minus_nine_at_random_moments_then_resume_is_bit_identical(tmp_path):
    """Frames and checkpoints at every step, so that many kills land in a write."""
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.4),
                           ["output.every=0.002", "output.checkpoint_every=0.002"])
    reference = str(tmp_path / "ref.h5")
    cosim.run(scene, out=reference, progress=False)
    scene_file = _scene_file(tmp_path, scene)
    rng = random.Random(12)
    killed = 0
    for k in range(10):
        out = str(tmp_path / f"k{k}.h5")
        if _run_until_killed(scene_file, out, rng.uniform(0.0, 1.5)) == -signal.SIGKILL:
            killed += 1
        if cosim.open_run(out).complete:
            continue  # finished before the kill: nothing to resume
        assert main(["run", "--resume", out, "--quiet"]) == 0
        _same_run(reference, out)
    assert killed >= 8


def test_a_full_disk_is_a_clear_error_and_earlier_frames_stay_readable(tmp_path, monkeypatch):
    from cosim import output
    real = output.RunWriter.frame
    calls = {"n": 0}

    def frame(self, *args):
        calls["n"] += 1
        if calls["n"] == 4:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(self, *args)

    monkeypatch.setattr(output.RunWriter, "frame", frame)
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.1),
                           ["output.every=0.01", "output.checkpoint_every=0.02"])
    out = str(tmp_path / "full.h5")
    with pytest.raises(cosim.RunError, match="No space left on device.*free some space"):
        cosim.run(scene, out=out, progress=False)
    run = cosim.open_run(out)
    assert not run.complete and np.allclose(run.times, [0.0, 0.01, 0.02])
    assert run.frame(0.02).position.shape[1] == 3
    run.close()
    monkeypatch.setattr(output.RunWriter, "frame", real)
    assert main(["run", "--resume", out, "--quiet"]) == 0  # the checkpoint at 0.02 s
    assert np.allclose(cosim.open_run(out).times, np.arange(11) * 0.01)


@contextlib.contextmanager
def _mounted_tmpfs(path, options):
    path.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                      capture_output=True).returncode != 0:
        yield False
        return
    try:
        yield True
    finally:
        subprocess.run(["umount", "--lazy", str(path)], check=True)


def test_a_real_full_disk_leaves_every_frame_readable(tmp_path, capsys):
    """A 2 MB tmpfs; where this user may not mount one the injected writer
    above covers the same path."""
    disk = tmp_path / "small"
    with _mounted_tmpfs(disk, "size=2m") as mounted:
        if not mounted:
            pytest.skip("mounting a small tmpfs needs root (CI runs as root); the "
                        "injected-ENOSPC test above covers this path for every user")
        scene = cosim.override(tank_with_block(0.5, 0.25, end_time=2.0),
                               ["output.every=0.01", "output.checkpoint_every=0.1"])
        out = str(disk / "full.h5")
        assert main(["run", _scene_file(tmp_path, scene), "--out", out, "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "No space left on device" in err and "--resume" in err
        assert "Traceback" not in err
        run = cosim.open_run(out)
        assert 5 < len(run.times) < 200 and not run.complete and not run.damaged
        for t in run.times:
            assert run.frame(t).pressure.size > 0
        run.close()


# ---------------------------------------------------- errors a user can act on
def test_file_system_errors_are_one_line(tmp_path, capsys):
    scene_file = _scene_file(tmp_path, tank_with_block(0.5, 0.25, end_time=0.01))
    cases = [
        (["run", scene_file, "--out", str(tmp_path / "nowhere" / "r.h5")], "no directory"),
        (["run", scene_file, "--out", str(tmp_path)], "is a directory"),
        (["run", str(tmp_path)], "is a directory, not a scene file"),
        (["plan", str(tmp_path / "missing.toml")], "no such file"),
        (["contacts", str(tmp_path), "--time", "0"], "is a directory, not a run file"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and err.count("\n") == 1, err


def test_a_read_only_directory_is_one_line(tmp_path, capsys):
    scene_file = _scene_file(tmp_path, tank_with_block(0.5, 0.25, end_time=0.01))
    target = tmp_path / "ro"
    with _mounted_tmpfs(target, "ro,size=1m") as mounted:
        if not mounted:
            target.chmod(0o555)  # not root: permissions stop the write
        assert main(["run", scene_file, "--out", str(target / "r.h5"), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert ("Read-only file system" in err or "Permission denied" in err), err
        assert "Traceback" not in err


def test_a_simulation_error_is_one_line_with_advice(tmp_path, capsys):
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.5),  # water at 20 m/s
                           ["numerics.courant=1.0", "numerics.dt=0.02",
                            "water.0.velocity=[20.0, 0.0, 0.0]"])
    out = str(tmp_path / "blow.h5")
    assert main(["run", _scene_file(tmp_path, scene), "--out", out, "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("cosim: error: the simulation failed:") and "Traceback" not in err
    assert "numerics.courant" in err and err.count("\n") == 1
    assert not cosim.open_run(out).complete
    with pytest.raises(Exception):
        main(["run", _scene_file(tmp_path, scene), "--out", out, "--quiet", "--overwrite",
              "--debug"])


def test_memory_is_checked_before_allocating(capsys):
    argv = ["case4", "--preset", "quick", "--set", "numerics.spacing=0.002"]
    assert main(["plan", *argv]) == 2
    out, err = capsys.readouterr()
    assert "particles ≈ " in out and "memory ≈ " in out
    assert "numerics.spacing: 0.002 m needs ≈" in err and "would fit" in err
    started = time.perf_counter()
    assert main(["run", *argv, "--quiet"]) == 2
    assert time.perf_counter() - started < 10.0  # refused from counts, nothing allocated
    assert "GiB available" in capsys.readouterr().err


@pytest.mark.parametrize("change, message", [
    ("water.0.max=[3.0, 1.0, 0.02]", "water[0]: 0.02 m thick on axis z, thinner than"),
    ("water.0.min=[1.3, 0.0, 0.1]", "water[0]: yields no fluid particle"),
    ("numerics.courant=0", "numerics.courant: must be a finite number > 0"),
    ("numerics.courant=1.5", "numerics.courant: must lie in (0, 1]"),
    ("numerics.dt=2.0", "numerics.dt: 2.0 s is longer than scene.end_time"),
    ("fluid.viscosity=-1", "fluid.viscosity: must be a finite number >= 0"),
])
def test_scene_gaps_are_refused_naming_the_key(change, message, tmp_path, capsys):
    base = tank_with_block(0.5, 0.25, end_time=0.05)
    if change.startswith("water.0.min"):  # a box that only covers the block's cells
        base = cosim.override(base, ["water.0.max=[1.7, 1.0, 0.45]"])
    assert main(["run", _scene_file(tmp_path, base), "--set", change, "--quiet",
                 "--out", str(tmp_path / "r.h5")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not os.path.exists(tmp_path / "r.h5")


@pytest.mark.parametrize("how", [["--set", 'rigid.backend="mujoco"'], ["--backend", "mujoco"]])
def test_a_missing_engine_is_one_line_saying_how_to_install_it(how, tmp_path, capsys,
                                                              monkeypatch):
    import rigid
    monkeypatch.setitem(rigid.REGISTRY, "mujoco",
                        dataclasses.replace(rigid.engine("mujoco"), package="no_such_engine_pkg"))
    scene = _scene_file(tmp_path, tank_with_block(0.5, 0.25, end_time=0.05))
    assert main(["run", scene, *how, "--quiet", "--out", str(tmp_path / "r.h5")]) == 2
    err = capsys.readouterr().err
    assert "rigid.backend: rigid backend 'mujoco' needs the no_such_engine_pkg package" in err
    assert "[mujoco]" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not os.path.exists(tmp_path / "r.h5")


@pytest.mark.parametrize("change, message", [
    ("inflow.x=17.0", "inflow.x: 17.0 m is outside the channel [0, 16.0)"),
    ("inflow.x=-1.0", "inflow.x: -1.0 m is outside the channel"),
    ("inflow.depth=2.5", "inflow.depth: 2.5 m is deeper than the channel walls (2.0 m)"),
])
def test_inflow_outside_the_channel_is_refused(change, message, capsys):
    assert main(["plan", "case2", "--preset", "quick", "--set", change]) == 2
    assert message in capsys.readouterr().err


def test_time_not_a_number_is_refused(tmp_path, capsys):
    out = str(tmp_path / "r.h5")
    cosim.run(tank_with_block(0.5, 0.25, end_time=0.01), out=out, progress=False)
    for argv in (["contacts", out, "--time", "nan"], ["plot", out, "--time", "inf"]):
        with pytest.raises(SystemExit) as stop:
            main(argv)
        assert stop.value.code == 2
        assert "finite number of seconds" in capsys.readouterr().err
    with pytest.raises(ValueError, match="finite number"):
        cosim.open_run(out).frame(float("nan"))


def test_the_run_ends_exactly_at_its_end_time(tmp_path):
    summary = cosim.run(tank_with_block(0.5, 0.25, end_time=0.0123), out=str(tmp_path / "e.h5"),
                        progress=False)
    assert summary.time == pytest.approx(0.0123, abs=1e-12) and summary.steps == 7
    body = cosim.open_run(summary.path).body("b0")
    assert body.time[-1] == pytest.approx(0.0123, abs=1e-12)
    assert np.allclose(np.diff(body.time)[:-1], 0.002)
    assert np.diff(body.time)[-1] == pytest.approx(0.0003, abs=1e-12)


def test_a_stop_request_ends_the_step_after_the_current_substep():
    from cosim.simulation import Simulation
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.05),
                           ["numerics.dt=0.01", "numerics.courant=0.05",
                            "water.0.velocity=[1.0, 0.0, 0.0]"])
    sim = Simulation(scene)
    full = sim.solver.substeps(sim.state, 0.01)
    assert full >= 3
    report = sim.step(stop=lambda: True)
    assert report.substeps == 1 and report.dt == pytest.approx(0.01 / full)
    assert sim.time == pytest.approx(0.01 / full)
    assert sim.rigid.dt == 0.01  # the rigid world's own step is untouched


def test_plot_and_contacts_say_which_frame_they_used(tmp_path, capsys):
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.1), ["output.every=0.05"])
    out = str(tmp_path / "p.h5")
    cosim.run(scene, out=out, progress=False)
    assert main(["plot", out, "--time", "0.06"]) == 0
    printed = capsys.readouterr().out
    assert "frame t = 0.05 s (the frame nearest 0.06 s)" in printed
    assert main(["contacts", out, "--time", "0.0611"]) == 0
    assert "contacts at the step t = 0.062 s (the step nearest 0.0611 s)" in \
        capsys.readouterr().out


# ----------------------------------------------------- presets and cost, up front
def test_a_preset_with_a_scene_file_is_refused(tmp_path, capsys):
    scene_file = _scene_file(tmp_path, tank_with_block(0.5, 0.25, end_time=0.01))
    assert main(["run", scene_file, "--preset", "quick"]) == 2
    assert "presets belong to the Cases" in capsys.readouterr().err


def test_the_cases_work_from_any_directory(tmp_path):
    code = ("import cosim; s = cosim.case('case2', preset='quick'); "
            "print(s.settings.spacing, s.channel.length, s.output.path)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=tmp_path).stdout.split()
    assert out == ["0.125", "16.0", "case2_quick.h5"]
    with pytest.raises(cosim.SceneError, match="no Case 'case9'"):
        cosim.case("case9")


def test_plan_prints_the_resolved_numbers_and_the_cost(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_CACHE_DIR", str(tmp_path))
    assert main(["plan", "case4", "--preset", "quick"]) == 0
    out = capsys.readouterr().out
    assert "case4 (preset quick): 3D, spacing 0.125 m, channel 16 × 5 × 2 m, end time 2.6 s" \
        in out
    assert "particles ≈ 64,048 at the start → 80,688 at the end" in out
    assert "reference rate" in out and "wall time ≈ " in out


def test_finished_runs_calibrate_the_wall_time_estimate(tmp_path, monkeypatch):
    from cosim import estimate
    monkeypatch.setenv("COSIM_CACHE_DIR", str(tmp_path))
    assert estimate.machine_rate(2)[1].startswith("the package's reference rate")
    estimate.record_rate(2, 10.0, 2e7)
    estimate.record_rate(2, 30.0, 2e7)
    estimate.record_rate(2, 1.0, 10.0)  # start-up dominated: not kept
    rate, source = estimate.machine_rate(2)
    assert rate == pytest.approx(1e-6) and source == "median of 2 earlier run(s) on this machine"


def test_particle_counts_match_the_built_particles():
    from cosim.build import fluid_system, particle_counts
    from fluid import Kind
    scenes = [cosim.case("case3", "quick"), tank_with_block(0.5, 0.25),
              cosim.case("case2", "quick", ["numerics.spacing=0.15", "inflow.x=0.33",
                                            "water.0.max=[16.0, 5.0, 0.15]"])]
    for scene in scenes:
        state, _ = fluid_system(scene)
        assert particle_counts(scene) == (state.size, int(np.sum(state.kind == Kind.FLUID)))


# ------------------------------------------------------------------- ParaView
def test_paraview_reads_the_particles_and_the_blocks(tmp_path):
    vtk_xdmf = pytest.importorskip("vtkmodules.vtkIOXdmf2",
                                   reason="the optional vtk test extra is not installed")
    scene = cosim.override(tank_with_block(0.5, 0.25, end_time=0.2), ["output.every=0.1"])
    summary = cosim.run(scene, out=str(tmp_path / "pv.h5"), progress=False)
    reader = vtk_xdmf.vtkXdmfReader()
    reader.SetFileName(str(tmp_path / "pv.h5.xdmf"))
    reader.UpdateInformation()
    info = reader.GetOutputInformation(0)
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as sddp
    times = info.Get(sddp.TIME_STEPS())
    assert np.allclose(times, [0.0, 0.1, 0.2])
    reader.UpdateTimeStep(times[-1])
    data = reader.GetOutputDataObject(0)
    names = [data.GetMetaData(k).Get(data.NAME()) for k in range(data.GetNumberOfBlocks())]
    assert names == ["particles", "blocks"]
    particles = data.GetBlock(0)
    state = summary.simulation.state
    assert particles.GetNumberOfPoints() == state.size
    for name in ("velocity", "pressure", "kind", "body_id"):
        assert particles.GetPointData().GetArray(name) is not None
    blocks = data.GetBlock(1)
    b0 = blocks.GetBlock(0)
    # VTK's reader appends the grid's index within its collection: "b0[1]"
    assert blocks.GetMetaData(0).Get(blocks.NAME()).split("[")[0] == "b0"
    assert b0.GetNumberOfCells() == 1 and b0.GetCell(0).GetNumberOfPoints() == 8
    bounds = b0.GetBounds()
    centre = summary.simulation.frames.center[0]
    assert bounds[1] - bounds[0] == pytest.approx(0.5, abs=1e-6)
    assert 0.5 * (bounds[0] + bounds[1]) == pytest.approx(centre[0], abs=1e-9)
    force = b0.GetCellData().GetArray("force").GetTuple3(0)
    assert np.allclose(force, summary.simulation.last_force[0])
