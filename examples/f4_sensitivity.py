"""Case 4's upper blocks under other block–block friction: a sensitivity map (docs/results/f4.md).

Runs Case 4 with block–block μs in MU (μd = 0.75 μs, block–floor and
block–wall kept at 0.4 / 0.3) with uplift on and off, and prints for each run
whether the upper blocks fell, when after the bore reached them, where they
landed, and the smallest margins they had while on their base
(cosim.studies.findings.stack_outcome). A run file already complete in --out is read, not run
again; results go to --json as they come.

    python examples/f4_sensitivity.py --out runs/f4 [--preset quick] [--mu 0.16 0.4]
                                      [--uplift on off] [--json f4.json] [--table]
"""

from __future__ import annotations

import argparse
import json
import os

import cosim
from cosim.studies.findings import stack_outcome

MU = (0.16, 0.25, 0.3, 0.4, 0.6)


def run_one(preset: str, mu: float, uplift: bool, out_dir: str) -> dict:
    """One Case 4 run (or its finished file) and its outcome."""
    label = f"case4_{preset}_mu{mu:g}_uplift-{'on' if uplift else 'off'}"
    path = os.path.join(out_dir, f"{label}.h5")
    summary = cosim.run_or_resume(path, lambda: cosim.case("case4", preset, [
        f"friction.0.static={mu}", f"friction.0.dynamic={0.75 * mu}",
        f"numerics.uplift={'true' if uplift else 'false'}"]))
    wall = summary.wall_seconds if summary else None
    run = cosim.open_run(path)
    result = {"label": label, "preset": preset, "mu_s": mu, "mu_d": 0.75 * mu,
              "uplift": uplift, "wall_s": wall, **stack_outcome(run)}
    run.close()
    return result


def table(results: list[dict]) -> str:
    """The map as a markdown table: one row per run, the three upper blocks
    summarised (their range, or how many fell)."""
    lines = ["| preset | block–block μs / μd | uplift | upper blocks fallen | fall, s after arrival "
             "| most ahead of base on it (m) | end ahead of base (m) | interface utilisation, "
             "largest | tipping margin, smallest | lift-off margin, smallest |",
             "|---" * 10 + "|"]

    def span(values, digits=2):
        lo, hi = min(values), max(values)
        return f"{lo:.{digits}f}" if abs(hi - lo) < 10 ** -digits else \
            f"{lo:.{digits}f}–{hi:.{digits}f}"

    for r in results:
        u = r["uppers"]
        fallen = [x["fall_time"] for x in u if x["fell"]]
        lines.append(
            f"| {r['preset']} | {r['mu_s']:g} / {r['mu_d']:g} | {'on' if r['uplift'] else 'off'} "
            f"| {len(fallen)} of {len(u)} | {span(fallen) if fallen else '–'} "
            f"| {span([x['max_ahead'] for x in u], 3)} | {span([x['ahead'] for x in u], 3)} "
            f"| {span([x['max_utilisation'] for x in u])} | {span([x['min_tipping'] for x in u])} "
            f"| {span([x['min_lift_off'] for x in u])} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="folder of the run files")
    parser.add_argument("--preset", default="quick", choices=["quick", "paper"])
    parser.add_argument("--mu", type=float, nargs="+", default=list(MU))
    parser.add_argument("--uplift", nargs="+", default=["on", "off"], choices=["on", "off"])
    parser.add_argument("--json", help="file the results are written to, run by run")
    parser.add_argument("--table", action="store_true", help="print the map as a markdown table")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    results = []
    for uplift in args.uplift:
        for mu in args.mu:
            r = run_one(args.preset, mu, uplift == "on", args.out)
            results.append(r)
            print(json.dumps(r), flush=True)
            if args.json:
                with open(args.json, "w") as fh:
                    json.dump(results, fh, indent=1)
    if args.table:
        print(table(results))


if __name__ == "__main__":
    try:
        main()
    except cosim.RunStopped as stopped:
        raise SystemExit(str(stopped)) from None
