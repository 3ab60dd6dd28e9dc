"""Case 4 at the paper preset (l0 = 0.1 m, 41 m channel, 5.5 s) on this machine.

Prints wall time, particles over time, fluid substeps and the share of time in
coupling + rigid (target ≤ 5 %), and writes ``benchmarks/results/case4_paper.json``.
The run's HDF5 output goes to a temporary file, as a user's run would write it.

    python benchmarks/case4_paper.py [--preset paper] [--end-time 5.5]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import cosim
from cosim.cases import resolve

OUT = os.path.join(os.path.dirname(__file__), "results", "case4_paper.json")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="paper")
    parser.add_argument("--end-time", type=float, default=None)
    args = parser.parse_args()
    scene = resolve("case4", args.preset)
    rows = []
    started = time.perf_counter()

    def record(sim, report):
        if sim.steps % 20 == 0:
            rows.append({"time": report.time, "particles": report.particles,
                         "wall": time.perf_counter() - started, "substeps": report.substeps,
                         "cg_iterations": report.iterations,
                         "blocks": {k: r.position.round(4).tolist()
                                    for k, r in report.blocks.items()}})
            print(f"t = {report.time:5.2f} s  particles {report.particles:7d}  "
                  f"wall {rows[-1]['wall']:7.1f} s  substeps {report.substeps}", flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        summary = cosim.run(scene, out=os.path.join(tmp, "case4.h5"), progress=False,
                            end_time=args.end_time, callback=record)
    share = summary.coupling_seconds / summary.wall_seconds
    print(f"{summary.steps} steps to {summary.time:.2f} s: {summary.wall_seconds:.0f} s wall "
          f"({summary.wall_seconds / 60:.1f} min), {summary.particles} particles at the end, "
          f"coupling + rigid {share:.2%}, fluid inside blocks {summary.inside_blocks}")
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, "w") as fh:
        json.dump({"preset": args.preset, "wall_seconds": summary.wall_seconds,
                   "coupling_share": share, "steps": summary.steps, "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
