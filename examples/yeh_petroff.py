"""A bore over a thin film hits a square column: the force against Yeh & Petroff's experiment (docs/results/loads.md).

Runs the flume of cosim.studies.loads at each spacing (run files in --out,
checkpointed every 0.1 s; a finished one, or one that reaches --until s, is
read, not run again; a stopped one is resumed) and prints the clock shift, the
peak and the quasi-steady streamwise force and the impulse over the first
second against the experiment's, one JSON line per run; --plot writes the
force histories beside the experiment.

--walls surfaces runs the flume's walls as surfaces (``numerics.walls``), into
run files named ``yeh_petroff_L0_surfaces.h5``; --walls boxes makes the column
a box surface too (``numerics.fixed_blocks``; ``yeh_petroff_L0_boxes.h5``).

--shifts S… runs each spacing once per shift, the column moved S m
downstream (a change no measurement could see; run files ``…_shiftS.h5``),
and prints, per spacing, the mean and spread (max − min) over the shifts of
the peak's, the quasi-steady force's and the impulse's errors: how much of a difference
between spacings or wall models is round-off. The plot shows the first
shift's runs.

    python examples/yeh_petroff.py --out runs/yp [--spacings 0.02 0.014 0.01] [--until 1.35] [--plot yp.png]
                                   [--walls surfaces] [--shifts 0 1e-6 2e-6]
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

import cosim
from cosim.studies.convergence import shift_blocks
from cosim.studies.loads import compare, experiment, yeh_petroff
from cosim.studies.validation import WALL_MODELS

#: s of simulated time between checkpoints: a stopped level loses at most this
CHECKPOINT_EVERY = 0.1


def level(spacing: float, out_dir: str, until: float, walls: str = "particles",
          shift: float = 0.0) -> tuple[dict, tuple]:
    """The comparison row and the (time, F_x) history (s, N) of the run at
    ``spacing`` with the wall model ``walls`` and the column moved ``shift``
    (m) downstream: read where its file reaches ``until`` (s), else run or
    resumed (``wall_s`` is then the wall time of this call's part)."""
    suffix = ("" if walls == "particles" else f"_{walls}") + (f"_shift{shift:g}" if shift else "")
    path = os.path.join(out_dir, f"yeh_petroff_{spacing:g}{suffix}.h5")
    summary = cosim.run_or_resume(path, lambda: shift_blocks(cosim.override(
        yeh_petroff(spacing), [f"output.checkpoint_every={CHECKPOINT_EVERY}",
                               *WALL_MODELS[walls]]), shift), until)
    wall, particles = (summary.wall_seconds, summary.particles) if summary else (None, None)
    run = cosim.open_run(path)
    body = run.body("column")
    t, fx = body.time, body.force[:, 0]
    run.close()
    return ({"spacing": spacing, "shift_m": shift, "particles": particles, "wall_s": wall,
             **compare(t, fx)}, (t, fx))


def spread_line(spacing: float, rows: list[dict]) -> str:
    """The mean and spread (max − min, points of %) over ``rows`` of the peak's,
    the quasi-steady force's and the impulse's errors at ``spacing``."""
    parts = []
    for key in ("peak_error", "steady_error", "impulse_error"):
        values = 100 * np.array([r[key] for r in rows])
        parts.append(f"{key} {values.mean():+.1f} % (spread {np.ptp(values):.1f} points)")
    return f"l0 {spacing:g} m, {len(rows)} shifts: " + ", ".join(parts)


def plot(histories: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from cosim.studies.loads import SMOOTHING, running_mean
    ref = experiment()
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(ref[:, 0], ref[:, 1], "k.", ms=3, label="Yeh & Petroff (experiment)")
    for spacing, (row, (t, fx)) in sorted(histories.items(), reverse=True):
        ax.plot(t + row["shift"], running_mean(t, fx, SMOOTHING), lw=1,
                label=f"l0 = {spacing:g} m (shifted {row['shift']:+.3f} s)")
    ax.set(xlabel="t (s, the experiment's clock)", ylabel="F_x on the column (N)",
           xlim=(0.2, 1.6), title="Bore on a square column")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--spacings", type=float, nargs="+", default=[0.02, 0.014, 0.01])
    parser.add_argument("--until", type=float, default=1.5,
                        help="s: a run file that reaches this time is read as it is "
                             "(the comparison needs about 1.3 s)")
    parser.add_argument("--walls", choices=list(WALL_MODELS), default="particles",
                        help="the wall model (numerics.walls; boxes: the column too)")
    parser.add_argument("--shifts", type=float, nargs="+", default=[0.0],
                        help="run each spacing once per shift (m) of the column")
    parser.add_argument("--json")
    parser.add_argument("--plot")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    histories, rows = {}, []
    for h in sorted(args.spacings, reverse=True):
        ensemble = []
        for shift in args.shifts:
            row, history = level(h, args.out, args.until, args.walls, shift)
            if shift == args.shifts[0]:
                histories[h] = (row, history)
            ensemble.append(row)
            rows.append(row)
            print(json.dumps(row), flush=True)
            if args.json:
                with open(args.json, "w") as fh:
                    json.dump(rows, fh, indent=1)
        if len(ensemble) > 1:
            print(spread_line(h, ensemble), flush=True)
    if args.plot:
        plot(histories, args.plot)


if __name__ == "__main__":
    try:
        main()
    except cosim.RunStopped as stopped:
        raise SystemExit(str(stopped)) from None
