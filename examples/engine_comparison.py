"""What the rigid engine changes: a Case under PyBullet and MuJoCo side by side (docs/results/engines.md).

Runs each Case with each engine (or reads the finished run file
``CASE_PRESET_ENGINE.h5`` in --out) and prints, per block and engine, its
displacement at the end, when it started to move (1 cm), its largest
rotation, and — for stacked blocks — F4's outcome and smallest margins
(cosim.studies.findings.stack_outcome); then the engines' differences.

    python examples/engine_comparison.py --out runs/engines [--cases case2 case4]
                                         [--preset quick] [--engines pybullet mujoco]
"""

from __future__ import annotations

import argparse
import json
import math
import os

import numpy as np

import cosim
from cosim.cases import CASES
from cosim.studies.findings import stack_outcome

#: a block has started to move once its centre is this far (m) from its start
ONSET = 0.01


def run_file(case: str, preset: str, engine: str, out_dir: str,
             until: float | None = None) -> str:
    """The run file of a Case with an engine: finished or reaching ``until``
    (s), else run (or resumed)."""
    path = os.path.join(out_dir, f"{case}_{preset}_{engine}.h5")
    cosim.run_or_resume(path, lambda: cosim.case(case, preset, [f'rigid.backend="{engine}"']),
                        until)
    return path


def block_motion(run, at: float) -> dict:
    """Per block, up to ``at`` (s): displacement (m, (3,)) at ``at``, onset
    time (s; None if it never moved 1 cm) and largest rotation (degrees) from
    its start."""
    out = {}
    for name in run.body_names:
        body = run.body(name)
        upto = body.time <= at + 1e-9
        position, time = body.position[upto], body.time[upto]
        moved = np.linalg.norm(position - position[0], axis=1)
        started = np.flatnonzero(moved > ONSET)
        w = np.abs(body.orientation[upto, 3]).clip(max=1.0)
        out[name] = {"displacement": (position[-1] - position[0]).tolist(),
                     "onset": float(time[started[0]]) if started.size else None,
                     "max_rotation_deg": float(np.degrees(2 * np.arccos(w)).max())}
    return out


def compare(case: str, preset: str, engines: list[str], out_dir: str,
            at: float | None = None) -> dict:
    """Motion up to ``at`` (s; default the earliest end among the runs) and, with
    stacks, F4's outcome of a Case under each engine."""
    runs = {e: cosim.open_run(run_file(case, preset, e, out_dir, at)) for e in engines}
    at = at or min(float(r.body(r.body_names[0]).time[-1]) for r in runs.values())
    result = {}
    for engine, run in runs.items():
        entry = {"time": at, "blocks": block_motion(run, at)}
        if any(b.center[2] > b.size[2] for b in run.scene.block):
            entry["stack"] = stack_outcome(run)
        result[engine] = entry
        run.close()
    return result


def table(case: str, preset: str, result: dict) -> str:
    """Markdown: a row per block and engine."""
    at = next(iter(result.values()))["time"]
    lines = [f"{case} ({preset}), motion up to t = {at:g} s", "",
             "| block | engine | Δx (m) | Δy (m) | onset (s) | largest rotation (°) |",
             "|---|---|---|---|---|---|"]
    engines = list(result)
    for name in result[engines[0]]["blocks"]:
        for engine in engines:
            b = result[engine]["blocks"][name]
            onset = "–" if b["onset"] is None else f"{b['onset']:.3f}"
            lines.append(f"| {name} | {engine} | {b['displacement'][0]:.3f} "
                         f"| {b['displacement'][1]:.3f} | {onset} | {b['max_rotation_deg']:.2f} |")
    if all("stack" in result[e] for e in engines):
        lines += ["", "| upper | engine | fell | interface utilisation, largest (s) "
                      "| tipping margin, smallest (edge, s) | lift-off margin, smallest (s) |",
                  "|---|---|---|---|---|---|"]
        for k, upper in enumerate(result[engines[0]]["stack"]["uppers"]):
            for engine in engines:
                u = result[engine]["stack"]["uppers"][k]
                lines.append(
                    f"| {u['name']} | {engine} | {'yes' if u['fell'] else 'no'} "
                    f"| {u['max_utilisation']:.2f} ({u['utilisation_time']:.2f}) "
                    f"| {u['min_tipping']:.2f} ({u['tipping_edge']}, {u['tipping_time']:.2f}) "
                    f"| {u['min_lift_off']:.2f} ({u['lift_off_time']:.2f}) |")
    return "\n".join(lines)


def differences(result: dict) -> str:
    """The largest difference between the first two engines: displacement (m
    and % of the first's) and rotation (degrees)."""
    first, second = list(result)[:2]
    worst = max(result[first]["blocks"], key=lambda n: abs(
        np.linalg.norm(result[first]["blocks"][n]["displacement"])
        - np.linalg.norm(result[second]["blocks"][n]["displacement"])))
    a = np.linalg.norm(result[first]["blocks"][worst]["displacement"])
    b = np.linalg.norm(result[second]["blocks"][worst]["displacement"])
    turn = max(abs(result[first]["blocks"][n]["max_rotation_deg"]
                   - result[second]["blocks"][n]["max_rotation_deg"])
               for n in result[first]["blocks"])
    share = f" ({100 * (b - a) / a:+.1f} %)" if a > 0 and math.isfinite(a) else ""
    return (f"largest displacement difference {second} − {first}: {worst} {b - a:+.3f} m"
            f"{share}; largest rotation difference {turn:.2f}°")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="folder of the run files")
    parser.add_argument("--cases", nargs="+", default=["case2", "case4"],
                        choices=list(CASES))
    parser.add_argument("--preset", default="quick", choices=["quick", "paper"])
    parser.add_argument("--engines", nargs="+", default=["pybullet", "mujoco"])
    parser.add_argument("--at", type=float, help="compare the motion up to this time (s; "
                        "default: the earliest end); a run stopped after it is read as it is")
    parser.add_argument("--json", help="write the results here")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    results = {}
    for case in args.cases:
        results[case] = compare(case, args.preset, args.engines, args.out, args.at)
        print(table(case, args.preset, results[case]))
        if len(args.engines) > 1:
            print(differences(results[case]))
        print(flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    try:
        main()
    except cosim.RunStopped as stopped:
        raise SystemExit(str(stopped)) from None
