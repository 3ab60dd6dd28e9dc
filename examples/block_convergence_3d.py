"""Case 1's load, Case 2's motion and Case 4's margins over spacings, in the quick preset's 16 m channel (docs/results/convergence.md).

For each spacing l0 runs (or reads the finished ``CASE_lL0.h5`` in --out) the
Case at the quick preset with that spacing; from l0 = 0.1 m down the still
film is the paper's 0.1 m (at 0.125 m it is one 0.125 m layer). Prints, with
times after the bore's arrival at the blocks (cosim.studies.findings.arrival_time):

- Case 1 (fixed block, its load recorded): the peak of the streamwise force
  (10 ms mean), its mean over 0.5–1.5 s, and its impulse over 0–1.5 s;
- Case 2 (movable block): the displacement at --at (default: the earliest
  end time among the runs), the onset (the first time the block is 1 cm
  from its start) and the displacement 0.3, 0.5 and 0.7 s after the onset (the
  onset itself scatters by tenths of a second between runs that differ by
  round-off, docs/results/convergence.md; the motion after it much less);
- Cases 2 and 4: the late slide, each block's (stack's) mean speed over the
  LATE s that end at --at, when the current carries it (a difference in the
  displacement at --at is one of the onset plus one of this speed);
- Case 4 (three stacks, Case friction 0.4 / 0.3, uplift on): up to --at, each
  stack's displacement and, for its upper block while on its base, the
  largest friction utilisation of the interface and the smallest tipping
  and lift-off margins, with their times (cosim.studies.findings.stack_outcome);
- Cases 2 and 4: the current that meets the blocks, from CURRENT_AFTER s
  after the arrival to --at, in a box across the channel just upstream of
  them (cosim.studies.findings.approach_flow): its depth, depth-mean
  velocity, momentum flux and the velocity of its lowest 0.1 m;

and the change of each between consecutive spacings; --plot writes Case 1's
force histories (10 ms means, times after arrival) at every spacing.

--walls surfaces runs the channel as surfaces (``numerics.walls``), into run
files named ``CASE_lL0_surfaces.h5``; --walls boxes makes Case 1's fixed
block a box surface too (``numerics.fixed_blocks``; ``CASE_lL0_boxes.h5``).

--shifts S… runs each spacing once per shift, every block's start moved S m
downstream (a change no measurement could see; run files ``…_shiftS.h5``),
and prints, per spacing, each figure's mean and spread (max − min) over the
shifts: the round-off floor under which a difference between spacings or
wall models says nothing. The changes between spacings are then those of
the means.

    python examples/block_convergence_3d.py --out runs/conv3d [--spacings 0.125 0.1 0.05] [--plot fx.png]
                                            [--walls surfaces] [--shifts 0 1e-6 2e-6]
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

import cosim
from cosim.studies.convergence import shift_blocks
from cosim.studies.findings import APPROACH_BAND, approach_flow, arrival_time, stack_outcome
from cosim.studies.loads import running_mean
from cosim.studies.validation import WALL_MODELS

#: the quick preset's own film is one particle layer; finer spacings get the paper's
FILM = 0.1
#: a block has started to move once its centre is this far (m) from its start
ONSET = 0.01
#: Case 2's displacement is also read this long (s) after its onset
AFTER_ONSET = (0.3, 0.5, 0.7)
#: s: the late slide is the mean speed over this long, ending at --at
LATE = 0.6
#: s after the arrival: the current is read from here on, once the bore's front
#: has passed the blocks
CURRENT_AFTER = 0.4


def run_file(case: str, spacing: float, out_dir: str, until: float | None = None,
             walls: str = "particles", shift: float = 0.0) -> str:
    """The run of ``case`` at ``spacing`` with the wall model ``walls`` and every
    block's start moved ``shift`` (m) downstream: finished or reaching ``until``
    (s), else run (or resumed); a new run ends at ``until`` (None: the
    preset's end)."""
    suffix = ("" if walls == "particles" else f"_{walls}") + (f"_shift{shift:g}" if shift else "")
    path = os.path.join(out_dir, f"{case}_l{spacing:g}{suffix}.h5")

    def scene():
        changes = [f"numerics.spacing={spacing}", "output.checkpoint_every=0.1",
                   *WALL_MODELS[walls]]
        if until is not None:
            changes.append(f"scene.end_time={until}")
        if spacing <= FILM:
            changes.append(f"water.0.max=[16.0, 5.0, {FILM}]")
        if case == "case1":
            changes.append("numerics.fixed_block_forces=true")
        return shift_blocks(cosim.case(case, "quick", changes), shift)

    cosim.run_or_resume(path, scene, until)
    return path


def load(run) -> dict:
    """Case 1's streamwise load on b0 (N, N s; times in s after arrival)."""
    body = run.body("b0")
    t0 = arrival_time(run)
    t, fx = body.time - t0, body.force[:, 0]
    smooth = running_mean(body.time, fx, 0.01)
    after = t >= 0
    peak = int(np.argmax(np.where(after, smooth, -np.inf)))
    steady = (t >= 0.5) & (t <= 1.5)
    window = (t >= 0) & (t <= 1.5)
    return {"arrival": t0, "peak": float(smooth[peak]), "peak_time": float(t[peak]),
            "steady": float(fx[steady].mean()),
            "impulse": float(np.trapezoid(fx[window], body.time[window]))}


def motion(run, at: float) -> dict:
    """Case 2's b0: displacement (m) at ``at`` (s), onset (s after arrival) and
    displacement (m) AFTER_ONSET s after the onset (None where the run ends first)."""
    body = run.body("b0")
    moved = np.linalg.norm(body.position - body.position[0], axis=1)
    started = np.flatnonzero(moved > ONSET)
    onset = float(body.time[started[0]]) if started.size else None
    after = {f"after_{lag}": float(np.interp(onset + lag, body.time, moved))
             if onset is not None and onset + lag <= body.time[-1] else None
             for lag in AFTER_ONSET}
    arrival = arrival_time(run)
    return {"arrival": arrival, "time": at,
            "displacement": float(np.interp(at, body.time, moved)),
            "late_speed": late_speed(body.time, moved, at),
            "onset": onset - arrival if onset is not None else None, **after}


def late_speed(time: np.ndarray, moved: np.ndarray, at: float) -> float:
    """The mean speed (m/s) over the LATE s that end at ``at`` (s) of a body
    whose distance from its start is ``moved`` (m) at ``time`` (s)."""
    return float((np.interp(at, time, moved) - np.interp(at - LATE, time, moved)) / LATE)


def stacks(run, at: float) -> dict:
    """Case 4 up to ``at`` (s): per upper block, its stack's displacement (m)
    and its margins while on its base (times after arrival)."""
    outcome = stack_outcome(run, until=at)
    uppers = []
    for upper in outcome["uppers"]:
        base = run.body(upper["base"])
        moved = base.position[:, 0] - base.position[0, 0]
        uppers.append({"stack": float(np.interp(at, base.time, moved)),
                       "speed": late_speed(base.time, moved, at), **upper})
    return {"arrival": outcome["arrival"], "time": at, "uppers": uppers,
            "stack_min": min(u["stack"] for u in uppers),
            "stack_mean": float(np.mean([u["stack"] for u in uppers])),
            "speed_mean": float(np.mean([u["speed"] for u in uppers])),
            "utilisation_max": max(u["max_utilisation"] for u in uppers),
            "tipping_min": min(u["min_tipping"] for u in uppers),
            "lift_off_min": min(u["min_lift_off"] for u in uppers)}


def current(run, at: float) -> dict:
    """The current meeting the blocks, CURRENT_AFTER s after the arrival to ``at``
    (s): depth (m), depth-mean velocity (m/s), momentum flux (m³/s²) and the
    mean velocity of the lowest band (m/s)."""
    flow = approach_flow(run, arrival_time(run) + CURRENT_AFTER, at)
    return {"current_depth": flow["depth"], "current_velocity": flow["velocity"],
            "current_flux": flow["flux"], "current_floor": float(flow["profile"][0])}


def plot_loads(runs: dict, path: str) -> None:
    """Case 1's F_x (kN, 10 ms mean) and F_z on b0 against the time after
    arrival (s), one line per spacing of ``runs`` ({spacing: Run})."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for spacing, run in runs.items():
        body = run.body("b0")
        t = body.time - arrival_time(run)
        for ax, axis in zip(axes, (0, 2)):
            ax.plot(t, running_mean(body.time, body.force[:, axis], 0.01) / 1e3, lw=1,
                    label=f"l0 = {spacing:g} m")
    axes[0].set(ylabel="F_x on the block (kN)", title="Case 1, fixed block, 16 m channel")
    axes[1].set(ylabel="F_z on the block (kN)", xlabel="t after the bore's arrival (s)",
                xlim=(-0.1, 1.5))
    axes[0].legend(fontsize=8)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


#: the figures whose changes between spacings (and spread over shifts) are printed
KEYS = {"case1": ["peak", "steady", "impulse"],
        "case2": ["displacement", "late_speed", "onset",
                  *(f"after_{lag}" for lag in AFTER_ONSET), "current_velocity", "current_flux"],
        "case4": ["stack_min", "stack_mean", "speed_mean", "utilisation_max", "tipping_min",
                  "lift_off_min", "current_velocity", "current_flux"]}


def print_rows(case: str, rows: list[dict]) -> None:
    """One line per run (and per upper block in Case 4); then, per spacing run
    with several shifts, each figure's mean and spread; then the changes."""
    print(case)
    for r in rows:
        label = f"l0 {r['spacing']:g}" + (f", shift {r['shift']:g} m" if r["shift"] else "")
        if case == "case1":
            print(f"  {label}: Fx peak {r['peak'] / 1e3:.2f} kN at "
                  f"{r['peak_time']:.3f} s, mean 0.5–1.5 s {r['steady'] / 1e3:.2f} kN, "
                  f"impulse 0–1.5 s {r['impulse'] / 1e3:.2f} kN s (arrival {r['arrival']:.3f} s)")
        elif case == "case2":
            onset = "never" if r["onset"] is None else f"{r['onset']:.3f} s"
            after = ", ".join(f"{r[f'after_{lag}']:.3f} m {lag:g} s after it"
                              for lag in AFTER_ONSET if r[f"after_{lag}"] is not None)
            print(f"  {label}: displacement {r['displacement']:.3f} m at "
                  f"{r['time']:.2f} s, late slide {r['late_speed']:.3f} m/s, "
                  f"onset {onset} (arrival {r['arrival']:.3f} s)"
                  + (f"; {after}" if after else ""))
        else:
            print(f"  {label} (to {r['time']:.2f} s, arrival {r['arrival']:.3f} s):")
            for u in r["uppers"]:
                print(f"    {u['name']} on {u['base']}: stack moved {u['stack']:.3f} m, "
                      f"late slide {u['speed']:.3f} m/s, "
                      f"{'FELL' if u['fell'] else 'on its base'}, utilisation "
                      f"{u['max_utilisation']:.3f} ({u['utilisation_time']:.2f} s), tipping "
                      f"{u['min_tipping']:.2f} {u['tipping_edge']} ({u['tipping_time']:.2f} s), "
                      f"lift-off {u['min_lift_off']:.2f} ({u['lift_off_time']:.2f} s)")
        if case != "case1":
            print(f"    the current ahead: depth {r['current_depth']:.3f} m, velocity "
                  f"{r['current_velocity']:.3f} m/s (its lowest {APPROACH_BAND:g} m "
                  f"{r['current_floor']:.2f}), momentum flux {r['current_flux']:.2f} m³/s²")
    means = ensemble_means(rows, KEYS[case])
    for mean in means:
        if mean["runs"] > 1:
            print(f"  l0 {mean['spacing']:g}, {mean['runs']} shifts: " + ", ".join(
                f"{k} {mean[k]:.4g} ± {mean[k + '_spread'] / 2:.2g} "
                f"({100 * mean[k + '_spread'] / abs(mean[k]):.1f} % spread)"
                for k in KEYS[case] if mean.get(k)))
            if case == "case4":
                print("    stacks: " + ", ".join(
                    f"{m:.3f} ± {w / 2:.3f}" for m, w in zip(mean["stacks"],
                                                          mean["stacks_spread"])))
    print("\n".join(changes(means, KEYS[case])), flush=True)


def ensemble_means(rows: list[dict], keys: list[str]) -> list[dict]:
    """Per spacing of ``rows`` (in their order): the number of runs and each of
    ``keys``' mean and spread (max − min) over them (None where a run lacks it);
    for Case 4 also each stack's."""
    out = []
    for spacing in dict.fromkeys(r["spacing"] for r in rows):
        group = [r for r in rows if r["spacing"] == spacing]
        mean = {"spacing": spacing, "runs": len(group)}
        for k in keys:
            values = [r[k] for r in group]
            ok = all(v is not None for v in values)
            mean[k] = float(np.mean(values)) if ok else None
            mean[k + "_spread"] = float(np.ptp(values)) if ok else None
        if "uppers" in group[0]:
            moved = np.array([[u["stack"] for u in r["uppers"]] for r in group])
            mean["stacks"], mean["stacks_spread"] = moved.mean(axis=0), np.ptp(moved, axis=0)
        out.append(mean)
    return out


def changes(means: list[dict], keys: list[str]) -> list[str]:
    """The relative change of each key between consecutive spacings' means."""
    out = []
    for a, b in zip(means, means[1:]):
        parts = [f"{k} {100 * (b[k] - a[k]) / abs(a[k]):+.1f} %" for k in keys
                 if a.get(k) and b.get(k) is not None]
        out.append(f"  l0 {a['spacing']:g} → {b['spacing']:g}: " + ", ".join(parts))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="folder of the run files")
    parser.add_argument("--spacings", type=float, nargs="+", default=[0.125, 0.1, 0.05])
    parser.add_argument("--cases", nargs="+", default=["case1", "case2"],
                        choices=["case1", "case2", "case4"])
    parser.add_argument("--at", type=float, help="time (s) Cases 2 and 4 are read to and new "
                        "runs end at; a run stopped after it is read as it is")
    parser.add_argument("--walls", choices=list(WALL_MODELS), default="particles",
                        help="the wall model (numerics.walls; boxes: fixed blocks too)")
    parser.add_argument("--shifts", type=float, nargs="+", default=[0.0],
                        help="run each spacing once per shift (m) of every block's start")
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--plot", help="write Case 1's force histories here (PNG)")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    results = {}
    spacings = sorted(args.spacings, reverse=True)
    for case in args.cases:
        settings = [(spacing, shift) for spacing in spacings for shift in args.shifts]
        runs = [cosim.open_run(run_file(case, spacing, args.out, args.at, args.walls, shift))
                for spacing, shift in settings]
        at = args.at or min(float(r.body("b0").time[-1]) for r in runs)
        measure = {"case1": lambda run: load(run),
                   "case2": lambda run: {**motion(run, at), **current(run, at)},
                   "case4": lambda run: {**stacks(run, at), **current(run, at)}}[case]
        rows = [{"spacing": spacing, "shift": shift, **measure(run)}
                for (spacing, shift), run in zip(settings, runs)]
        if case == "case1" and args.plot:
            plot_loads({spacing: run for (spacing, shift), run in zip(settings, runs)
                        if shift == args.shifts[0]}, args.plot)
        for run in runs:
            run.close()
        results[case] = rows
        print_rows(case, rows)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    try:
        main()
    except cosim.RunStopped as stopped:
        raise SystemExit(str(stopped)) from None
