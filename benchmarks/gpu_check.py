"""The GPU machine's one prepared check: the GPU tests on the device, the 3D
dam break's cost on the GPU and on the CPU of the same machine, and the
GPU's dam-break front against the CPU's (docs/explanation/gpu.md).

    python benchmarks/gpu_check.py [--sizes 250000 1000000 4000000 16000000]
                                   [--cpu-sizes 250000 1000000] [--budget 450]

Writes ``gpu_check.json`` and ``gpu_check.md`` (a table) under ``$OUT`` when
it is set, else under ``benchmarks/results/``, after every part, so that a
run stopped by its time limit keeps what it measured. Parts that would not
end within ``--budget`` seconds are skipped and say so. Under Numba's CUDA
simulator (``NUMBA_ENABLE_CUDASIM=1``, tests/cosim/test_device.py rehearses it
so) it runs at tiny sizes; its figures then mean nothing.

Case 4 runs with the fluid on the GPU (``numerics.device = "cuda"``) at the
paper preset, and then at l0 = 0.05 m for as long as the budget allows,
with Jacobi-PCG (as its CPU reference run) and MuJoCo (the GPU
machines have no PyBullet: its wheel travels with the checkout); its
displacements are to be compared with a CPU run of the same scene
(``--case4-cpu`` runs that one, on a machine without a GPU too).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

# the check is for the device: without this the tests' conftest would pick the simulator
os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "0")

import numpy as np  # noqa: E402
from numba import config, cuda  # noqa: E402

import fluid  # noqa: E402
from fluid.gpu import CudaSolver  # noqa: E402
from fluid.gpu.memory import DeviceBytes  # noqa: E402
from fluid.gpu.solver import download, upload  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
#: the dam break of benchmarks/fluid_step.py: a column 0.5 × 0.5 × 1.0 m in a
#: tank 2.0 × 0.5 m with walls 1.2 m high
COLUMN = (0.5, 0.5, 1.0)
TANK = (2.0, 0.5, 1.2)
#: the dam break's settings (each run sets its preconditioner)
SETTINGS = dict(dimension=3, preconditioner="jacobi")
#: Case 4 on the device: Jacobi (what its CPU reference run,
#: benchmarks/reference/case4_cpu.json, used) and an engine the GPU machines can have
CASE4_ON_DEVICE = ('numerics.preconditioner="jacobi"', 'rigid.backend="mujoco"')


def out_dir() -> str:
    """Where the figures go: ``$OUT``, or benchmarks/results."""
    path = os.environ.get("OUT") or os.path.join(HERE, "results")
    os.makedirs(path, exist_ok=True)
    return path


def dam_break(spacing: float):
    """(state, settings, domain) of the dam break at ``spacing`` (m)."""
    s = fluid.Settings(spacing=spacing, **SETTINGS)
    water = fluid.fill_box((0, 0, 0), COLUMN, s.lattice)
    walls, domain = fluid.tank((0, 0, 0), (TANK[0], TANK[1], 0), TANK[2], s.lattice)
    return fluid.concatenate([water, walls]), s, domain


def dam_break_count(spacing: float) -> int:
    """Particles of :func:`dam_break` at ``spacing``, counted without making them."""
    lattice = fluid.Settings(spacing=spacing, **SETTINGS).lattice
    return (fluid.fill_boxes_count([fluid.WaterBox((0, 0, 0), COLUMN)], lattice)
            + fluid.tank_count((0, 0, 0), (TANK[0], TANK[1], 0), TANK[2], lattice))


def spacing_for(target: int, count=dam_break_count, coarsest: float = 0.5,
                iterations: int = 40) -> float:
    """The spacing (m, at most ``coarsest``) at which ``count(spacing)``
    particles (the dam break's by default) are about ``target``, by
    ``iterations`` bisections (where the count jumps past ``target``, which
    side is taken depends on them)."""
    lo, hi = 1e-3, coarsest
    for _ in range(iterations):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if count(mid) < target else (mid, hi)
    return math.sqrt(lo * hi)


def dt_for(spacing: float) -> float:
    """The step (s) the dam-break benchmarks take: Courant 0.2 at √(2 g H)."""
    return 0.2 * spacing / math.sqrt(2 * 9.81 * COLUMN[2])


def device_memory_used() -> int:
    """Bytes in use on the device (its total less its free memory; 0 under
    the simulator, which has no memory of its own)."""
    free, total = cuda.current_context().get_memory_info()
    return int(total - free) if math.isfinite(total) else 0


def time_steps(solver, state, dt: float, warmup: int, steps: int, on_device: bool) -> dict:
    """Seconds per step (median), CG iterations and memory over ``steps``
    steps after ``warmup`` steps."""
    for _ in range(warmup):
        solver.step(state, dt)
    seconds, iterations, memory = [], [], []
    for _ in range(steps):
        started = time.perf_counter()
        info = solver.step(state, dt)
        if on_device:
            cuda.synchronize()
            memory.append(device_memory_used())
        seconds.append(time.perf_counter() - started)
        iterations.append(info.iterations)
    fluid_count = int(np.count_nonzero((download(state) if on_device else state).kind
                                       == fluid.Kind.FLUID))
    median = float(np.median(seconds))
    row = {"seconds_per_step": median, "cg_iterations": float(np.median(iterations)),
           "fluid": fluid_count, "fluid_particle_steps_per_second": fluid_count / median,
           "stages": {k: float(v) for k, v in info.seconds.items()}}
    if on_device:
        row["device_bytes"] = max(memory)
    return row


def measure(size: int, device: str, warmup: int, steps: int, preconditioner: str) -> dict:
    """One dam break of about ``size`` particles on ``device`` ("cuda" or "cpu")."""
    spacing = spacing_for(size)
    state, s, domain = dam_break(spacing)
    s = fluid.Settings(**{**s.__dict__, "preconditioner": preconditioner})
    built = time.perf_counter()
    with DeviceBytes() as counted:
        if device == "cuda":
            solver, run_state = CudaSolver(s, domain), upload(state)
        else:
            solver, run_state = fluid.Solver(s, domain), state
        row = time_steps(solver, run_state, dt_for(spacing), warmup, steps, device == "cuda")
    if device == "cuda":
        row["counted_peak_bytes"] = counted.peak
    return {"device": device, "preconditioner": preconditioner, "particles": state.size,
            "spacing": spacing, **row, "wall_seconds": time.perf_counter() - built}


def front(state: fluid.ParticleState) -> float:
    """The dam break's front: the largest x of the FLUID (m)."""
    return float(state.position[state.kind == fluid.Kind.FLUID, 0].max())


def fronts(size: int, model_time: float) -> dict:
    """The front after ``model_time`` (s) on the GPU and on the CPU."""
    spacing = spacing_for(size)
    state, s, domain = dam_break(spacing)
    dt = dt_for(spacing)
    steps = max(1, round(model_time / dt))
    cpu_state = state.copy()
    cpu = fluid.Solver(s, domain)
    gpu, device = CudaSolver(s, domain), upload(state)
    for _ in range(steps):
        cpu.advance(cpu_state, dt)
        gpu.advance(device, dt)
    on_gpu, on_cpu = front(download(device)), front(cpu_state)
    return {"particles": state.size, "spacing": spacing, "model_time": steps * dt,
            "front_gpu": on_gpu, "front_cpu": on_cpu,
            "difference": abs(on_gpu - on_cpu) / on_cpu, "bound": 0.005}


#: the CPU run of Case 4 as the GPU runs it (``--case4-cpu``), kept with the
#: checkout so that the GPU machine compares with it
CASE4_REFERENCE = os.path.join(HERE, "reference", "case4_cpu.json")
#: model seconds between the displacements a coupled run keeps
HISTORY_EVERY = 0.05


def same_scene(scene) -> str:
    """The hash of ``scene`` on the CPU: a GPU run's and its CPU reference's agree."""
    from cosim import override
    from cosim.schema import scene_hash

    return scene_hash(override(scene, ['numerics.device="cpu"']))


def coupled(scene, budget: float) -> dict:
    """Run a coupled scene for at most ``budget`` wall seconds: how far it
    got, how fast, and each block's displacement (m) from its start, also
    every HISTORY_EVERY model seconds and at the end time."""
    from cosim.simulation import Simulation

    sim = Simulation(scene)
    start = sim.frames.center.copy()
    end = scene.info.end_time
    history = []

    def moved() -> dict:
        return {b.name: (sim.frames.center[k] - start[k]).tolist()
                for k, b in enumerate(sim.blocks)}

    started = time.perf_counter()
    while sim.time < end - 1e-9 and time.perf_counter() - started < budget:
        sim.step(min(scene.numerics.dt, end - sim.time))
        if sim.time >= HISTORY_EVERY * (len(history) + 1) - 1e-9:
            history.append({"time": sim.time, "displacement": moved()})
    wall = time.perf_counter() - started
    if sim.time >= end - 1e-9 and (not history or history[-1]["time"] < sim.time):
        history.append({"time": sim.time, "displacement": moved()})
    return {"scene": scene.info.name, "scene_hash": same_scene(scene),
            "device": scene.settings.device, "spacing": scene.settings.spacing,
            "particles": sim.state.size, "model_time": sim.time, "end_time": end,
            "complete": sim.time >= end - 1e-9, "wall_seconds": wall,
            "model_seconds_per_wall_minute": 60.0 * sim.time / wall,
            "displacement": moved(), "history": history}


def against_reference(run: dict, path: str = CASE4_REFERENCE) -> dict | None:
    """The GPU run's displacements against its CPU reference at the latest
    model time both kept: the largest difference (m) and the largest
    displacement; None without a reference of the same scene."""
    if "history" not in run or not os.path.exists(path):
        return None
    with open(path) as fh:
        reference = json.load(fh)
    if reference.get("scene_hash") != run["scene_hash"]:
        return None
    times = {round(h["time"], 9): h for h in reference["history"]}
    common = [h for h in run["history"] if round(h["time"], 9) in times]
    if not common:
        return None
    mine = common[-1]
    theirs = times[round(mine["time"], 9)]
    diff = max(float(np.linalg.norm(np.subtract(d, theirs["displacement"][n])))
               for n, d in mine["displacement"].items())
    largest = max(float(np.linalg.norm(d)) for d in theirs["displacement"].values())
    return {"time": mine["time"], "largest_difference": diff, "largest_displacement": largest}


def case4(device: str, spacing: float | None, scene_file: str | None, budget: float) -> dict:
    """Case 4 at the paper preset (``spacing`` overrides l0) on ``device``, or
    the scene of ``scene_file`` (the rehearsal's); a scene that cannot run
    here (no MuJoCo) is reported, not raised."""
    import cosim

    changes = [f'numerics.device="{device}"']
    if spacing:
        changes.append(f"numerics.spacing={spacing}")
    try:
        if scene_file:
            scene = cosim.override(cosim.load_scene(scene_file), changes)
        else:
            scene = cosim.case("case4", "paper", [*CASE4_ON_DEVICE, *changes])
    except cosim.SceneError as err:
        return {"not_run": str(err)}
    row = coupled(scene, budget)
    row["against_cpu"] = against_reference(row) if device == "cuda" else None
    return row


def run_tests() -> dict:
    """The GPU tests on this machine's device (in this process: the kernels
    they compile are the ones the benchmark then uses)."""
    import pytest

    class Count:
        def __init__(self):
            self.outcomes = {}

        def pytest_runtest_logreport(self, report):
            if report.when == "call" or report.outcome != "passed":
                self.outcomes[report.nodeid] = report.outcome

    count = Count()
    code = pytest.main(["-q", "-p", "no:cacheprovider", os.path.join(HERE, os.pardir, "tests",
                                                                    "fluid", "test_gpu.py")],
                       plugins=[count])
    return {"exit_code": int(code), "outcomes": count.outcomes}


def table(results: dict) -> str:
    """The figures as a Markdown table."""
    lines = [f"GPU check, {results['date']}, {results['device']}", "",
             "| path | preconditioner | particles | fluid | l0 (m) | s/step | CG it "
             "| fluid particle-steps/s | device MB in use | counted peak MB |",
             "|---" * 10 + "|"]
    for r in results["dam_break"]:
        mb = f"{r['device_bytes'] / 2**20:,.0f}" if "device_bytes" in r else ""
        peak = (f"{r['counted_peak_bytes'] / 2**20:,.0f}" if "counted_peak_bytes" in r
                else "")
        lines.append(f"| {r['device']} | {r['preconditioner']} | {r['particles']:,} "
                     f"| {r['fluid']:,} | {r['spacing']:.4f} | {r['seconds_per_step']:.3f} "
                     f"| {r['cg_iterations']:.0f} "
                     f"| {r['fluid_particle_steps_per_second']:,.0f} | {mb} | {peak} |")
    for c in results.get("case4", []):
        if "not_run" in c:
            lines += ["", f"Case 4 not run: {c['not_run']}"]
            continue
        moved = ", ".join(f"{n} {np.linalg.norm(d):.3f} m" for n, d in c["displacement"].items())
        lines += ["", f"{c['scene']} on {c['device']} at l0 = {c['spacing']:g} m "
                  f"({c['particles']:,} particles): {c['model_time']:.3f} of {c['end_time']:g} s "
                  f"in {c['wall_seconds']:.0f} s ({c['model_seconds_per_wall_minute']:.3f} model "
                  f"s per wall minute); displacements {moved}"]
        versus = c.get("against_cpu")
        if versus:
            lines.append(f"against the CPU run at t = {versus['time']:.3f} s: displacements "
                         f"{versus['largest_difference']:.4f} m apart at the most (largest "
                         f"displacement {versus['largest_displacement']:.4f} m)")
    f = results.get("front")
    if f:
        lines += ["", f"Front after {f['model_time']:.3f} s ({f['particles']:,} particles): "
                  f"GPU {f['front_gpu']:.4f} m, CPU {f['front_cpu']:.4f} m, "
                  f"difference {f['difference']:.2%} (bound {f['bound']:.1%})"]
    tests = results.get("tests")
    if tests:
        passed = sum(o == "passed" for o in tests["outcomes"].values())
        lines += ["", f"GPU tests on the device: {passed} of {len(tests['outcomes'])} passed "
                  f"(pytest exit code {tests['exit_code']})"]
    lines += ["", *[f"Skipped: {s}" for s in results["skipped"]]]
    return "\n".join(lines) + "\n"


def save(results: dict) -> None:
    """The JSON and the table under :func:`out_dir`, now."""
    path = out_dir()
    with open(os.path.join(path, "gpu_check.json"), "w") as fh:
        json.dump(results, fh, indent=1)
    with open(os.path.join(path, "gpu_check.md"), "w") as fh:
        fh.write(table(results))


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+",
                        default=[250_000, 1_000_000, 4_000_000, 16_000_000])
    parser.add_argument("--cpu-sizes", type=int, nargs="*", default=[250_000, 1_000_000])
    parser.add_argument("--front-size", type=int, default=50_000)
    parser.add_argument("--front-time", type=float, default=0.3, help="model seconds")
    parser.add_argument("--steps", type=int, default=3, help="timed steps per size")
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--budget", type=float, default=450.0, help="seconds in all")
    parser.add_argument("--skip-tests", action="store_true")
    parser.add_argument("--case4-budget", type=float, default=150.0,
                        help="wall seconds for Case 4 at the paper preset")
    parser.add_argument("--fine-spacing", type=float, default=0.05,
                        help="Case 4's finer l0 (m), run with what the budget leaves; 0: none")
    parser.add_argument("--case4-cpu", action="store_true",
                        help="only Case 4 on the CPU, the GPU run's reference, into "
                        "benchmarks/reference/case4_cpu.json (--case4-budget: its wall seconds)")
    parser.add_argument("--case-scene", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.case4_cpu:
        row = case4("cpu", None, args.case_scene, args.case4_budget)
        print(json.dumps({k: v for k, v in row.items() if k != "history"}, indent=1))
        path = (os.path.join(out_dir(), "gpu_check_case4_cpu.json") if args.case_scene
                else CASE4_REFERENCE)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w") as fh:
            json.dump(row, fh, indent=1)
        return row
    started = time.perf_counter()
    name = getattr(cuda.get_current_device(), "name", "the CUDA simulator")
    results = {"date": time.strftime("%Y-%m-%d"), "simulated": bool(config.ENABLE_CUDASIM),
               "device": name.decode() if isinstance(name, bytes) else str(name),
               "cpu_cores": os.cpu_count(), "python": platform.python_version(),
               "dam_break": [], "case4": [], "skipped": []}

    def left() -> float:
        return args.budget - (time.perf_counter() - started)

    if not args.skip_tests:
        results["tests"] = run_tests()
        save(results)
    results["front"] = fronts(args.front_size, args.front_time)
    save(results)
    results["case4"].append(case4("cuda", None, args.case_scene, min(args.case4_budget, left())))
    save(results)
    # the targets' runs first (the GPU with Jacobi, the CPU beside it), then
    # deflation on the GPU with the time left: which solver is faster there
    for device, sizes, preconditioners in (("cuda", args.sizes, ("jacobi",)),
                                           ("cpu", args.cpu_sizes, ("deflation", "jacobi")),
                                           ("cuda", args.sizes, ("deflation",))):
        last = None
        for size in sizes:
            for preconditioner in preconditioners:
                # a run costs about its steps and set-up in proportion to its size
                guess = 0.0 if last is None else last["wall_seconds"] * size / last["particles"]
                if guess > left():
                    results["skipped"].append(f"{device} {preconditioner} at {size:,} particles: "
                                              f"about {guess:.0f} s, {left():.0f} s left")
                    continue
                row = measure(size, device, args.warmup, args.steps, preconditioner)
                results["dam_break"].append(row)
                last = row
                save(results)
                print(f"{device} {preconditioner}: {row['particles']:,} particles, "
                      f"{row['seconds_per_step']:.3f} s/step", flush=True)
    if args.fine_spacing and left() > 30:
        results["case4"].append(case4("cuda", args.fine_spacing, args.case_scene, left() - 20))
    elif args.fine_spacing:
        results["skipped"].append(f"Case 4 at l0 = {args.fine_spacing} m: {left():.0f} s left")
    results["seconds"] = time.perf_counter() - started
    save(results)
    print(table(results))
    return results


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
