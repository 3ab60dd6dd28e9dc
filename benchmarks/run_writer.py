"""What writing the per-step rows of a run costs (cosim.output.RunWriter.step).

Writes ``--steps`` steps of Case 4's six blocks with twelve contacts each
(the stack's contacts) into a run file in a temporary folder, its lock file
present as during a run, once with the rows written every step
(``PENDING_STEPS = 1``) and once as the writer keeps them
(:data:`cosim.output.PENDING_STEPS`); prints the mean milliseconds per step
of each, over ``--repeat`` runs (median), and their ratio.

    python benchmarks/run_writer.py [--steps 640] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import numpy as np

import cosim
import cosim.output as output
from cosim.schema import scene_hash
from cosim.simulation import BlockRecord
from rigid import Contact


def mean_ms_per_step(steps: int, pending: int) -> float:
    """Mean ms of RunWriter.step over ``steps`` steps, rows written every
    ``pending`` steps, the close's last write included."""
    scene = cosim.case("case4", "quick")
    names = [b.name for b in scene.block]
    record = BlockRecord(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3),
                         np.zeros(3), np.zeros(3), np.full(4, np.nan), float("nan"))
    contacts = [Contact("b0", "b1", np.zeros(3), np.array([0.0, 0.0, 1.0]), 1.0, np.zeros(3),
                        0.0)] * 12
    saved = output.PENDING_STEPS
    output.PENDING_STEPS = pending
    try:
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, "run.h5")
            open(output.lock_path(path), "w").close()
            writer = output.RunWriter(path, scene, names,
                                      {"run_id": "benchmark", "scene_hash": scene_hash(scene)})
            started = time.perf_counter()
            for k in range(steps):
                writer.step(0.005 * (k + 1), {n: record for n in names}, contacts, [0.5] * 12)
            writer.close(True)
            return 1e3 * (time.perf_counter() - started) / steps
    finally:
        output.PENDING_STEPS = saved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=640)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    every = statistics.median(mean_ms_per_step(args.steps, 1) for _ in range(args.repeat))
    kept = statistics.median(mean_ms_per_step(args.steps, output.PENDING_STEPS)
                             for _ in range(args.repeat))
    print(f"{args.steps} steps, 6 blocks, 12 contacts per step, median of {args.repeat}:")
    print("| rows written | ms per step |")
    print("|---|---|")
    print(f"| every step | {every:.2f} |")
    print(f"| every {output.PENDING_STEPS} steps (the writer's) | {kept:.3f} |")
    print(f"ratio ×{every / kept:.0f}")


if __name__ == "__main__":
    main()
