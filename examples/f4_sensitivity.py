"""Case 4's upper blocks under other block–block friction: a sensitivity map (docs/f4.md).

Runs Case 4 with block–block μs in MU (μd = 0.75 μs, block–floor and
block–wall kept at 0.4 / 0.3) with uplift on and off, and prints for each run
whether the upper blocks fell, when after the bore reached them, where they
landed, and the smallest margins they had while on their base
(cosim.findings.stack_outcome). A run file already complete in --out is read, not run
again; results go to --json as they come.

    python examples/f4_sensitivity.py --out runs/f4 [--preset quick] [--mu 0.16 0.4]
                                      [--uplift on off] [--json f4.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import cosim
from cosim.findings import stack_outcome
from cosim.run import checkpoint_path

MU = (0.16, 0.25, 0.3, 0.4, 0.6)


def run_one(preset: str, mu: float, uplift: bool, out_dir: str) -> dict:
    """One Case 4 run (or its finished file) and its outcome."""
    label = f"case4_{preset}_mu{mu:g}_uplift-{'on' if uplift else 'off'}"
    path = os.path.join(out_dir, f"{label}.h5")
    wall = None
    if not (os.path.exists(path) and cosim.open_run(path).complete):
        scene = cosim.case("case4", preset, [f"friction.0.static={mu}",
                                             f"friction.0.dynamic={0.75 * mu}",
                                             f"numerics.uplift={'true' if uplift else 'false'}"])
        started = time.perf_counter()
        if os.path.exists(checkpoint_path(path)):  # a run cut short goes on
            cosim.run(None, out=path, progress=False, resume=True)
        else:
            cosim.run(scene, out=path, progress=False)
        wall = time.perf_counter() - started
    run = cosim.open_run(path)
    result = {"label": label, "preset": preset, "mu_s": mu, "mu_d": 0.75 * mu,
              "uplift": uplift, "wall_s": wall, **stack_outcome(run)}
    run.close()
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="folder of the run files")
    parser.add_argument("--preset", default="quick", choices=["quick", "paper"])
    parser.add_argument("--mu", type=float, nargs="+", default=list(MU))
    parser.add_argument("--uplift", nargs="+", default=["on", "off"], choices=["on", "off"])
    parser.add_argument("--json", help="file the results are written to, run by run")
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


if __name__ == "__main__":
    main()
