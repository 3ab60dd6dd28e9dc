"""A coupled scene with ``numerics.device = "cuda"`` against the same on the
CPU (docs/explanation/gpu.md): under Numba's CUDA simulator without a GPU
(tests/conftest.py), on the device with NUMBA_ENABLE_CUDASIM=0."""

import numpy as np
import pytest

cuda = pytest.importorskip("numba.cuda", reason="numba-cuda is not installed "
                           "(pip install 'cosim-mps[cuda]')")
if not cuda.is_available():
    # the path needs a device or its simulator; NUMBA_ENABLE_CUDASIM=0 on a machine
    # without a GPU asks for the device that is not there (tests/conftest.py
    # chooses the simulator unless told otherwise)
    pytest.skip("NUMBA_ENABLE_CUDASIM=0 asks for a CUDA GPU and this machine has none "
                "(unset it to run these under the simulator)",
                allow_module_level=True)

from cosim.output import open_run  # noqa: E402
from cosim.run import run  # noqa: E402
from cosim.scene import override, scene_from_dict  # noqa: E402


def small_tank_dict(device):
    """A 2D scene of a few hundred particles: a block resting in water as
    deep as it is tall (its top face dry: the uplift model reads the fluid
    every step), on the reference rigid engine (the GPU machines have no
    PyBullet)."""
    return {
        "scene": {"name": "small", "dimension": 2, "end_time": 0.02},
        "numerics": {"spacing": 0.05, "dt": 0.005, "preconditioner": "jacobi",
                     "solver_tolerance": 1e-12, "device": device},
        "channel": {"length": 0.6, "width": 1.0, "height": 0.4},
        "water": [{"min": [0, 0, 0], "max": [0.6, 1.0, 0.15]}],
        "block": [{"name": "b0", "size": [0.15, 1.0, 0.15], "center": [0.3, 0.0, 0.075],
                   "density": 1100.0}],
        "rigid": {"backend": "reference"},
        "output": {"every": 0.01},
    }


def small_tank(device):
    """The scene of :func:`small_tank_dict`."""
    return scene_from_dict(small_tank_dict(device))


def test_a_coupled_scene_runs_on_the_device_as_on_the_cpu(tmp_path):
    """``numerics.device = "cuda"`` through cosim: the block's pose and the
    run file's last frame as on the CPU; the checkpoint resumes on the device."""
    runs = {}
    for device in ("cpu", "cuda"):
        summary = run(small_tank(device), out=str(tmp_path / f"{device}.h5"), progress=False)
        runs[device] = (summary.simulation.records()["b0"], open_run(summary.path))
    (cpu, cpu_file), (gpu, gpu_file) = runs["cpu"], runs["cuda"]
    assert np.abs(gpu.position - cpu.position).max() <= 1e-9
    assert np.abs(gpu.force - cpu.force).max() <= 1e-9 * np.abs(cpu.force).max()
    last_cpu, last_gpu = cpu_file.frame(0.02), gpu_file.frame(0.02)
    assert last_gpu.time == last_cpu.time == pytest.approx(0.02)
    assert np.abs(last_gpu.position - last_cpu.position).max() <= 1e-9
    longer = override(small_tank("cuda"), ["scene.end_time=0.03"])
    resumed = run(longer, out=str(tmp_path / "cuda.h5"), progress=False, resume=True)
    assert resumed.time == pytest.approx(0.03) and resumed.steps == 6


def test_surface_walls_and_a_fixed_box_run_on_the_device_as_on_the_cpu():
    """The small tank, deeper, with its faces as surfaces and a fixed block
    as a box surface beside the free block: each block's force and the free
    block's pose as on the CPU after three coupled steps."""
    from cosim.simulation import Simulation

    def scene(device):
        data = small_tank_dict(device)
        data["numerics"].update(walls="surfaces", fixed_blocks="surfaces")
        data["numerics"]["fixed_block_forces"] = True
        data["channel"].update(length=0.9, height=0.5)
        data["water"][0]["max"] = [0.9, 1.0, 0.3]
        data["block"].append({"name": "pier", "size": [0.15, 1.0, 0.4],
                              "center": [0.65, 0.0, 0.2], "motion": "fixed"})
        return scene_from_dict(data)

    cpu, gpu = Simulation(scene("cpu")), Simulation(scene("cuda"))
    for _ in range(3):
        cpu.step()
        gpu.step()
    a, b = cpu.records(), gpu.records()
    for name in ("b0", "pier"):
        scale = np.abs(a[name].force).max()
        assert scale > 1.0, f"{name} is meant to be in the water (N/m)"
        assert np.abs(b[name].force - a[name].force).max() <= 1e-9 * scale
    assert np.abs(b["b0"].position - a["b0"].position).max() <= 1e-9


def test_the_particles_stay_on_the_device_between_frames(monkeypatch):
    """Steps of a coupled scene whose block's top face is dry every step (the
    uplift reads the fluid beside it) bring no whole state back to the host;
    the uplift's fluid is that near the block and its wrench is the CPU's."""
    from cosim.simulation import Simulation
    from fluid.gpu import solver as gpu_solver

    cpu, gpu = Simulation(small_tank("cpu")), Simulation(small_tank("cuda"))
    downloads = []
    real = gpu_solver.download
    monkeypatch.setattr(gpu_solver, "download",
                        lambda state: downloads.append(state.step) or real(state))
    monkeypatch.setattr(gpu_solver.CudaSolver, "host",
                        staticmethod(lambda state: gpu_solver.download(state)))
    for _ in range(3):
        cpu.step()
        gpu.step()
    assert downloads == []
    assert cpu.frames.dry_faces[0].any() and np.abs(cpu.last_uplift[0]).max() > 0
    assert np.abs(gpu.last_uplift - cpu.last_uplift).max() <= 1e-9 * np.abs(
        cpu.last_uplift).max()
    gpu.fluid_state()
    assert downloads == [3]


def test_plan_estimates_the_device_memory_and_refuses_what_does_not_fit(capsys, monkeypatch,
                                                                       tmp_path):
    """``cosim plan --device cuda`` adds the device memory to the estimate and
    refuses, in one line naming the device memory and a spacing that fits, a
    scene the GPU cannot hold."""
    from cosim import estimate
    from cosim.cli import main
    from cosim.schema import to_toml

    monkeypatch.setenv("COSIM_CACHE_DIR", str(tmp_path))
    argv = ["plan", "case4", "--preset", "quick", "--device", "cuda", "--set",
            'numerics.preconditioner="jacobi"']
    assert main(argv) == 0
    out = capsys.readouterr().out
    expected = estimate.DEVICE_BYTES_PER_PARTICLE["particles", 3] * 80_688 / 2 ** 30
    assert (f"device memory ≈ {expected:.2f} GiB at the end (the simulator has no memory "
            "of its own)") in out
    scene_file = tmp_path / "small.toml"
    scene_file.write_text(to_toml(small_tank("cuda")))
    needed = estimate.estimate(small_tank("cuda")).device_memory
    monkeypatch.setattr(estimate, "gpu_memory", lambda: ("a small GPU", 0.8 * needed, 2 ** 30))
    assert main(["plan", str(scene_file)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "of device memory" in err[0] and "free on the GPU" in err[0]
    fit = float(err[0].split("numerics.spacing = ")[1].split(" m")[0])
    end_count = estimate.counts(small_tank("cuda"), fit)[0][1]
    assert fit > 0.05 and estimate.device_memory_needed(2, end_count) <= 0.64 * needed


def test_the_gpu_check_runs_and_writes_its_figures(tmp_path, monkeypatch):
    """benchmarks/gpu_check.py rehearsed at tiny sizes (its GPU tests are
    tests/fluid/test_gpu.py; the small tank stands in for Case 4)."""
    import json
    import sys
    from pathlib import Path

    from cosim.schema import to_toml

    scene_file = tmp_path / "small.toml"
    scene_file.write_text(to_toml(small_tank("cpu")))
    monkeypatch.setenv("OUT", str(tmp_path))
    monkeypatch.syspath_prepend(str(Path(__file__).parents[2] / "benchmarks"))
    sys.modules.pop("gpu_check", None)
    import gpu_check

    gpu_check.main(["--sizes", "400", "--cpu-sizes", "400", "--front-size", "400",
                    "--front-time", "0.02", "--steps", "1", "--warmup", "1", "--skip-tests",
                    "--case-scene", str(scene_file), "--fine-spacing", "0"])
    figures = json.loads((tmp_path / "gpu_check.json").read_text())
    assert [(r["device"], r["preconditioner"]) for r in figures["dam_break"]] == [
        ("cuda", "jacobi"), ("cpu", "deflation"), ("cpu", "jacobi"), ("cuda", "deflation")]
    assert figures["front"]["difference"] <= figures["front"]["bound"]
    (case,) = figures["case4"]
    assert case["device"] == "cuda" and case["complete"] and "b0" in case["displacement"]
    table = (tmp_path / "gpu_check.md").read_text()
    assert "| cuda | jacobi |" in table and "| cuda | deflation |" in table
    assert "small on cuda" in table
    gpu_check.main(["--case4-cpu", "--case-scene", str(scene_file)])
    reference = tmp_path / "gpu_check_case4_cpu.json"
    # the same scene on the CPU moves the block as the device did
    versus = gpu_check.against_reference(case, str(reference))
    assert versus["time"] == pytest.approx(0.02) and versus["largest_difference"] <= 1e-9
