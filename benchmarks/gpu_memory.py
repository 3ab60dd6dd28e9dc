"""The device memory a GPU step holds, counted array by array (no GPU needed).

Runs a closed tank filled with water to 90 % of its height (most particles
fluid rows with full neighbourhoods: the dense end of what a scene holds) at
each size on the GPU path (under Numba's CUDA simulator unless
NUMBA_ENABLE_CUDASIM=0 is set and a GPU is there) with every device array
counted (fluid.gpu.memory.DeviceBytes), and prints per size: particles,
neighbour-list entries per particle, PPE unknowns per particle, the state,
what a step leaves held and the peak within a step, in bytes per particle.
With ``--walls surfaces`` the tank's walls are surfaces, its particles all
fluid. Writes ``gpu_memory_<d>d[_surfaces].json`` under ``$OUT`` (else
benchmarks/results).

    python benchmarks/gpu_memory.py [--dimension 3] [--sizes 2000 8000] [--steps 2]
                                    [--walls particles|surfaces]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")

from gpu_check import out_dir, spacing_for  # noqa: E402

import fluid  # noqa: E402
from fluid.gpu import CudaSolver  # noqa: E402
from fluid.gpu.memory import DeviceBytes  # noqa: E402
from fluid.gpu.solver import upload  # noqa: E402


#: the tank (m, 1 m wide in 3D) and the water's share of its height
TANK, FILLED = 1.0, 0.9


def full_tank(dimension: int, spacing: float, walls: str = "particles"):
    """(state, settings, domain) of the tank filled to FILLED at ``spacing`` (m)."""
    s = fluid.Settings(spacing=spacing, dimension=dimension, preconditioner="jacobi",
                       walls=walls)
    width = TANK if dimension == 3 else 0.0
    water = fluid.fill_box((0, 0, 0), (TANK, width, FILLED * TANK), s.lattice)
    if walls == "surfaces":
        return water, s, fluid.tank_domain((0, 0, 0), (TANK, width, 0), TANK, s.lattice)
    particles, domain = fluid.tank((0, 0, 0), (TANK, width, 0), TANK, s.lattice)
    return fluid.concatenate([water, particles]), s, domain


def full_tank_count(dimension: int, spacing: float, walls: str = "particles") -> int:
    """Particles of :func:`full_tank`, counted without making them."""
    lattice = fluid.Settings(spacing=spacing, dimension=dimension).lattice
    width = TANK if dimension == 3 else 0.0
    water = fluid.fill_boxes_count([fluid.WaterBox((0, 0, 0), (TANK, width, FILLED * TANK))],
                                   lattice)
    if walls == "surfaces":
        return water
    return water + fluid.tank_count((0, 0, 0), (TANK, width, 0), TANK, lattice)


def list_entries(state) -> int:
    """Entries of the state's neighbour lists (the full list and its cut)."""
    rows = state.neighbors
    return int(rows.index.shape[0] + (rows.near.index.shape[0] if rows.near is not None else 0))


def measure(dimension: int, size: int, steps: int, walls: str = "particles") -> dict:
    """The full tank of about ``size`` particles: its device bytes over ``steps`` steps."""
    spacing = spacing_for(size, lambda l0: full_tank_count(dimension, l0, walls), coarsest=0.2,
                          iterations=30)
    state, settings, domain = full_tank(dimension, spacing, walls)
    solver = CudaSolver(settings, domain)
    with DeviceBytes() as counted:
        device = upload(state)
        resident = counted.live
        peaks, unknowns = [], []
        for _ in range(steps):
            counted.restart_peak()
            info = solver.step(device, 0.1 * spacing)
            peaks.append(counted.peak)
            unknowns.append(info.unknowns)
        held = counted.live
    n = device.size
    return {"dimension": dimension, "walls": walls, "particles": n, "spacing": spacing,
            "entries_per_particle": list_entries(device) / n, "unknowns": unknowns[-1],
            "state_bytes": resident, "held_bytes": held,
            "peak_bytes": max(peaks), "peak_bytes_per_particle": max(peaks) / n,
            "held_bytes_per_particle": held / n}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dimension", type=int, choices=(2, 3), default=3)
    parser.add_argument("--sizes", type=int, nargs="+", default=[2000, 8000])
    parser.add_argument("--steps", type=int, default=2)
    parser.add_argument("--walls", choices=("particles", "surfaces"), default="particles")
    args = parser.parse_args(argv)
    rows = []
    print("| dimension | particles | list entries per particle | unknowns per particle "
          "| state B/particle | held after a step B/particle | peak in a step B/particle |")
    print("|---|---|---|---|---|---|---|")
    for size in args.sizes:
        r = measure(args.dimension, size, args.steps, args.walls)
        rows.append(r)
        print(f"| {args.dimension}D | {r['particles']:,} | {r['entries_per_particle']:.1f} "
              f"| {r['unknowns'] / r['particles']:.2f} "
              f"| {r['state_bytes'] / r['particles']:.0f} | {r['held_bytes_per_particle']:.0f} "
              f"| {r['peak_bytes_per_particle']:.0f} |", flush=True)
    suffix = "_surfaces" if args.walls == "surfaces" else ""
    with open(os.path.join(out_dir(), f"gpu_memory_{args.dimension}d{suffix}.json"), "w") as fh:
        json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
