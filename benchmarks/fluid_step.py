"""Cost of one MPS step on a 3D dam break, at about 25k, 50k, 100k and 200k particles.

Prints a table and writes ``benchmarks/results/fluid_step.json``: seconds per
step split by stage (neighbour search, explicit part, PPE assembly, PPE solve,
correction), CG iterations, particle-steps and FLUID particle-steps per second,
peak memory per particle,
and the growth exponent of the cost from the smallest to the largest size —
against all particles (the issue's measure), against the fluid particles, and
the exponent that a cost exactly proportional to the fluid would read (the
share of the exponent that is the scene's changing mix of kinds). Each size
runs three times, each in its own process so that its peak memory is its own;
the table gives the median run.

The size grows in one of two ways (``--grow``):
- ``refine``: the same dam break at a finer spacing. The column gets more
  particles deep, so Jacobi-CG needs more iterations (∝ 1/l0) and the fluid's
  share of the particles rises (walls are surfaces): more than linear.
- ``widen``: the spacing fixed (l0 = 0.05 m, 20 particles deep) and the tank
  and column wider — a longer or wider channel at the user's resolution, the
  way Case scenes grow.

``--walls particles surfaces`` measures each size with both wall models
(``numerics.walls``) at the same spacing and width — the sizes are those of
the particle walls, so the fluid is the same and its particle-steps per second
compare directly — and prints their ratio.

    python benchmarks/fluid_step.py [--grow refine widen] [--sizes 25000 ...] [--steps 20]
                                    [--repeat 3] [--walls particles surfaces]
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


WIDEN_SPACING = 0.05


def dam_break_scene(spacing: float, width: float = 0.5, **settings):
    """A column 0.5 × ``width`` × 1.0 m in a tank 2.0 × ``width`` m, walls 1.2 m high
    (wall particles unless ``walls="surfaces"``): (state, settings, domain)."""
    s = fluid.Settings(spacing=spacing, dimension=3, **settings)
    water = fluid.fill_box((0, 0, 0), (0.5, width, 1.0), s.lattice)
    if s.walls == "surfaces":
        return water, s, fluid.tank_domain((0, 0, 0), (2.0, width, 0), 1.2, s.lattice)
    walls, domain = fluid.tank((0, 0, 0), (2.0, width, 0), 1.2, s.lattice)
    return fluid.concatenate([water, walls]), s, domain


def dam_break_3d(spacing: float, width: float = 0.5, **settings):
    """The dam break of :func:`dam_break_scene` and its solver: (state, solver)."""
    state, s, domain = dam_break_scene(spacing, width, **settings)
    return state, fluid.Solver(s, domain)


def _bisect(size_of, target: int, lo: float, hi: float) -> float:
    """The x in [lo, hi] where the increasing ``size_of(x)`` is about ``target``."""
    for _ in range(30):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if size_of(mid) < target else (lo, mid)
    return math.sqrt(lo * hi)


def spacing_for(target: int) -> float:
    """The spacing whose dam break (0.5 m wide) has about ``target`` particles."""
    return 1.0 / _bisect(lambda inv: dam_break_scene(1.0 / inv)[0].size, target, 10.0, 200.0)


def width_for(target: int) -> float:
    """The width (m) whose dam break at ``WIDEN_SPACING`` has about ``target`` particles,
    rounded to whole particles."""
    width = _bisect(lambda w: dam_break_scene(WIDEN_SPACING, w)[0].size, target, 0.05, 20.0)
    return WIDEN_SPACING * max(1, round(width / WIDEN_SPACING))


def measure(spacing: float, width: float, steps: int, walls: str = "particles") -> dict:
    """Time ``steps`` steps (after the flow has started) of the dam break."""
    tracemalloc.start()
    state, solver = dam_break_3d(spacing, width, walls=walls)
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
        "width": width, "walls": walls,
        "seconds_per_step": total, "stages": seconds,
        "cg_iterations": float(np.median(iterations)), "unknowns": info.unknowns,
        "particle_steps_per_second": state.size / total,
        "fluid_particle_steps_per_second": state.count(fluid.Kind.FLUID) / total,
        "peak_bytes_per_particle": peak / state.size,
    }


def median_run(spacing: float, width: float, steps: int, repeat: int,
               walls: str = "particles") -> dict:
    """Measure one size ``repeat`` times, each in a fresh process; return the run
    with the median seconds per step, and every run's seconds per step."""
    one = ["--one", repr(spacing), repr(width), "--steps", str(steps), "--walls", walls]
    runs = []
    for _ in range(repeat):
        out = subprocess.run([sys.executable, __file__, *one], capture_output=True, text=True,
                             check=True)
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    runs.sort(key=lambda r: r["seconds_per_step"])
    return {**runs[len(runs) // 2], "repeats": [r["seconds_per_step"] for r in runs]}


def run_sizes(grow: str, sizes: list[int], steps: int, repeat: int,
              walls: str = "particles") -> dict:
    """Measure every size (the median of ``repeat`` processes) with the wall
    model ``walls``; print the table; return the rows and the growth exponents."""
    rows = []
    for size in sizes:
        spacing, width = ((spacing_for(size), 0.5) if grow == "refine"
                          else (WIDEN_SPACING, width_for(size)))
        rows.append(median_run(spacing, width, steps, repeat, walls))
    print(f"grow: {grow}, walls: {walls}")
    header = (f"{'particles':>9} {'fluid':>7} {'l0 m':>6} {'width':>5} {'s/step':>7} "
              + " ".join(f"{k[:9]:>9}" for k in STAGES)
              + f" {'CG it':>6} {'p-steps/s':>10} {'fluid p/s':>10} {'B/part':>7} {'spread':>6}")
    print(header)
    for r in rows:
        print(f"{r['particles']:9d} {r['fluid']:7d} {r['spacing']:6.4f} {r['width']:5.2f}"
              f" {r['seconds_per_step']:7.3f} "
              + " ".join(f"{r['stages'][k]:9.4f}" for k in STAGES)
              + f" {r['cg_iterations']:6.0f} {r['particle_steps_per_second']:10.0f}"
              f" {r['fluid_particle_steps_per_second']:10.0f}"
              f" {r['peak_bytes_per_particle']:7.0f}"
              f" {(max(r['repeats']) - min(r['repeats'])) / r['seconds_per_step']:6.0%}")
    print("(spread: fastest to slowest of the repeated runs, over the median)")
    if len(rows) < 2:
        return {"rows": rows}
    first, last = rows[0], rows[-1]

    def growth(num, den):
        return math.log(last[num] / first[num]) / math.log(last[den] / first[den])

    exponent = growth("seconds_per_step", "particles")
    fluid_exponent = growth("seconds_per_step", "fluid")
    # what N^x a cost exactly proportional to the fluid particles would read: the
    # part of the all-particle exponent that is the scene's changing mix
    mix_exponent = growth("fluid", "particles")
    share = [r["fluid"] / r["particles"] for r in (first, last)]
    print(f"cost grows as N^{exponent:.2f} from {first['particles']} to {last['particles']}"
          f" particles, as N_fluid^{fluid_exponent:.2f} against the fluid particles;"
          f" a cost ∝ N_fluid would read N^{mix_exponent:.2f}"
          f" (fluid share {share[0]:.0%} → {share[1]:.0%})\n")
    return {"rows": rows, "exponent": exponent, "fluid_exponent": fluid_exponent,
            "mix_exponent": mix_exponent}


def print_ratios(by_walls: dict) -> None:
    """Each size's fluid particle-steps per second of every wall model over
    the first model's (the same fluid: the same spacing and width)."""
    names = list(by_walls)
    print("fluid particle-steps/s: " + " / ".join(names))
    for k, base in enumerate(by_walls[names[0]]["rows"]):
        rates = [by_walls[n]["rows"][k]["fluid_particle_steps_per_second"] for n in names]
        print(f"  {base['fluid']:8d} fluid: " + " / ".join(f"{r:,.0f}" for r in rates)
              + "  (" + ", ".join(f"×{r / rates[0]:.2f}" for r in rates[1:]) + ")")
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grow", nargs="+", choices=("refine", "widen"),
                        default=["refine", "widen"])
    parser.add_argument("--sizes", type=int, nargs="+", default=[25000, 50000, 100000, 200000])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=3,
                        help="processes per size; the median is reported")
    parser.add_argument("--walls", nargs="+", choices=fluid.settings.WALLS,
                        default=["particles"], help="the wall models, each at every size")
    parser.add_argument("--one", type=float, nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(*args.one, args.steps, args.walls[0])))
        return
    # a first process compiles every kernel into the cache, so that the measured
    # processes load them and their peak memory is the simulation's
    subprocess.run([sys.executable, __file__, "--one", "0.1", "0.5", "--steps", "1"],
                   capture_output=True, check=True)
    results = {}
    for grow in args.grow:
        by_walls = {walls: run_sizes(grow, args.sizes, args.steps, args.repeat, walls)
                    for walls in args.walls}
        results[grow] = by_walls[args.walls[0]] if len(args.walls) == 1 else by_walls
        if len(args.walls) > 1:
            print_ratios(by_walls)
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, "w") as fh:
        json.dump({**results, "threads": os.cpu_count()}, fh, indent=1)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
