"""Still water layer by layer: where the bottom row's pressure error lies (docs/results/validation.md).

A closed tank of still water (the still-water check of the wall models:
1 m long, or 1 m square in 3D, ``--depth`` deep at ``--spacing``), run for
``--duration`` seconds; over the last two thirds, for each layer of
particles (binned by height, one spacing thick): its mean height above the
floor (l0), its number density over n0, its mean pressure over ρ g l0, and
that pressure's departure from the weight of the water above it, ρ g l0 (L −
k − ½) for layer k of L (the lattice's own hydrostatics; the still-water
check reads the bottom row's as a share of ρ g (h − l0/2), the same for
k = 0). For each wall model named and each γ of the mixed source
(``numerics.relaxation_mixed``) asked for.

    python examples/still_water_layers.py [--dimension 3] [--spacing 0.1] [--depth 0.6]
        [--duration 1.5] [--walls particles surfaces] [--relaxation 0.01 0.03]
"""

from __future__ import annotations

import argparse

import numpy as np

from cosim.studies.fluid_problems import still_tank
from fluid import Kind
from fluid.settings import WALLS, Settings

WIDTH = 1.0


def layers(dimension: int, spacing: float, depth: float, duration: float, walls: str,
           relaxation: float) -> dict:
    """Per layer (L,): mean height (l0), number density / n0, pressure / ρ g l0
    and its departure from the weight above (ρ g l0), over the last two thirds."""
    state, solver = still_tank(dimension, spacing, depth, WIDTH, walls=walls,
                               relaxation_mixed=relaxation)
    s = solver.settings
    rho_g_l0 = s.density * -s.gravity[2] * spacing
    count = round(depth / spacing)
    dt = 0.04 * spacing  # 4 ms at l0 = 0.1 m, as the still-water checks step
    sums = np.zeros((3, count))
    samples = 0
    while state.time < duration - 1e-9:
        solver.step(state, dt)
        if state.time <= duration / 3:
            continue
        water = state.kind == Kind.FLUID
        layer = np.clip((state.position[water, 2] / spacing).astype(int), 0, count - 1)
        number = np.bincount(layer, minlength=count)
        for row, values in enumerate((state.position[water, 2], state.number_density[water],
                                      state.pressure[water])):
            sums[row] += np.bincount(layer, weights=values, minlength=count) / number
        samples += 1
    height, density, pressure = sums / samples
    weight_above = count - np.arange(count) - 0.5
    return {"height": height / spacing, "density": density / solver.weight_n.n0,
            "pressure": pressure / rho_g_l0, "departure": pressure / rho_g_l0 - weight_above}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dimension", type=int, choices=(2, 3), default=3)
    parser.add_argument("--spacing", type=float, default=0.1)
    parser.add_argument("--depth", type=float, default=0.6)
    parser.add_argument("--duration", type=float, default=1.5)
    parser.add_argument("--walls", nargs="+", choices=WALLS, default=list(WALLS))
    parser.add_argument("--relaxation", type=float, nargs="+",
                        default=[Settings().relaxation_mixed],
                        help="γ of the mixed source (numerics.relaxation_mixed)")
    args = parser.parse_args(argv)
    for walls in args.walls:
        for gamma in args.relaxation:
            out = layers(args.dimension, args.spacing, args.depth, args.duration, walls, gamma)
            bottom = out["pressure"][0] / (round(args.depth / args.spacing) - 0.5)
            print(f"\n{walls} walls, γ {gamma:g}: bottom row / ρg(h − l0/2) {bottom:.4f}")
            print("| layer | height (l0) | n / n0 | p / ρ g l0 | p − weight above (ρ g l0) |")
            print("|---|---|---|---|---|")
            for k in range(out["height"].size):
                print(f"| {k} | {out['height'][k]:.3f} | {out['density'][k]:.3f} | "
                      f"{out['pressure'][k]:.3f} | {out['departure'][k]:+.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
