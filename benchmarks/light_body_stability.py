"""Where staggered coupling breaks: a light box dropped into water.

A 0.6 × 0.3 m box (2D, l0 = 0.05 m) is released 0.2 m above still water 1 m
deep (:func:`cosim.studies.validation.drop_light_box`) for each density, coupling step
``numerics.dt`` and rigid substep count; each run is reported as stable (with
its draught error and heave), unsettled (still heaving more than 5 cm at the
end) or as the time at which the run stopped with a SimulationError. Prints a table and writes ``benchmarks/results/light_body_stability.json``.

    python benchmarks/light_body_stability.py [--densities 300 150 100 50]
"""

from __future__ import annotations

import argparse
import json
import os
import time

from cosim.studies.validation import drop_light_box

RESULTS = os.path.join(os.path.dirname(__file__), "results")
#: a run that ends still heaving more than this (m, std over its last third) has not settled
SETTLED_HEAVE = 0.05


def outcome(run: dict) -> str:
    """"stable", "unsettled" (heave above :data:`SETTLED_HEAVE`) or where it blew up."""
    if run["status"] != "stable":
        return f"blew up at t = {run['time']:.2f} s"
    return "stable" if run["heave"] < SETTLED_HEAVE else "unsettled"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--densities", type=float, nargs="+", default=[300.0, 150.0, 100.0, 50.0])
    parser.add_argument("--dts", type=float, nargs="+", default=[0.001, 0.002, 0.004, 0.008])
    parser.add_argument("--substeps", type=int, nargs="+", default=[1, 4])
    parser.add_argument("--end", type=float, default=3.0, help="simulated seconds per run")
    args = parser.parse_args()
    rows = []
    print("density  dt(s)   substeps  outcome                       draught err  heave(m)  wall(s)")
    for density in args.densities:
        for dt in args.dts:
            for substeps in args.substeps:
                start = time.perf_counter()
                out = drop_light_box(density, dt, substeps, end_time=args.end)
                wall = time.perf_counter() - start
                result = outcome(out)
                error = out["draught"] / out["expected"] - 1
                print(f"{density:7.0f}  {dt:6.4f}  {substeps:8d}  {result:28s}  "
                      f"{error:+10.1%}  {out['heave']:8.4f}  {wall:7.1f}", flush=True)
                rows.append({"density": density, "dt": dt, "substeps": substeps,
                             "wall_s": wall, **out})
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "light_body_stability.json"), "w") as fh:
        json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
