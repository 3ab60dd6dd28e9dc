"""What moves the 2D block: its forces, step by step, at each spacing (docs/results/convergence.md).

Runs the 2D analogue of Case 2 (cosim.studies.validation.bore_on_block, the block
free, 2.5 s) at each spacing and splits the block's streamwise motion into
the forces that make it: the fluid's pressure force on its wet faces
(horizontal and vertical), the uplift on its dry bottom face (the uplift
model, cosim.uplift), the floor's normal force and the friction. Prints, per
spacing, their means over three phases (the impact, the early slide, the
late slide) with the block's velocity, and the displacement at the end; a
force that changes with the spacing while the others hold is where the
motion's convergence is lost. ``--no-uplift`` runs without the uplift model.

    python examples/block_forces_2d.py [--spacings 0.1 0.05 0.025] [--no-uplift]
        [--json FILE]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import cosim
from cosim.simulation import Simulation
from cosim.studies.validation import bore_on_block

T_END = 2.5
#: (start, end) s: the impact, the early and the late slide
PHASES = ((0.4, 1.0), (1.0, 1.75), (1.75, T_END))
COLUMNS = ("time", "displacement", "velocity", "pressure_x", "pressure_z", "uplift_z",
           "normal", "friction")


def record(spacing: float, uplift: bool) -> np.ndarray:
    """Per coupling step (K, 8), :data:`COLUMNS`: s, m, m/s and N/m."""
    scene = cosim.override(bore_on_block(spacing, 0.002, T_END, motion="dynamic"),
                           [f"numerics.uplift={'true' if uplift else 'false'}"])
    sim = Simulation(scene)
    start = sim.frames.center[0][0]
    rows = []
    while sim.time < T_END - 1e-9:
        report = sim.step()
        added = sim.last_uplift[0]
        load = sim.last_force[0] - added
        rows.append([sim.time, sim.frames.center[0][0] - start, sim.frames.velocity[0][0],
                     load[0], load[2], added[2],
                     sum(c.normal_force for c in report.contacts),
                     sum(float(np.linalg.norm(c.friction_force)) for c in report.contacts)])
    return np.array(rows)


def phase_means(rows: np.ndarray) -> list[dict]:
    """The mean of every column but time over each of :data:`PHASES`."""
    out = []
    for lo, hi in PHASES:
        inside = (rows[:, 0] > lo) & (rows[:, 0] <= hi)
        means = rows[inside].mean(axis=0)
        out.append({"phase": [lo, hi]} | {c: float(v) for c, v in zip(COLUMNS[1:], means[1:])})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spacings", type=float, nargs="+", default=[0.1, 0.05, 0.025])
    parser.add_argument("--no-uplift", action="store_true", help="run without the uplift model")
    parser.add_argument("--json", help="write the phase means and displacements to this file")
    args = parser.parse_args()
    results = []
    print("l0 (m)  phase (s)     v (m/s)  pressure x  pressure z  uplift z  normal  friction"
          "  (N/m)", flush=True)
    for spacing in args.spacings:
        rows = record(spacing, not args.no_uplift)
        phases = phase_means(rows)
        for p in phases:
            print(f"{spacing:6}  {p['phase'][0]:4}–{p['phase'][1]:4}   {p['velocity']:6.2f}  "
                  f"{p['pressure_x']:10.0f}  {p['pressure_z']:10.0f}  {p['uplift_z']:8.0f}  "
                  f"{p['normal']:6.0f}  {p['friction']:8.0f}", flush=True)
        print(f"{spacing:6}  displacement at {T_END} s: {rows[-1, 1]:.4f} m", flush=True)
        results.append({"spacing": spacing, "uplift": not args.no_uplift,
                        "displacement": float(rows[-1, 1]), "phases": phases})
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
