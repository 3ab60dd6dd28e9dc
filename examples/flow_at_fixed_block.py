"""The flow at a fixed block under the bore, per wall model: where a model's load comes from (docs/results/validation.md).

Runs the stability suite's 2D bore into a fixed block
(cosim.studies.validation.bore_on_block in a 7 m channel, the block at x =
4.25–4.75 m, 0.5 m high, 2.5 s) with each wall model named and prints, as
means over 0.75–2.5 s (after the impact): the water's depth over the 0.5 m
upstream and downstream of the block (by particle count: particles × l0² /
0.5 m), the highest fluid within 1.5 l0 of the upstream face (the run-up),
the depth, mean streamwise velocity and flux of the water over the block's
top (x 4.3–4.7 m), its lowest layer (within one spacing of the top): how
full it is (its water over its volume) and how fast that water runs — where
the flow leaves the top at the leading edge, the layer is part empty and
slow — and the mean load F_x (kN/m). A model that slows the water over the
top holds more back upstream, and the block carries it.

The load is then read once more the same way for every model, by the box
model's face patches (fluid.boundaries.surfaces.FaceProbes) on that model's
own fluid: in total and on the upstream and the lee face. A model's own
load against this reading shows what its way of reading the load adds;
this reading from one model to the next shows how their flows differ at
the block.

    python examples/flow_at_fixed_block.py [--spacing 0.1] [--walls particles surfaces boxes]
"""

from __future__ import annotations

import argparse

import numpy as np

from cosim import override
from cosim.simulation import Simulation
from cosim.studies.validation import WALL_MODELS, bore_on_block
from fluid import Kind
from fluid.boundaries.surfaces import FaceProbes

#: s: the means are taken from here (after the impact) to the end
AFTER = 0.75
END = 2.5
#: m: the block's upstream and downstream faces
FACES = (4.25, 4.75)
#: m: the block's height
HEIGHT = 0.5
#: m: the reach beside the block whose depth is read
REACH = 0.5
#: m: the part of the block's top the water over it is read on
TOP = (4.3, 4.7)


def flow(walls: str, spacing: float) -> dict:
    """Means over AFTER–END s of the run with the wall model ``walls`` at
    ``spacing`` (m): depths (m), run-up (m), velocity over the top and of its
    lowest layer (m/s), its flux (m²/s), the lowest layer's fill (its water's
    share of it), the load (N/m) and the face patches' reading of it, in
    total, on the upstream and on the lee face (N/m)."""
    dt = 0.004 if spacing > 0.07 else 0.002  # the stability suite's steps
    scene = override(bore_on_block(spacing, dt, end_time=END, length=7.0), WALL_MODELS[walls])
    sim = Simulation(scene)
    block, s = scene.block[0], sim.solver.settings
    probes = FaceProbes(np.array([[*block.center, *block.size]]), spacing,
                        s.radius_density * spacing, np.array(s.lattice.axes, dtype=np.int64),
                        s.density, s.gravity)
    rows = []
    while sim.time < END - 1e-9:
        sim.step()
        if sim.time >= AFTER:
            rows.append(sample(sim, spacing) | patch_loads(sim.state, probes))
    means = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
    means["low_velocity"] = means["low_flux"] / means["low_fill"] if means["low_fill"] else 0.0
    return means


def sample(sim, spacing: float) -> dict:
    """One step's depths, run-up, water over the top and load."""
    s = sim.state
    wet = s.kind == Kind.FLUID
    x, z = s.position[:, 0], s.position[:, 2]
    area = spacing ** 2

    def depth(lo, hi):
        return (wet & (x > lo) & (x < hi)).sum() * area / (hi - lo)

    face = wet & (x > FACES[0] - 1.5 * spacing) & (x < FACES[0])
    over = wet & (x > TOP[0]) & (x < TOP[1]) & (z > HEIGHT)
    top_depth = over.sum() * area / (TOP[1] - TOP[0])
    top_velocity = float(s.velocity[over, 0].mean()) if over.any() else 0.0
    low = over & (z < HEIGHT + spacing)
    low_fill = low.sum() * area / ((TOP[1] - TOP[0]) * spacing)
    return {"upstream": depth(FACES[0] - REACH, FACES[0]),
            "downstream": depth(FACES[1], FACES[1] + REACH),
            "run_up": float(z[face].max()) if face.any() else 0.0,
            "top_depth": top_depth, "top_velocity": top_velocity,
            "top_flux": top_depth * top_velocity, "low_fill": low_fill,
            "low_flux": s.velocity[low, 0].sum() * area / ((TOP[1] - TOP[0]) * spacing),
            "load": float(sim.last_force[0][0])}


def patch_loads(state, probes: FaceProbes) -> dict:
    """F_x (N/m) on the block read by ``probes`` from the fluid of ``state``:
    in total, on the upstream face and on the lee face."""
    f_x = -probes.pressures(state) * probes.area[:, 0]
    upstream, lee = probes.area[:, 0] < 0.0, probes.area[:, 0] > 0.0
    return {"patches": float(f_x.sum()), "patches_upstream": float(f_x[upstream].sum()),
            "patches_lee": float(f_x[lee].sum())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spacing", type=float, default=0.1)
    parser.add_argument("--walls", nargs="+", choices=list(WALL_MODELS),
                        default=list(WALL_MODELS))
    args = parser.parse_args()
    print(f"l0 = {args.spacing:g} m\n| walls | upstream depth (m) | downstream (m) | run-up (m) "
          "| over the top: depth (m) | velocity (m/s) | flux (m²/s) "
          "| lowest layer: fill | velocity (m/s) | load (kN/m) "
          "| read by the patches: load | upstream face | lee face (kN/m) |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for walls in args.walls:
        f = flow(walls, args.spacing)
        print(f"| {walls} | {f['upstream']:.3f} | {f['downstream']:.3f} | {f['run_up']:.3f} | "
              f"{f['top_depth']:.3f} | {f['top_velocity']:.3f} | {f['top_flux']:.3f} | "
              f"{f['low_fill']:.2f} | {f['low_velocity']:.3f} | {f['load'] / 1e3:.2f} | "
              f"{f['patches'] / 1e3:.2f} | {f['patches_upstream'] / 1e3:.2f} | "
              f"{f['patches_lee'] / 1e3:.2f} |",
              flush=True)


if __name__ == "__main__":
    main()
