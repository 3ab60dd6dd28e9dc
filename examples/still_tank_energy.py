"""Where the 2D still tank's spurious motion lives, by wall model (docs/results/stability.md).

The 2D tank of the stability suite (1 m long, 0.5 m of water, l0 = 0.05 m,
dt = 2 ms) held still for ``--duration`` seconds with particle walls and
with surface walls, each from ``--seeds`` starts that differ by a jitter of
1e-4 l0 along x (the motion is chaotic: one run says little). Prints per
model the kinetic energy per unit mass of the fluid (mJ/kg) second by
second, the median over the last half of each step's fastest speed and the
peak speed / √(gH), and the last half's kinetic energy by where the
particles are: how far from the nearer side wall (l0) and how high (near
the floor, in the bulk, within 3 l0 of the top, the top layer).

--suite-start adds the stability suite's own start (no jitter) before the
jittered ones; --relaxation runs each model at each γ of the mixed source
named (``numerics.relaxation_mixed``); --walls picks the models.

    python examples/still_tank_energy.py [--duration 10] [--seeds 3] [--suite-start]
                                         [--relaxation 0.01 0.02] [--walls surfaces]
"""

from __future__ import annotations

import argparse

import numpy as np

from cosim.studies.fluid_problems import still_tank
from fluid import Kind
from fluid.settings import WALLS, Settings

SPACING, DEPTH, LENGTH, DT = 0.05, 0.5, 1.0, 0.002
#: the side-wall distance bins (l0) and the height bands of the table
WALL_BINS = (1.0, 2.0, 4.0)
BANDS = ("floor (< 2 l0)", "bulk", "within 3 l0 of the top", "top layer")


def band_of(z: np.ndarray, top: float) -> np.ndarray:
    """Index into :data:`BANDS` of each height z (m) under the top particle's ``top``."""
    below = (top - z) / SPACING
    return np.where(z < 2 * SPACING, 0, np.where(below < 1, 3, np.where(below < 3, 2, 1)))


def run(walls: str, duration: float, seed: int, relaxation: float) -> dict:
    """One run (seed 0: no jitter): per-second kinetic energy (J/kg), the
    per-step fastest speeds (m/s) and the last half's kinetic energy by (wall
    bin, band)."""
    state, solver = still_tank(2, SPACING, DEPTH, LENGTH, walls=walls,
                               relaxation_mixed=relaxation)
    fluid = np.flatnonzero(state.kind == Kind.FLUID)
    if seed:
        jitter = np.random.default_rng(seed).uniform(-1e-4, 1e-4, fluid.size) * SPACING
        state.position[fluid, 0] += jitter
    energy, fastest, by_place = [], [], {}
    steps = round(duration / DT)
    for k in range(steps):
        solver.step(state, DT)
        fluid = np.flatnonzero(state.kind == Kind.FLUID)
        v2 = (state.velocity[fluid] ** 2).sum(axis=1)
        energy.append(0.5 * v2.mean())
        fastest.append(float(np.sqrt(v2.max())))
        if k >= steps // 2:
            x, z = state.position[fluid, 0], state.position[fluid, 2]
            near = np.digitize(np.minimum(x, LENGTH - x) / SPACING, WALL_BINS)
            band = band_of(z, z.max())
            for w in range(len(WALL_BINS) + 1):
                for b in range(len(BANDS)):
                    here = (near == w) & (band == b)
                    if here.any():
                        by_place.setdefault((w, b), []).append(0.5 * v2[here].mean())
    per_second = round(1.0 / DT)
    return {"energy": [float(np.mean(energy[i:i + per_second]))
                       for i in range(0, steps, per_second)],
            "fastest": np.array(fastest),
            "by_place": {key: float(np.mean(v)) for key, v in by_place.items()}}


def report(walls: str, relaxation: float, runs: list[dict]) -> None:
    """Print one model's figures over its runs."""
    print(f"\n## {'particle' if walls == 'particles' else 'surface'} walls, γ {relaxation:g} "
          f"({len(runs)} runs)")
    for r in runs:
        print("kinetic energy per second (mJ/kg): "
              + " ".join(f"{1e3 * e:.2f}" for e in r["energy"]))
    late = [r["fastest"][len(r["fastest"]) // 2:] for r in runs]
    print("fastest speed, median over the last half (m/s): "
          + ", ".join(f"{np.median(v):.3f}" for v in late))
    print("peak speed / sqrt(gH): "
          + ", ".join(f"{r['fastest'].max() / np.sqrt(9.81 * DEPTH):.3f}" for r in runs))
    edges = ["< 1", "1-2", "2-4", "> 4"]
    print("\nlast half's kinetic energy (mJ/kg), mean of the runs, by distance from the "
          "nearer side wall (l0):\n")
    print("| height | " + " | ".join(edges) + " |")
    print("|---|" + "---|" * len(edges))
    for b, name in enumerate(BANDS):
        cells = [np.mean([r["by_place"].get((w, b), np.nan) for r in runs])
                 for w in range(len(edges))]
        print(f"| {name} | " + " | ".join(f"{1e3 * c:.2f}" for c in cells) + " |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--seeds", type=int, default=3, help="jittered starts")
    parser.add_argument("--suite-start", action="store_true",
                        help="also the stability suite's start, without jitter, first")
    parser.add_argument("--relaxation", type=float, nargs="+",
                        default=[Settings().relaxation_mixed],
                        help="γ of the mixed source (numerics.relaxation_mixed)")
    parser.add_argument("--walls", nargs="+", choices=WALLS, default=list(WALLS))
    args = parser.parse_args(argv)
    seeds = ([0] if args.suite_start else []) + list(range(1, args.seeds + 1))
    for walls in args.walls:
        for gamma in args.relaxation:
            report(walls, gamma, [run(walls, args.duration, seed, gamma) for seed in seeds])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
