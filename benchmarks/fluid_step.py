"""Cost of one MPS step on a 3D dam break, at about 25k, 50k, 100k and 200k particles.

Prints a table and writes ``benchmarks/results/fluid_step.json``: seconds per
step split by stage (neighbour search, explicit part, PPE assembly, PPE solve,
correction), CG iterations, particle-steps per second, peak memory per particle,
and the growth exponent of the cost from the smallest to the largest size.
Each size runs in its own process so that its peak memory is its own.

    python benchmarks/fluid_step.py [--sizes 25000 50000 100000 200000] [--steps 20]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
import tracemalloc

import numpy as np

import fluid
from fluid.solver import STAGES

OUT = os.path.join(os.path.dirname(__file__), "results", "fluid_step.json")


def dam_break_3d(spacing: float, **settings):
    """A column 0.5 × 0.5 × 1.0 m in a tank 2.0 × 0.5 m, walls 1.2 m high."""
    s = fluid.Settings(spacing=spacing, dimension=3, **settings)
    walls, domain = fluid.tank((0, 0, 0), (2.0, 0.5, 0), 1.2, spacing, 3, s.wall_layers,
                               s.max_radius)
    water = fluid.fill_box((0, 0, 0), (0.5, 0.5, 1.0), spacing, 3)
    return fluid.concatenate([water, walls]), fluid.Solver(s, domain)


def spacing_for(target: int) -> float:
    """The spacing whose dam break has about ``target`` particles."""
    lo, hi = 0.005, 0.1
    for _ in range(30):
        mid = math.sqrt(lo * hi)
        state, _ = dam_break_3d(mid)
        lo, hi = (mid, hi) if state.size > target else (lo, mid)
    return math.sqrt(lo * hi)


def measure(spacing: float, steps: int) -> dict:
    """Time ``steps`` steps (after the flow has started) of the dam break at ``spacing``."""
    tracemalloc.start()
    state, solver = dam_break_3d(spacing)
    dt = 0.2 * spacing / math.sqrt(2 * 9.81 * 1.0)
    for _ in range(5):
        info = solver.step(state, dt)
    # NumPy allocations are traced; the four PCG vectors allocated inside Numba are not
    peak = tracemalloc.get_traced_memory()[1] + 4 * 8 * info.unknowns
    tracemalloc.stop()
    seconds = dict.fromkeys(STAGES, 0.0)
    iterations = []
    clock = time.perf_counter()
    for _ in range(steps):
        info = solver.step(state, dt)
        for k in STAGES:
            seconds[k] += info.seconds[k] / steps
        iterations.append(info.iterations)
    total = (time.perf_counter() - clock) / steps
    return {
        "particles": state.size, "fluid": state.count(fluid.Kind.FLUID), "spacing": spacing,
        "seconds_per_step": total, "stages": seconds,
        "cg_iterations": float(np.median(iterations)), "unknowns": info.unknowns,
        "particle_steps_per_second": state.size / total,
        "peak_bytes_per_particle": peak / state.size,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[25000, 50000, 100000, 200000])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--one", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.one, args.steps)))
        return
    # a first process compiles every kernel into the cache, so that the measured
    # processes load them and their peak memory is the simulation's
    subprocess.run([sys.executable, __file__, "--one", "0.1", "--steps", "1"],
                   capture_output=True, check=True)
    rows = []
    for size in args.sizes:
        one = ["--one", repr(spacing_for(size)), "--steps", str(args.steps)]
        out = subprocess.run([sys.executable, __file__, *one], capture_output=True, text=True,
                             check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    header = (f"{'particles':>9} {'fluid':>7} {'s/step':>7} "
              + " ".join(f"{k[:9]:>9}" for k in STAGES)
              + f" {'CG it':>6} {'p-steps/s':>10} {'B/part':>7}")
    print(header)
    for r in rows:
        print(f"{r['particles']:9d} {r['fluid']:7d} {r['seconds_per_step']:7.3f} "
              + " ".join(f"{r['stages'][k]:9.4f}" for k in STAGES)
              + f" {r['cg_iterations']:6.0f} {r['particle_steps_per_second']:10.0f}"
              f" {r['peak_bytes_per_particle']:7.0f}")
    first, last = rows[0], rows[-1]
    exponent = (math.log(last["seconds_per_step"] / first["seconds_per_step"])
                / math.log(last["particles"] / first["particles"]))
    print(f"cost grows as N^{exponent:.2f} from {first['particles']} to {last['particles']}")
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, "w") as fh:
        json.dump({"rows": rows, "exponent": exponent, "threads": os.cpu_count()}, fh, indent=1)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
