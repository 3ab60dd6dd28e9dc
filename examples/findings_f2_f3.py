"""F2 and F3 measured from the Cases' runs (docs/results/f4.md).

F2: the paper finds the flow around the moving block (Case 2) faster than
around the fixed one (Case 1). Prints the mean water speed in the side gaps
and in the wake of each Case's block at the same times (cosim.studies.findings.
flow_speeds). F3: the paper's Case 3 blocks turn and steer the flow. Prints,
for each block of Case 3, the largest yaw moment the fluid applied before
and after the block started to slide, the yaw moment the floor's static
friction could resist then, and how far the block turned.

    python examples/findings_f2_f3.py CASE1.h5 CASE2.h5 CASE3.h5 [--times 1.4 1.8 2.2 2.6]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import cosim
from cosim.studies.findings import arrival_time, flow_speeds, yaw_history


def f2(fixed: str, moving: str, times) -> list[dict]:
    rows = []
    for path, label in ((fixed, "fixed (Case 1)"), (moving, "moving (Case 2)")):
        run = cosim.open_run(path)
        for t in times:
            rows.append({"block": label, **flow_speeds(run, "b0", t)})
        run.close()
    return rows


def f3(path: str) -> list[dict]:
    run = cosim.open_run(path)
    arrival = arrival_time(run)
    rows = []
    for name in run.body_names:
        h = yaw_history(run, name)
        body = run.body(name)
        moved = np.abs(body.position[:, 0] - body.position[0, 0]) > 1e-3
        start = int(np.argmax(moved)) if moved.any() else h["time"].size
        before = slice(np.searchsorted(h["time"], arrival), start)
        after = slice(start, None)

        def biggest(values, part):
            v = np.abs(values[part])
            return float(v.max()) if v.size else 0.0

        rows.append({"block": name, "slides_from": float(h["time"][start]) if moved.any() else None,
                     "max_Tz_before": biggest(h["torque_z"], before),
                     "capacity_before": float(np.min(h["capacity"][before]))
                     if h["capacity"][before].size else None,
                     "max_Tz_after": biggest(h["torque_z"], after),
                     "max_yaw_deg": float(np.abs(h["yaw"]).max())})
    run.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case1")
    parser.add_argument("case2")
    parser.add_argument("case3")
    parser.add_argument("--times", type=float, nargs="+", default=[1.4, 1.8, 2.2, 2.6])
    args = parser.parse_args()
    for row in f2(args.case1, args.case2, args.times):
        print(json.dumps(row))
    for row in f3(args.case3):
        print(json.dumps(row))


if __name__ == "__main__":
    main()
