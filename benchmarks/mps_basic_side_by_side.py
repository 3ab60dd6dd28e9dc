"""This solver against MPS-Basic on the same 3D dam break, per fluid particle.

The scene of the comparison: a tank 1.0 × 0.5 × 0.6 m, a column 0.25 × 0.5 ×
0.5 m, l0 = 0.025 m, Δt = 0.001 s. MPS-Basic (github.com/MPS-Basic/MPS-Basic,
built with clang -O3 and OpenMP on 2 threads, its own dam-break settings:
r_e = 3.1 l0 for the number density and the Laplacian, 2.1 l0 for the
gradient) was measured on this machine kind at 24,535 particles (4,851 fluid)
and 0.17 s per step: 28,400 fluid particle-steps per second. Its build
fetches Eigen, yaml-cpp, argparse and a CSV parser from GitHub at configure
time, which this machine cannot reach; pass ``--mps-basic-seconds S
--mps-basic-fluid N`` to compare with a run of your own.

This solver runs the scene at three stencils: its defaults (2.1 l0 for
everything in 3D), MPS-Basic's Laplacian radius (3.1 l0, the density and
gradient at 2.1), and 3.1 l0 for everything. Each is the median of
``--steps`` steps after 20 steps of flow, in its own process.

    python benchmarks/mps_basic_side_by_side.py [--steps 40]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

import fluid

#: MPS-Basic on this machine kind (the figures above)
MPS_BASIC = {"particles": 24_535, "fluid": 4_851, "seconds_per_step": 0.17}
#: the stencils compared: (label, Settings overrides)
STENCILS = (
    ("this solver's defaults (2.1 / 2.1)", {}),
    ("MPS-Basic's Laplacian 3.1, density 2.1", {"radius_laplacian": 3.1}),
    ("3.1 for every operator", {"radius_laplacian": 3.1, "radius_density": 3.1}),
)


def dam_break(**settings):
    """The side-by-side scene: (state, solver)."""
    s = fluid.Settings(spacing=0.025, dimension=3, **settings)
    walls, domain = fluid.tank((0, 0, 0), (1.0, 0.5, 0), 0.6, s.lattice)
    water = fluid.fill_box((0, 0, 0), (0.25, 0.5, 0.5), s.lattice)
    return fluid.concatenate([water, walls]), fluid.Solver(s, domain)


def measure(settings: dict, steps: int) -> dict:
    """Median seconds per step of ``steps`` steps after 20 steps of flow."""
    state, solver = dam_break(**settings)
    for _ in range(20):
        solver.step(state, 0.001)
    times, iterations = [], []
    for _ in range(steps):
        started = time.perf_counter()
        info = solver.step(state, 0.001)
        times.append(time.perf_counter() - started)
        iterations.append(info.iterations)
    return {"particles": state.size, "fluid": state.count(fluid.Kind.FLUID),
            "seconds_per_step": statistics.median(times),
            "cg_iterations": statistics.median(iterations)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--mps-basic-seconds", type=float, default=MPS_BASIC["seconds_per_step"])
    parser.add_argument("--mps-basic-fluid", type=int, default=MPS_BASIC["fluid"])
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(json.loads(args.one), args.steps)))
        return
    reference = args.mps_basic_fluid / args.mps_basic_seconds
    print(f"MPS-Basic: {args.mps_basic_fluid} fluid, {args.mps_basic_seconds:.3f} s/step = "
          f"{reference:,.0f} fluid particle-steps/s")
    print("| stencil | particles | fluid | s/step | CG it | fluid particle-steps/s | "
          "particle-steps/s | × MPS-Basic per fluid particle |")
    print("|---|---|---|---|---|---|---|---|")
    for label, settings in STENCILS:
        out = subprocess.run([sys.executable, __file__, "--one", json.dumps(settings),
                              "--steps", str(args.steps)], capture_output=True, text=True,
                             check=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        rate = r["fluid"] / r["seconds_per_step"]
        print(f"| {label} | {r['particles']:,} | {r['fluid']:,} | {r['seconds_per_step']:.4f} | "
              f"{r['cg_iterations']:.0f} | {rate:,.0f} | "
              f"{r['particles'] / r['seconds_per_step']:,.0f} | {rate / reference:.1f} |",
              flush=True)


if __name__ == "__main__":
    main()
