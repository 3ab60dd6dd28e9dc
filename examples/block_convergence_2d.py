"""The 2D analogue of Case 2 refined: a block on the floor under the paper's bore (docs/results/convergence.md).

The bore (1 m at 2.5 m/s over the 0.1 m film) meets a free 0.5 m concrete
block (cosim.studies.validation.bore_on_block, μs/μd 0.4/0.3) at spacings 0.1, 0.05,
0.025 and 0.0125 m; the coupling step dt stays 2 ms at every level (the
fluid's Courant substeps follow the spacing). For each level: the block's
displacement at T_END, its onset time (displacement first above 1 mm), the
peak streamwise fluid force, particles and wall time; then the observed order
and the extrapolated value of displacement and onset (cosim.studies.convergence).
Run files go to --out; a finished one is read, not run again, and a stopped
one (killed, or Ctrl-C) is resumed from its checkpoint.

--walls surfaces runs the channel as surfaces (``numerics.walls``; the block
stays particles), into run files named ``bore_block_2d_L0_surfaces.h5``.

    python examples/block_convergence_2d.py --out runs/conv2d [--spacings 0.1 0.05 0.025]
                                            [--walls surfaces]
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

import cosim
from cosim.studies.convergence import observed_order
from cosim.run import checkpoint_path
from cosim.studies.validation import BLOCK_ONSET, WALL_MODELS, bore_on_block

T_END = 2.5


def level(spacing: float, out_dir: str, walls: str = "particles") -> dict:
    """One level with the wall model ``walls``: its run file read, or run
    (resumed from its checkpoint when a run was stopped); wall_s is this
    call's part of the run (None when read)."""
    suffix = "" if walls == "particles" else f"_{walls}"
    path = os.path.join(out_dir, f"bore_block_2d_{spacing:g}{suffix}.h5")
    resumed = os.path.exists(checkpoint_path(path))
    # the finest level runs for hours: a checkpoint every 0.1 s loses little to a kill
    summary = cosim.run_or_resume(path, lambda: cosim.override(
        bore_on_block(spacing, 0.002, T_END, motion="dynamic"),
        ["output.every=0.5", "output.checkpoint_every=0.1", *WALL_MODELS[walls]]))
    wall, particles = (summary.wall_seconds, summary.particles) if summary else (None, None)
    resumed = resumed and summary is not None
    run = cosim.open_run(path)
    body = run.body("b0")
    moved = np.abs(body.position[:, 0] - body.position[0, 0])
    onset = np.flatnonzero(moved > BLOCK_ONSET)
    result = {"spacing": spacing, "displacement": float(moved[-1]),
              "onset": float(body.time[onset[0]]) if onset.size else None,
              "peak_force": float(body.force[:, 0].max()),
              "rotation_deg": float(np.degrees(2 * np.arccos(min(1.0, abs(body.orientation[-1, 3]))))),
              "particles": particles, "wall_s": wall, "resumed": resumed}
    run.close()
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--spacings", type=float, nargs="+", default=[0.1, 0.05, 0.025, 0.0125])
    parser.add_argument("--json")
    parser.add_argument("--walls", choices=["particles", "surfaces"], default="particles",
                        help="the channel's wall model (numerics.walls; the block is free, "
                        "so it stays particles)")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows = []
    for h in sorted(args.spacings, reverse=True):
        rows.append(level(h, args.out, args.walls))
        print(json.dumps(rows[-1]), flush=True)
        if args.json:
            with open(args.json, "w") as fh:
                json.dump({"rows": rows}, fh, indent=1)
    orders = {}
    if len(rows) >= 3:
        for key in ("displacement", "onset", "peak_force"):
            values = [r[key] for r in rows[-3:]]
            if None not in values:
                o = observed_order(*values)
                orders[key] = {"p": o.p, "extrapolated": o.extrapolated, "monotone": o.monotone}
        print(json.dumps(orders))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rows": rows, "orders": orders}, fh, indent=1)


if __name__ == "__main__":
    try:
        main()
    except cosim.RunStopped as stopped:
        raise SystemExit(str(stopped)) from None
