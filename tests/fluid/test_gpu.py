"""The GPU step against the CPU step it ports (docs/explanation/gpu.md).

Without a GPU these run under Numba's CUDA simulator (tests/conftest.py sets
NUMBA_ENABLE_CUDASIM=1 unless the caller chose): the same kernels, one
Python thread per CUDA thread, so the scenes are tiny. On a GPU machine
``NUMBA_ENABLE_CUDASIM=0 pytest tests/fluid/test_gpu.py`` runs them on the
device (benchmarks/gpu_check.py does).
"""

import numpy as np
import pytest

import fluid

cuda = pytest.importorskip("numba.cuda", reason="numba-cuda is not installed "
                           "(pip install 'cosim-mps[cuda]')")
if not cuda.is_available():
    # the path needs a device or its simulator; NUMBA_ENABLE_CUDASIM=0 on a machine
    # without a GPU asks for the device that is not there (tests/conftest.py
    # chooses the simulator unless told otherwise)
    pytest.skip("NUMBA_ENABLE_CUDASIM=0 asks for a CUDA GPU and this machine has none "
                "(unset it to run these under the simulator)",
                allow_module_level=True)

from fluid.gpu import CudaSolver  # noqa: E402
from fluid.gpu import kernels  # noqa: E402
from fluid.gpu.solver import download, upload  # noqa: E402

#: the PPE solved far below the default tolerance, so that the comparison
#: sees the formulas, not where two reduction orders stop CG
SETTINGS = dict(preconditioner="jacobi", solver_tolerance=1e-12)


def column_2d():
    """A 2D column (15 fluid, 140 wall) slumping in a closed tank against a
    fixed block of 4 body particles."""
    s = fluid.Settings(spacing=0.05, dimension=2, **SETTINGS)
    water = fluid.fill_box((0, 0, 0), (0.15, 0, 0.25), s.lattice)
    walls, domain = fluid.tank((0, 0, 0), (0.3, 0, 0), 0.3, s.lattice)
    block = fluid.solid_box((0.25, 0, 0.05), (0.1, 0, 0.1), s.lattice, body_id=0)
    return fluid.concatenate([water, walls, block]), s, domain


def block_3d():
    """A 3D block of water (18 fluid) on a floor with open ends and a low
    rim: it spreads, and leaves over the rim and through the ends."""
    s = fluid.Settings(spacing=0.1, dimension=3, **SETTINGS)
    water = fluid.fill_box((0, 0, 0), (0.2, 0.3, 0.3), s.lattice)
    walls, domain = fluid.tank((0, 0, 0), (0.3, 0.3, 0), 0.05, s.lattice, open_ends=(True, True))
    return fluid.concatenate([water, walls]), s, domain


def record_differences(record_property, device, host) -> None:
    """Record the largest device − host difference of positions, velocities
    and pressures, relative to the largest value (docs/results/validation.md)."""
    for name in ("position", "velocity", "pressure"):
        mine, theirs = getattr(device, name), getattr(host, name)
        record_property(f"{name} difference",
                        float(np.abs(mine - theirs).max() / np.abs(theirs).max()))


@pytest.mark.parametrize("scene", [column_2d, block_3d])
def test_twenty_steps_match_the_cpu(scene, record_property):
    """20 steps of 0.01 s: the 2D column splits its later steps in two
    (Courant), the 3D block loses particles over the rim."""
    state, settings, domain = scene()
    cpu = fluid.Solver(settings, domain)
    gpu = CudaSolver(settings, domain)
    host = state.copy()
    device = upload(state)
    for _ in range(20):
        a = cpu.advance(host, 0.01)
        b = gpu.advance(device, 0.01)
        assert [s.unknowns for s in b.steps] == [s.unknowns for s in a.steps]
        # a device contracts a·b + c into one rounding (FMA) where the CPU
        # rounds twice: CG may stop an iteration apart there
        slack = 0 if kernels.SIMULATED else 1
        for mine, theirs in zip(b.steps, a.steps):
            assert abs(mine.iterations - theirs.iterations) <= slack
    out = download(device)
    assert host.removed == (0 if scene is column_2d else 3)
    assert host.step == (28 if scene is column_2d else 20)
    record_differences(record_property, out, host)
    # the same particles in the same order (the same re-sorts by cell)
    assert out.removed == host.removed and out.step == host.step
    assert np.array_equal(out.tag, host.tag)
    scale = np.abs(host.position).max()
    assert np.abs(out.position - host.position).max() <= 1e-9 * scale
    assert np.abs(out.velocity - host.velocity).max() <= 1e-9 * np.abs(host.velocity).max()
    assert np.abs(out.pressure - host.pressure).max() <= 1e-9 * host.pressure.max()
    assert np.array_equal(out.free_surface, host.free_surface)


@pytest.mark.parametrize("walls", ["particles", "surfaces"])
def test_dormant_water_sleeps_and_wakes_as_on_the_cpu(walls):
    """The 2D column with dormancy (a margin of 2 l0, chosen after 0.02 s),
    with particle or surface walls: the same particles fall asleep and wake,
    their pressure frozen."""
    state, settings, domain, boxes = (column_2d() + ((),) if walls == "particles"
                                      else column_2d_surfaces())
    s = fluid.Settings(**{**settings.__dict__, "dormancy": True, "dormancy_margin": 2.0,
                          "dormancy_after": 0.02})
    cpu = fluid.Solver(s, domain, fixed_boxes=boxes)
    gpu = CudaSolver(s, domain, fixed_boxes=boxes)
    host = state.copy()
    device = upload(state)
    woken = []
    for _ in range(8):
        a = cpu.advance(host, 0.01)
        b = gpu.advance(device, 0.01)
        assert [x.woken for x in b.steps] == [x.woken for x in a.steps]
        woken += [x.woken for x in a.steps]
    out = download(device)
    assert max(woken) > 0 and not host.awake.all(), "some water is meant to sleep"
    assert np.array_equal(out.awake, host.awake)
    assert np.abs(out.position - host.position).max() <= 1e-9 * np.abs(host.position).max()
    assert np.abs(out.pressure - host.pressure).max() <= 1e-9 * host.pressure.max()


def test_a_moving_block_feels_the_cpu_wrench():
    """The 2D column's block driven into the water (sliding and turning):
    placed on the device at each substep's pose, its wrench within 1e-9."""
    state, settings, domain = column_2d()
    cpu = fluid.Solver(settings, domain)
    gpu = CudaSolver(settings, domain)
    frames = fluid.BodyFrames.at_rest([(0.25, 0.0, 0.05)])
    frames.velocity[0] = (-0.5, 0.0, 0.1)
    frames.angular_velocity[0] = (0.0, 1.0, 0.0)
    host = state.copy()
    device = upload(state)
    peak = 0.0
    for _ in range(8):
        fluid.place_bodies(host, frames)
        gpu.place_bodies(device, frames)
        a = cpu.advance(host, 0.01, frames)
        b = gpu.advance(device, 0.01, frames)
        scale = np.abs(a.force).max()
        peak = max(peak, scale)
        assert np.abs(b.force - a.force).max() <= 1e-9 * scale
        assert np.abs(b.torque - a.torque).max() <= 1e-9 * max(np.abs(a.torque).max(), 1e-30)
        frames = frames.advanced(0.01)
    assert peak > 10.0, "the block is meant to be in the water (N/m)"
    out = download(device)
    assert np.abs(out.position - host.position).max() <= 1e-9 * np.abs(host.position).max()


@pytest.mark.parametrize("walls", ["particles", "surfaces"])
def test_an_inflow_feeds_the_same_water(walls):
    """A 2D bore fed by an inflow plane into an open channel (its floor of
    particles or a surface, as in the Cases): the buffer crossing the plane,
    the slabs added behind it, its hydrostatic pressure."""
    s = fluid.Settings(spacing=0.05, dimension=2, walls=walls, **SETTINGS)
    inflow = fluid.Inflow(x=0.0, depth=0.2, velocity=1.0)
    upstream = inflow.buffer_length(s.lattice)
    buffer = fluid.initial_buffer(inflow, s.lattice)
    if walls == "surfaces":
        domain = fluid.tank_domain((-upstream, 0, 0), (0.4, 0, 0), 0.3, s.lattice,
                                   open_ends=(True, True))
        state = buffer
    else:
        particles, domain = fluid.tank((-upstream, 0, 0), (0.4, 0, 0), 0.3, s.lattice,
                                       open_ends=(True, True))
        state = fluid.concatenate([buffer, particles])
    cpu = fluid.Solver(s, domain, inflow=inflow)
    gpu = CudaSolver(s, domain, inflow=inflow)
    host = state.copy()
    device = upload(state)
    added, unknowns = 0, []
    for _ in range(16):
        a = cpu.advance(host, 0.01)
        b = gpu.advance(device, 0.01)
        assert [x.added for x in b.steps] == [x.added for x in a.steps]
        assert [x.unknowns for x in b.steps] == [x.unknowns for x in a.steps]
        added += sum(x.added for x in a.steps)
        unknowns += [x.unknowns for x in a.steps]
    out = download(device)
    assert added > 0 and host.count(fluid.Kind.FLUID) > 0 and max(unknowns) > 0
    assert out.boundary == host.boundary
    assert np.array_equal(out.tag, host.tag) and np.array_equal(out.kind, host.kind)
    assert np.abs(out.position - host.position).max() <= 1e-9 * np.abs(host.position).max()
    assert np.abs(out.pressure - host.pressure).max() <= 1e-9 * host.pressure.max()


def test_a_downloaded_state_goes_on_as_if_never_stopped():
    """Download and upload again (a checkpoint and its resume): the list is
    rebuilt at the saved build positions, so the run goes on bit for bit."""
    state, settings, domain = column_2d()
    gpu = CudaSolver(settings, domain)
    straight = upload(state)
    for _ in range(6):
        gpu.step(straight, 0.005)
    halted = upload(state)
    for _ in range(3):
        gpu.step(halted, 0.005)
    resumed = upload(download(halted))
    for _ in range(3):
        gpu.step(resumed, 0.005)
    a, b = download(straight), download(resumed)
    for name in ("position", "velocity", "pressure", "tag"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_neighbor_lists_match_the_cpu():
    state, settings, domain = column_2d()
    cpu = fluid.Solver(settings, domain)
    gpu = CudaSolver(settings, domain)
    device = upload(state)
    gpu.update_neighbors(device)
    cpu.update_neighbors(state)
    rows = device.neighbors
    assert np.array_equal(download(device).tag, state.tag)
    for mine, theirs in ((rows, state.neighbors), (rows.near, state.neighbors.near)):
        assert np.array_equal(mine.start.copy_to_host(), theirs.start)
        assert np.array_equal(mine.index.copy_to_host(), theirs.index)


def test_scan_over_chunks_of_chunks():
    values = np.random.default_rng(1).integers(0, 9, 3 * kernels.SCAN_CHUNK ** 2 + 5)
    offsets, total = kernels.exclusive_scan(cuda.to_device(values))
    assert total == values.sum()
    assert np.array_equal(offsets.copy_to_host(), np.concatenate([[0], np.cumsum(values)]))


def test_the_device_arrays_alive_are_counted():
    """fluid.gpu.memory.DeviceBytes counts each array made inside it until
    its memory goes, a view keeping it; the allocators are given back."""
    import gc

    from numba import cuda

    from fluid.gpu.memory import DeviceBytes

    made = cuda.device_array
    with DeviceBytes() as counted:
        a = cuda.device_array(1000)
        b = cuda.to_device(np.zeros(500, dtype=np.int32))
        view = a[:10]
        del a
        gc.collect()
        assert counted.live == counted.peak == 8000 + 2000
        del view, b
        gc.collect()
        assert counted.live == 0 and counted.peak == 10000
        counted.restart_peak()
        assert counted.peak == 0
    assert cuda.device_array is made


def test_a_step_holds_no_more_device_memory_than_the_plan_says(tmp_path, monkeypatch):
    """The peak of a step, every device array counted, is within the plan's
    device bytes per particle (cosim.estimate.DEVICE_BYTES_PER_PARTICLE):
    benchmarks/gpu_memory.py's tank in 2D at its smallest, the 3D scenes here
    with either wall model."""
    import json
    import sys
    from pathlib import Path

    from cosim.estimate import DEVICE_BYTES_PER_PARTICLE
    from fluid.gpu.memory import DeviceBytes

    monkeypatch.setenv("OUT", str(tmp_path))
    monkeypatch.syspath_prepend(str(Path(__file__).parents[2] / "benchmarks"))
    sys.modules.pop("gpu_memory", None)
    import gpu_memory

    assert gpu_memory.main(["--dimension", "2", "--sizes", "300", "--steps", "1"]) == 0
    (row,) = json.loads((tmp_path / "gpu_memory_2d.json").read_text())
    assert row["state_bytes"] < row["held_bytes"] < row["peak_bytes"]
    assert row["peak_bytes_per_particle"] < DEVICE_BYTES_PER_PARTICLE["particles", 2]
    state, settings, domain = block_3d()
    with DeviceBytes() as counted:
        device = upload(state)
        resident = counted.live
        CudaSolver(settings, domain).step(device, 0.005)
    assert resident < counted.peak < DEVICE_BYTES_PER_PARTICLE["particles", 3] * state.size
    state, settings, domain, boxes = block_3d_surfaces()
    # its tables (≈ 30 MB in 3D, whatever the particles) go up with the solver
    solver = CudaSolver(settings, domain, fixed_boxes=boxes)
    with DeviceBytes() as counted:
        solver.step(upload(state), 0.005)
    assert counted.peak < DEVICE_BYTES_PER_PARTICLE["surfaces", 3] * state.size


def test_non_finite_velocity_stops_the_run():
    state, settings, domain = column_2d()
    state.velocity[3, 0] = np.nan
    device = upload(state)
    with pytest.raises(fluid.SimulationError, match="non-finite value"):
        CudaSolver(settings, domain).check_domain(device)


def test_the_deflated_solve_is_the_cpus():
    """One PPE of the 2D column, solved by deflated PCG (subdomains of 2 l0:
    several of them) on the device and by fluid.ppe.deflated_pcg: the same
    iterations and pressures within 1e-9."""
    from fluid.ppe import Deflation, Stop, aggregate_rows, deflated_pcg

    state, settings, domain = column_2d()
    s = fluid.Settings(**{**settings.__dict__, "preconditioner": "deflation",
                          "deflation_cell": 2.0})
    cpu, gpu = fluid.Solver(s, domain), CudaSolver(s, domain)
    host = state.copy()
    system = cpu.pose_pressure_system(host, 0.01)
    agg = aggregate_rows(host.position, system.unknowns, s.deflation_cell * s.spacing)
    assert agg.max() >= 3, "several subdomains are meant to be deflated"
    x = np.ascontiguousarray(host.pressure[system.unknowns])
    it, _ = deflated_pcg(system.csr, system.source, 1.0 / system.diagonal, x,
                         Stop(s.solver_tolerance, s.max_iterations),
                         Deflation(system.csr, agg))
    device = upload(state)
    gpu.begin_step(device)
    gpu.update_neighbors(device)
    n_k = gpu.explicit(device, 0.01)
    gpu.update_neighbors(device, reorder=False)
    info = fluid.StepInfo(dt=0.01)
    gpu.solve(device, gpu.pressure_system(device, 0.01, n_k, gpu.free_surface(device)), info)
    assert abs(info.iterations - it) <= (0 if kernels.SIMULATED else 1)
    out = download(device).pressure[system.unknowns]
    assert np.abs(out - np.maximum(x, 0.0)).max() <= 1e-9 * np.abs(x).max()


@pytest.mark.parametrize("scene", [column_2d, block_3d])
def test_deflated_steps_match_the_cpu(scene):
    """The scenes of :func:`test_twenty_steps_match_the_cpu` with the CPU's
    default solver, deflated PCG (subdomains of 2 l0), for 10 advances."""
    state, settings, domain = scene()
    s = fluid.Settings(**{**settings.__dict__, "preconditioner": "deflation",
                          "deflation_cell": 2.0})
    cpu, gpu = fluid.Solver(s, domain), CudaSolver(s, domain)
    host = state.copy()
    device = upload(state)
    for _ in range(10):
        a = cpu.advance(host, 0.01)
        b = gpu.advance(device, 0.01)
        slack = 0 if kernels.SIMULATED else 1
        for mine, theirs in zip(b.steps, a.steps):
            assert abs(mine.iterations - theirs.iterations) <= slack
    out = download(device)
    assert np.array_equal(out.tag, host.tag)
    assert np.abs(out.position - host.position).max() <= 1e-9 * np.abs(host.position).max()
    assert np.abs(out.pressure - host.pressure).max() <= 1e-9 * host.pressure.max()


def column_2d_surfaces():
    """The 2D column of :func:`column_2d` with surface walls (no wall
    particles) in a tank long enough for them (two Laplacian radii), and its
    block a fixed box surface (body 0)."""
    s = fluid.Settings(spacing=0.05, dimension=2, walls="surfaces", **SETTINGS)
    water = fluid.fill_box((0, 0, 0), (0.15, 0, 0.25), s.lattice)
    domain = fluid.tank_domain((0, 0, 0), (0.4, 0, 0), 0.3, s.lattice)
    return water, s, domain, [(0, fluid.Box((0.25, 0.0, 0.05), (0.1, 1.0, 0.1)))]


def block_3d_surfaces():
    """The 3D block of :func:`block_3d` on a surface floor with open ends,
    beside a fixed box (body 0) it spreads against."""
    s = fluid.Settings(spacing=0.1, dimension=3, walls="surfaces", **SETTINGS)
    water = fluid.fill_box((0, 0, 0), (0.2, 0.3, 0.3), s.lattice)
    domain = fluid.tank_domain((0, 0, 0), (0.5, 0.5, 0), 0.05, s.lattice,
                               open_ends=(True, True))
    return water, s, domain, [(0, fluid.Box((0.35, 0.15, 0.1), (0.1, 0.1, 0.2)))]


@pytest.mark.parametrize("scene", [column_2d_surfaces, block_3d_surfaces])
def test_surface_walls_match_the_cpu(scene, record_property):
    """20 steps of 0.01 s with the faces and a fixed box as surfaces: the same
    particles, positions and pressures within 1e-9, the box's wrench too."""
    state, settings, domain, boxes = scene()
    cpu = fluid.Solver(settings, domain, fixed_boxes=boxes)
    gpu = CudaSolver(settings, domain, fixed_boxes=boxes)
    host = state.copy()
    device = upload(state)
    frames = fluid.BodyFrames.at_rest([boxes[0][1].center])
    peak = worst = 0.0
    for _ in range(20):
        a = cpu.advance(host, 0.01, frames)
        b = gpu.advance(device, 0.01, frames)
        assert [s.unknowns for s in b.steps] == [s.unknowns for s in a.steps]
        scale = np.abs(a.force).max()
        peak = max(peak, scale)
        difference = float(np.abs(b.force - a.force).max())
        assert difference <= 1e-9 * max(scale, 1e-30)
        assert np.abs(b.torque - a.torque).max() <= 1e-9 * max(np.abs(a.torque).max(), 1e-30)
        worst = max(worst, difference)
    out = download(device)
    record_differences(record_property, out, host)
    record_property("substeps", host.step)
    record_property("box force difference", worst / peak)
    assert peak > 1.0, "the water is meant to reach the box (N, N/m in 2D)"
    assert out.removed == host.removed and out.step == host.step
    assert np.array_equal(out.tag, host.tag)
    assert np.abs(out.position - host.position).max() <= 1e-9 * np.abs(host.position).max()
    assert np.abs(out.velocity - host.velocity).max() <= 1e-9 * np.abs(host.velocity).max()
    assert np.abs(out.pressure - host.pressure).max() <= 1e-9 * host.pressure.max()
    assert np.array_equal(out.free_surface, host.free_surface)


def test_surface_walls_refuse_wall_particles_on_the_device():
    state, settings, domain = column_2d()
    s = fluid.Settings(**{**settings.__dict__, "walls": "surfaces"})
    gpu = CudaSolver(s, fluid.tank_domain((0, 0, 0), (0.4, 0, 0), 0.3, s.lattice))
    with pytest.raises(ValueError, match="takes no WALL particles"):
        gpu.step(upload(state), 0.01)


@pytest.mark.slow
def test_every_kernel_compiles_for_a_device():
    """benchmarks/gpu_compile.py: each kernel, at the argument types the
    scenes launch it with, compiled to PTX for an H100 (compute capability
    9.0) by libNVVM — what the simulator cannot check. Needs nvidia-nvvm and
    nvidia-cuda-nvrtc (the ``cuda`` extra), not a GPU."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).parents[2] / "benchmarks" / "gpu_compile.py"
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    if run.returncode == 2:
        # libNVVM is an optional extra ('.[cuda]', 300 MB): without it there is
        # no device compiler to check with; the script says which part is missing
        pytest.skip("no device compiler here: " + run.stdout.strip().splitlines()[-1])
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "0 failed; not launched by the scenes: none" in run.stdout
