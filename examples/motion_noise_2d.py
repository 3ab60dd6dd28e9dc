"""How much of a block's displacement is round-off: the 2D block under the bore (docs/f4.md).

Runs the 2D analogue of Case 2 (cosim.validation.bore_on_block, the block free,
2.5 s) at each spacing with 1 and 2 Numba threads (the order of the parallel
sums changes with the thread count; each count alone is bit-reproducible) and
with the block shifted downstream by 0, 1 and 2 µm (a change no measurement
could see). Prints each run's displacement at 2.5 s and, per spacing, the
spread (max − min) and standard deviation as fractions of the mean: the floor
below which a change between spacings says nothing about convergence.

    python examples/motion_noise_2d.py [--spacings 0.1 0.05] [--shifts 0 1e-6 2e-6]
"""

from __future__ import annotations

import argparse

import numba
import numpy as np

import cosim
from cosim.simulation import Simulation
from cosim.validation import bore_on_block

T_END = 2.5


def displacement(spacing: float, shift: float, threads: int) -> float:
    """The block's streamwise displacement (m) at T_END with its start moved by
    ``shift`` (m) downstream, on ``threads`` Numba threads."""
    numba.set_num_threads(threads)
    base = bore_on_block(spacing, 0.002, T_END, motion="dynamic")
    x, y, z = base.block[0].center
    sim = Simulation(cosim.override(base, [f"block.b0.center=[{x + shift!r}, {y}, {z}]"]))
    start = sim.frames.center[0][0]
    while sim.time < T_END - 1e-9:
        sim.step()
    return float(sim.frames.center[0][0] - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spacings", type=float, nargs="+", default=[0.1, 0.05])
    parser.add_argument("--shifts", type=float, nargs="+", default=[0.0, 1e-6, 2e-6])
    args = parser.parse_args()
    counts = sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)})
    for spacing in args.spacings:
        values = []
        for threads in counts:
            for shift in args.shifts:
                values.append(displacement(spacing, shift, threads))
                print(f"l0 {spacing:g} m, {threads} thread(s), block shifted {shift * 1e6:g} µm: "
                      f"{values[-1]:.4f} m", flush=True)
        mean, spread = np.mean(values), max(values) - min(values)
        print(f"l0 {spacing:g} m: mean {mean:.4f} m, spread {spread:.4f} m "
              f"({100 * spread / mean:.2f} %), standard deviation "
              f"{100 * np.std(values, ddof=1) / mean:.2f} % over {len(values)} runs", flush=True)


if __name__ == "__main__":
    main()
