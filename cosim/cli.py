"""The ``cosim`` command line."""

from __future__ import annotations

import argparse
import sys

from .cases import PRESETS, resolve


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``cosim`` command."""
    parser = argparse.ArgumentParser(
        prog="cosim",
        description="Fluid–rigid co-simulation of tsunami bores hitting blocks (MPS + PyBullet).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    run = sub.add_parser("run", help="run a scene file or a Case (case1..case4)")
    run.add_argument("scene", nargs="?", help="a scene file (TOML) or case1..case4")
    run.add_argument("--resume", metavar="FILE",
                     help="continue the run FILE from its last checkpoint")
    run.add_argument("--preset", default="paper", choices=sorted(PRESETS))
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scene key, e.g. numerics.spacing=0.2 or block.b0.density=500")
    run.add_argument("--out", help="HDF5 output file (default: output.path of the scene)")
    run.add_argument("--backend", choices=["pybullet", "reference"], help="rigid backend")
    run.add_argument("--quiet", action="store_true", help="no progress line")
    plan = sub.add_parser("plan", help="print the effects a scene will simulate and why")
    plan.add_argument("scene")
    plan.add_argument("--preset", default="paper", choices=sorted(PRESETS))
    plan.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    contacts = sub.add_parser("contacts", help="the contact stack at a saved time")
    contacts.add_argument("file")
    contacts.add_argument("--time", type=float, required=True)
    plot = sub.add_parser("plot", help="paper-style plan and side views, or block histories")
    plot.add_argument("file")
    what = plot.add_mutually_exclusive_group(required=True)
    what.add_argument("--time", type=float, help="frame time (s) of the plan and side views")
    what.add_argument("--bodies", action="store_true", help="block displacement and rotation")
    plot.add_argument("--out", help="file name prefix (default: the run file's)")
    study = sub.add_parser("study", help="sweep the numerics: error against wall time "
                           "(dask.distributed)")
    study.add_argument("--out", default="docs/accuracy_cost.md",
                       help="Markdown report; the PNG and JSON go beside it")
    study.add_argument("--notes", metavar="FILE",
                       help="Markdown to append under 'Reading the results'")
    study.add_argument("--from-rows", metavar="JSON",
                       help="rewrite the report from a study's rows instead of running")
    study.add_argument("--quick", action="store_true",
                       help="a smoke-test sweep (coarse, two levels per axis, ≈ 1 min)")
    study.add_argument("--only", nargs="+", metavar="PROBLEM",
                       help="dam_break, still_water, submerged_box and/or case2")
    study.add_argument("--scheduler", metavar="ADDRESS",
                       help="a running dask scheduler (default: a LocalCluster)")
    study.add_argument("--workers", type=int, default=1,
                       help="LocalCluster worker processes (default 1)")
    study.add_argument("--threads", type=int, default=1,
                       help="Numba threads per run (default 1: a worker that also runs "
                       "dask's own threads slows down many-fold with more)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``cosim`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return COMMANDS[args.command](args)
    except ValueError as err:
        print(f"cosim: error: {err}", file=sys.stderr)
        return 2


def _run(args) -> int:
    from .run import run
    if args.scene is None and args.resume is None:
        raise ValueError("run needs a scene (or --resume FILE)")
    scene = resolve(args.scene, args.preset, args.set) if args.scene else None
    if args.resume:
        out = args.resume
    else:
        out = args.out or scene.output.path or f"{scene.scene.name}.h5"
    summary = run(scene, out=out, progress=not args.quiet, backend=args.backend,
                  resume=args.resume is not None)
    scene = summary.simulation.scene
    share = summary.coupling_seconds / summary.wall_seconds if summary.wall_seconds else 0.0
    print(f"{scene.scene.name}: {summary.steps} steps to t = {summary.time:.3f} s in "
          f"{summary.wall_seconds:.1f} s ({summary.particles} particles; coupling + rigid "
          f"{share:.1%}); fluid inside blocks: {summary.inside_blocks}; wrote {out}"
          + (" (interrupted)" if summary.interrupted else ""))
    for name, r in summary.simulation.records().items():
        print(f"  {name}: position {r.position.round(3).tolist()}")
    return 130 if summary.interrupted else 0


def _plan(args) -> int:
    from .plan import make_plan
    print(make_plan(resolve(args.scene, args.preset, args.set)).text())
    return 0


def _contacts(args) -> int:
    import rigid
    from .output import open_run
    run = open_run(args.file)
    print(rigid.contact_stack(run.contacts(args.time)).text())
    return 0


def _plot(args) -> int:
    import os

    from . import plots
    from .output import open_run
    run = open_run(args.file)
    prefix = args.out or os.path.splitext(args.file)[0]
    if args.bodies:
        written = [plots.body_history(run, f"{prefix}_bodies.png")]
    else:
        stem = f"{prefix}_t{args.time:.2f}"
        written = [plots.plan_view(run, args.time, f"{stem}_plan.png"),
                   plots.side_view(run, args.time, f"{stem}_side.png")]
    print("\n".join(written))
    return 0


def _study(args) -> int:
    import os

    from . import study
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1 (got {args.workers})")
    if args.threads is not None and args.threads < 1:
        raise ValueError(f"--threads must be >= 1 (got {args.threads})")
    notes = ""
    if args.notes:
        if not os.path.exists(args.notes):
            raise ValueError(f"--notes {args.notes}: no such file")
        with open(args.notes, encoding="utf-8") as fh:
            notes = fh.read()
    if args.from_rows:
        if not os.path.exists(args.from_rows):
            raise ValueError(f"--from-rows {args.from_rows}: no such file")
        header, rows = study.load_rows(args.from_rows)
        print("\n".join(study.write_report(rows, args.out, header, notes)))
        return 0
    jobs = study.make_jobs(study.QUICK_SWEEPS if args.quick else study.SWEEPS, args.only)
    where = args.scheduler or study.machine_line(args.threads, args.workers)
    print(f"{len(jobs)} runs on {where}", flush=True)
    rows = study.run_study(jobs, scheduler=args.scheduler, workers=args.workers,
                           threads=args.threads, log=lambda line: print(line, flush=True))
    header = f"Measured on {where}, {len(rows)} runs."
    print("\n".join(study.write_report(rows, args.out, header, notes)))
    return 1 if any(r.status != "ok" for r in rows) else 0


COMMANDS = {"run": _run, "plan": _plan, "contacts": _contacts, "plot": _plot, "study": _study}


if __name__ == "__main__":
    sys.exit(main())
