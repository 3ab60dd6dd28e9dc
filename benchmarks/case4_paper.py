"""Case 4 at the paper preset (l0 = 0.1 m, 41 m channel, 5.5 s) on this machine.

Prints wall time, particles over time, fluid substeps and the share of time in
coupling + rigid (target ≤ 5 %), and a profile: seconds per step by stage
(the fluid's stages, coupling, rigid), CG iterations, and the particles and
neighbour-list entries of each kind, over three windows of the run (before the
bore reaches the blocks, after the impact, near the end). Writes
``benchmarks/results/case4_paper.json``. The run's HDF5 output goes to a
temporary file, as a user's run would write it.

Also prints what the run computed, to compare runs made with and without a
lever: each block's displacement and rotation at the end, the bore front
(furthest FLUID above 0.3 m) every 0.5 s, and how many particles slept.

Runs each wall model named by ``--walls`` (both by default: the particle walls
and the surfaces, ``numerics.walls``) in its own process, one after the other,
so that each has the machine and its own peak memory, and ends with a table of
the two side by side: wall time, particles, bytes per fluid particle, the
blocks' displacements and their differences.

    python benchmarks/case4_paper.py [--preset paper] [--end-time 5.5] [--walls particles surfaces]
                                     [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import cosim
from fluid import Kind
from fluid.settings import WALLS

OUT = os.path.join(os.path.dirname(__file__), "results", "case4_paper.json")
#: (label, start, end) of the profile windows, simulated seconds
WINDOWS = (("start", 0.0, 0.8), ("after impact", 1.2, 2.2), ("end", 4.5, 5.5))


def kind_counts(sim) -> dict:
    """Particles and neighbour-list entries of each kind, and whether the step
    ended with its list dropped (the inflow, or removed particles, drop it).
    A dropped list is counted on a copy, so the run itself is untouched."""
    state = sim.state
    dropped = state.neighbors is None
    if dropped:
        state = state.copy()
        sim.solver.update_neighbors(state, reorder=False)
    rows = np.diff(state.neighbors.start)
    out = {"list_dropped": dropped}
    for kind in Kind:
        mine = state.kind == kind
        out[kind.name] = {"particles": int(mine.sum()), "list_entries": int(rows[mine].sum())}
    return out


def bore_front(state, level: float = 0.3) -> float:
    """x (m) of the furthest FLUID particle above ``level`` (m)."""
    high = (state.kind == Kind.FLUID) & (state.position[:, 2] > level)
    return float(state.position[high, 0].max())


def block_motion(sim) -> dict:
    """Each block's displacement (m, (3,)) and rotation angle (degrees) so far."""
    out = {}
    for k, b in enumerate(sim.blocks):
        moved = sim.frames.center[k] - np.asarray(b.center, dtype=float)
        w = min(1.0, abs(float(sim.orientation[k][3])))
        out[b.name] = {"displacement": moved.tolist(),
                       "rotation_deg": float(np.degrees(2 * np.arccos(w)))}
    return out


def profile_table(rows: list[dict], windows=WINDOWS) -> str:
    """Median seconds per step by stage in each window, as a Markdown table."""
    stages = list(dict.fromkeys(k for r in rows for k in r["seconds"]))
    lines = ["| window | steps | particles | " + " | ".join(stages) + " | s/step | CG it |",
             "|---" * (len(stages) + 5) + "|"]
    for label, lo, hi in windows:
        chosen = [r for r in rows if lo <= r["time"] < hi]
        if not chosen:
            continue
        med = {s: statistics.median(r["seconds"].get(s, 0.0) for r in chosen) for s in stages}
        total = statistics.median(sum(r["seconds"].values()) for r in chosen)
        lines.append(f"| {label} ({lo}–{hi} s) | {len(chosen)} | "
                     f"{int(statistics.median(r['particles'] for r in chosen)):,} | "
                     + " | ".join(f"{med[s]:.3f}" for s in stages)
                     + f" | {total:.3f} | {statistics.median(r['cg_iterations'] for r in chosen):.0f} |")
    return "\n".join(lines)


def resident_bytes() -> int:
    """Resident memory (bytes) of this process now (Linux; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        return 0


def array_bytes(state) -> int:
    """Bytes of the particle arrays and the neighbour list of ``state``."""
    total = sum(v.nbytes for v in vars(state).values() if isinstance(v, np.ndarray))
    nl = state.neighbors
    while nl is not None:
        total += nl.start.nbytes + nl.index.nbytes
        nl = nl.near
    return total


def run_one(preset: str, changes: list[str]) -> dict:
    """Run Case 4 once with the scene ``changes``, print its profile and what it
    computed, and return the figures (the JSON's content)."""
    scene = cosim.case("case4", preset, changes)
    rows, kinds, fronts, final = [], [], [], {}
    baseline = {}
    started = time.perf_counter()

    def record(sim, report):
        if not baseline:
            # what the run holds besides its particles: the interpreter, the
            # loaded kernels, the engines (the arrays of the first step are left out)
            baseline["bytes"] = resident_bytes() - array_bytes(sim.state)
        rows.append({"time": report.time, "particles": report.particles,
                     "substeps": report.substeps, "cg_iterations": report.iterations,
                     "seconds": report.seconds, "asleep": int((~sim.state.awake).sum())})
        if sim.steps % 100 == 0:
            fronts.append((report.time, bore_front(sim.state)))
        final.update(blocks=block_motion(sim), time=report.time,
                     fluid=int(sim.state.count(Kind.FLUID)))
        if sim.steps % 20 == 0:
            kinds.append({"time": report.time, **kind_counts(sim)})
            print(f"t = {report.time:5.2f} s  particles {report.particles:7d}  "
                  f"wall {time.perf_counter() - started:7.1f} s  substeps {report.substeps}  "
                  f"CG {report.iterations}", flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        summary = cosim.run(scene, out=os.path.join(tmp, "case4.h5"), progress=False,
                            callback=record)
    share = summary.coupling_seconds / summary.wall_seconds
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    before = baseline.get("bytes", 0)
    per_fluid = (peak - before) / max(final["fluid"], 1)
    print(f"{summary.steps} steps to {summary.time:.2f} s: {summary.wall_seconds:.0f} s wall "
          f"({summary.wall_seconds / 60:.1f} min), {summary.particles} particles at the end "
          f"({final['fluid']} fluid), coupling + rigid {share:.2%}, fluid inside blocks "
          f"{summary.inside_blocks}, peak memory {peak / 2 ** 20:.0f} MB "
          f"({per_fluid:.0f} B per fluid particle over the {before / 2 ** 20:.0f} MB besides the particles)")
    print(profile_table(rows))
    for name, m in final["blocks"].items():
        print(f"{name}: displacement {np.linalg.norm(m['displacement']):.4f} m "
              f"({', '.join(f'{v:+.4f}' for v in m['displacement'])}), "
              f"rotation {m['rotation_deg']:.2f}°")
    print("bore front (t s, x m): " + ", ".join(f"{t:.1f} {x:.2f}" for t, x in fronts))
    return {"preset": preset, "set": changes, "wall_seconds": summary.wall_seconds,
            "coupling_share": share, "steps": summary.steps, "peak_bytes": peak,
            "bytes_besides_particles": before, "bytes_per_fluid_particle": per_fluid,
            "particles_start": rows[0]["particles"] if rows else 0,
            "particles_end": summary.particles, "inside_blocks": summary.inside_blocks,
            "rows": rows, "kinds": kinds, "fronts": fronts, "final": final}


def side_by_side(runs: dict[str, dict]) -> str:
    """The wall models' runs as one Markdown table: cost, then each block's
    displacement (m) and its difference from the first model's (%)."""
    names = list(runs)
    first = runs[names[0]]["final"]["blocks"]
    lines = ["| | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]

    def row(label, values):
        lines.append(f"| {label} | " + " | ".join(values) + " |")

    row("wall time (s)", [f"{r['wall_seconds']:.0f}" for r in runs.values()])
    row("particles at the start / end",
        [f"{r['particles_start']:,} / {r['particles_end']:,}" for r in runs.values()])
    row("peak memory (MB)", [f"{r['peak_bytes'] / 2 ** 20:.0f}" for r in runs.values()])
    row("bytes per fluid particle", [f"{r['bytes_per_fluid_particle']:.0f}" for r in runs.values()])
    row("fluid inside blocks", [str(r["inside_blocks"]) for r in runs.values()])
    for block, motion in first.items():
        base = np.linalg.norm(motion["displacement"])
        cells = []
        for r in runs.values():
            d = np.linalg.norm(r["final"]["blocks"][block]["displacement"])
            cells.append(f"{d:.4f} ({100 * (d - base) / base:+.2f} %)" if base else f"{d:.4f}")
        row(f"{block} displacement (m)", cells)
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="paper")
    parser.add_argument("--end-time", type=float, default=None)
    parser.add_argument("--walls", nargs="+", choices=WALLS, default=list(WALLS),
                        help="the wall models to run, each in its own process")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="scene overrides, e.g. numerics.dormancy=false")
    parser.add_argument("--out", default=OUT, help="the JSON written")
    args = parser.parse_args()
    changes = ([f"scene.end_time={args.end_time}"] if args.end_time else []) + args.set
    if len(args.walls) == 1:
        result = run_one(args.preset, changes + [f'numerics.walls="{args.walls[0]}"'])
    else:
        result = {"preset": args.preset, "set": changes, "runs": {}}
        with tempfile.TemporaryDirectory() as tmp:
            for walls in args.walls:
                print(f"## walls = {walls}", flush=True)
                part = os.path.join(tmp, f"{walls}.json")
                command = [sys.executable, __file__, "--preset", args.preset, "--walls", walls,
                           "--out", part] + (["--set", *args.set] if args.set else [])
                if args.end_time:
                    command += ["--end-time", str(args.end_time)]
                subprocess.run(command, check=True)
                with open(part) as fh:
                    result["runs"][walls] = json.load(fh)
        print(side_by_side(result["runs"]))
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as fh:
        json.dump(result, fh, indent=1)


if __name__ == "__main__":
    main()
