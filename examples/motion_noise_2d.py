"""How much of a block's displacement is round-off: the 2D block under the bore (docs/results/convergence.md).

Runs the 2D analogue of Case 2 (cosim.studies.validation.bore_on_block, the block free,
2.5 s) at each spacing with 1 and 2 Numba threads (the order of the parallel
sums changes with the thread count; each count alone is bit-reproducible) and
with the block shifted downstream by 0, 1 and 2 µm (a change no measurement
could see). Prints each run's displacement at 2.5 s and onset (the first step
at which it exceeds 1 mm, as examples/block_convergence_2d.py) and, per
spacing, the spread (max − min) and standard deviation of the displacement as
fractions of the mean: the floor below which a change between spacings says
nothing about convergence.

An ensemble at a fine spacing takes longer than one sitting (six runs of
half an hour or more at l0 = 0.0125 m on 2 cores): with --record FILE every
run is added to FILE (JSON) when it ends, a run already in FILE is read, not
run again, and the statistics are over FILE's runs of each spacing. A run the
solver stops is recorded as failed, with its error, and counted. The runs
measured for docs/results/convergence.md are in docs/results/motion_noise_2d.json (the scene's 16 m
channel, the block moved through the fluid's substeps);
docs/results/motion_noise_2d_heldbody.json keeps those made while the fluid held the
block for each coupling step, docs/results/motion_noise_2d_7m.json those of the
earlier 7 m channel, whose end wall's reflection stopped the block.

    python examples/motion_noise_2d.py [--spacings 0.1 0.05] [--shifts 0 1e-6 2e-6]
        [--threads 1 2] [--record docs/results/motion_noise_2d.json]
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import time

import numba
import numpy as np

import cosim
import fluid
from cosim.simulation import Simulation
from cosim.studies.convergence import shift_blocks
from cosim.studies.validation import BLOCK_ONSET, bore_on_block

T_END = 2.5


def measure(spacing: float, shift: float, threads: int) -> dict:
    """One run on ``threads`` Numba threads with the block's start moved by
    ``shift`` (m) downstream: its streamwise displacement (m) at T_END, its
    onset (s) and the wall time (s); a run the solver stops (a leak, a NaN)
    has no displacement and says why in ``failed``."""
    numba.set_num_threads(threads)
    sim = Simulation(shift_blocks(bore_on_block(spacing, 0.002, T_END, motion="dynamic"), shift))
    start = sim.frames.center[0][0]
    onset = None
    started = time.perf_counter()
    failed = None
    try:
        while sim.time < T_END - 1e-9:
            sim.step()
            if onset is None and sim.frames.center[0][0] - start > BLOCK_ONSET:
                onset = sim.time
    except fluid.SimulationError as err:  # recorded: how often a spacing fails is a result
        failed = str(err)
    return {"spacing": spacing, "threads": threads, "shift": shift,
            "displacement": None if failed else float(sim.frames.center[0][0] - start),
            "onset": onset, "failed": failed, "wall_s": round(time.perf_counter() - started, 1),
            "date": datetime.date.today().isoformat(), "version": cosim.__version__}


def same_run(a: dict, spacing: float, threads: int, shift: float) -> bool:
    return (a["threads"] == threads and abs(a["spacing"] - spacing) < 1e-12
            and abs(a["shift"] - shift) < 1e-12)


def read_record(path: str | None) -> list[dict]:
    """The runs in ``path`` (none if there is no such file)."""
    if path is None or not os.path.exists(path):
        return []
    with open(path) as fh:
        return json.load(fh)


def write_record(path: str, runs: list[dict]) -> None:
    """``runs`` into ``path``, replaced whole only once written (a run stopped
    mid-write leaves the previous record)."""
    runs = sorted(runs, key=lambda r: (-r["spacing"], r["threads"], r["shift"]))
    with open(path + ".tmp", "w") as fh:
        json.dump(runs, fh, indent=1)
    os.replace(path + ".tmp", path)


def onset_text(onset: float | None) -> str:
    return f"onset {onset:.3f} s" if onset is not None else "no onset recorded"


def summarise(spacing: float, runs: list[dict]) -> str:
    """The ensemble of ``runs`` at ``spacing``: mean, spread and σ of the
    displacement, the onsets' range, how many runs failed."""
    done = [r for r in runs if not r.get("failed")]
    failed = len(runs) - len(done)
    lost = f"; {failed} of {len(runs)} runs failed" if failed else ""
    if not done:
        return f"l0 {spacing:g} m: no finished run{lost}"
    values = [r["displacement"] for r in done]
    onsets = [r["onset"] for r in done if r["onset"] is not None]
    mean, spread = np.mean(values), max(values) - min(values)
    sigma = 100 * np.std(values, ddof=1) / mean if len(values) > 1 else float("nan")
    started = f"onset {min(onsets):.3f}–{max(onsets):.3f} s" if onsets else "no onset recorded"
    return (f"l0 {spacing:g} m: mean {mean:.4f} m, spread {spread:.4f} m "
            f"({100 * spread / mean:.2f} %), standard deviation {sigma:.2f} % over "
            f"{len(values)} runs; {started}{lost}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spacings", type=float, nargs="+", default=[0.1, 0.05])
    parser.add_argument("--shifts", type=float, nargs="+", default=[0.0, 1e-6, 2e-6])
    parser.add_argument("--threads", type=int, nargs="+",
                        default=sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}))
    parser.add_argument("--record", help="JSON file of runs, read and added to")
    args = parser.parse_args()
    if max(args.threads) > numba.config.NUMBA_NUM_THREADS or min(args.threads) < 1:
        parser.error(f"--threads: between 1 and {numba.config.NUMBA_NUM_THREADS} on this machine")
    record = read_record(args.record)
    for spacing in args.spacings:
        for threads in args.threads:
            for shift in args.shifts:
                known = [r for r in record if same_run(r, spacing, threads, shift)]
                run = known[0] if known else measure(spacing, shift, threads)
                if not known:
                    record.append(run)
                    if args.record:
                        write_record(args.record, record)
                outcome = (f"FAILED: {run['failed']}" if run.get("failed") else
                           f"{run['displacement']:.4f} m, {onset_text(run['onset'])}")
                print(f"l0 {spacing:g} m, {threads} thread(s), block shifted {shift * 1e6:g} µm: "
                      f"{outcome}{' (recorded)' if known else ''}", flush=True)
        ensemble = [r for r in record if abs(r["spacing"] - spacing) < 1e-12]
        print(summarise(spacing, ensemble), flush=True)


if __name__ == "__main__":
    main()
