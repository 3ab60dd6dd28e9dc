"""The ``cosim`` command line.

Every user mistake ends in one line on stderr (``cosim: error: …``) and a
non-zero exit status, before any work starts where it can be known then;
``--debug`` shows the traceback instead (docs/results/reliability.md). Exit statuses:
0 done, 1 the simulation failed, 2 bad input or files, 130 interrupted.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings

import rigid

from .cases import PRESETS, resolve


def _time(text: str) -> float:
    """An argparse type: a finite time in seconds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds (got {text})")
    return value


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors as the one line every other error is."""

    def error(self, message):
        self.exit(2, f"cosim: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``cosim`` command."""
    common = _Parser(add_help=False)
    common.add_argument("--debug", action="store_true",
                        help="show the Python traceback of an error")
    parser = _Parser(
        prog="cosim", parents=[common],
        description="Fluid–rigid co-simulation of tsunami bores hitting blocks (MPS + PyBullet).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    run = sub.add_parser("run", parents=[common], help="run a scene file or a Case (case1..case4)")
    run.add_argument("scene", nargs="?", help="a scene file (TOML) or case1..case4")
    run.add_argument("--resume", metavar="FILE",
                     help="continue the run FILE from its checkpoint; with "
                     "--set scene.end_time=T extend a finished run")
    run.add_argument("--preset", choices=sorted(PRESETS),
                     help="a Case's preset (default paper); scene files take --set instead")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scene key, e.g. numerics.spacing=0.2 or block.b0.density=500")
    run.add_argument("--out", help="HDF5 output file (default: output.path of the scene)")
    run.add_argument("--overwrite", action="store_true",
                     help="replace an existing run file, its .xdmf and its checkpoint")
    run.add_argument("--backend", choices=list(rigid.backends()), help="rigid backend")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    plan = sub.add_parser("plan", parents=[common],
                          help="print the effects a scene will simulate and why, and its cost")
    plan.add_argument("scene")
    plan.add_argument("--preset", choices=sorted(PRESETS))
    plan.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    for sub_parser in (run, plan):
        sub_parser.add_argument("--device", metavar="DEVICE",
                                help="where the fluid runs, cpu or cuda: --set "
                                "numerics.device=DEVICE (cuda: experimental, "
                                "docs/explanation/gpu.md)")
    contacts = sub.add_parser("contacts", parents=[common], help="the contact stack at a saved time")
    contacts.add_argument("file")
    contacts.add_argument("--time", type=_time, required=True)
    plot = sub.add_parser("plot", parents=[common],
                          help="paper-style plan and side views, or block histories")
    plot.add_argument("file")
    what = plot.add_mutually_exclusive_group(required=True)
    what.add_argument("--time", type=_time, help="frame time (s) of the plan and side views")
    what.add_argument("--bodies", action="store_true", help="block displacement and rotation")
    what.add_argument("--margins", action="store_true",
                      help="friction utilisation, tipping and lift-off margins against time")
    plot.add_argument("--out", help="file name prefix (default: the run file's)")
    study = sub.add_parser("study", parents=[common], help="sweep the numerics: error against "
                           "wall time (dask.distributed)")
    study.add_argument("--out", metavar="DIR",
                       help="folder of the report (accuracy_cost.md, .png, .json); default a "
                       "new study-YYYYMMDD-HHMMSS folder here")
    study.add_argument("--overwrite", action="store_true",
                       help="replace an earlier study's report in --out")
    study.add_argument("--notes", metavar="FILE",
                       help="Markdown to append under 'Reading the results'")
    study.add_argument("--from-rows", metavar="JSON", nargs="+",
                       help="rewrite the report from studies' rows instead of running; "
                       "of several, a problem's rows come from the last that has it")
    study.add_argument("--quick", action="store_true",
                       help="a smoke-test sweep (coarse, two levels per axis)")
    study.add_argument("--only", nargs="+", metavar="PROBLEM",
                       help="dam_break, still_water, submerged_box and/or block2d")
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
    import fluid

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    previous_hook, previous_show = sys.unraisablehook, warnings.showwarning
    warnings.showwarning = _warning_line(previous_show)
    if not args.debug:
        sys.unraisablehook = _quiet_h5py_cleanup
    try:
        return COMMANDS[args.command](args)
    except fluid.SimulationError as err:
        if args.debug:
            raise
        print(f"cosim: error: the simulation failed: {err}. {_advice(args)}", file=sys.stderr)
        return 1
    except (ValueError, OSError) as err:
        if args.debug:
            raise
        print(f"cosim: error: {_one_line(err)}", file=sys.stderr)
        return 2
    finally:
        import gc
        gc.collect()  # h5py objects a failed write left behind complain here, not later
        sys.unraisablehook, warnings.showwarning = previous_hook, previous_show


def _warning_line(previous):
    """A ``warnings.showwarning`` that prints the package's own warnings as the
    one line ``cosim: warning: …`` on stderr and hands others to ``previous``."""
    from .plan import LightBodyWarning

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        if issubclass(category, LightBodyWarning):
            print(f"cosim: warning: {message}", file=sys.stderr)
        else:
            previous(message, category, filename, lineno, file, line)
    return show


def _quiet_h5py_cleanup(unraisable) -> None:
    """After a failed write (a full disk) h5py's objects complain again as they
    are freed; the error was reported once already. Others go to Python's hook."""
    if "h5py" not in repr(unraisable.object) and "h5py" not in str(unraisable.err_msg):
        sys.__unraisablehook__(unraisable)


def _one_line(err: Exception) -> str:
    if isinstance(err, OSError) and err.strerror and err.filename:
        return f"{err.filename}: {err.strerror}"
    return " ".join(str(err).split())


def _advice(args) -> str:
    where = f" in {args.out or args.resume}" if getattr(args, "out", None) or \
        getattr(args, "resume", None) else ""
    return (f"What was written before it is kept{where}. Try a shorter numerics.dt or a "
            "lower numerics.courant (e.g. --set numerics.courant=0.1 --overwrite)")


def _run(args) -> int:
    from .output import open_run
    from .run import run
    args.set = _device_as_set(args)
    if args.resume:
        if args.scene is not None:
            raise ValueError(f"--resume {args.resume} takes no scene ({args.scene}): the run "
                             "file holds its scene; change it with --set")
        if args.out is not None:
            raise ValueError(f"--out {args.out} with --resume: a resumed run continues its own "
                             f"file {args.resume}")
        if args.preset is not None:
            raise ValueError("--preset with --resume: the run file holds its scene")
        if args.overwrite:
            raise ValueError("--overwrite with --resume: resuming never replaces the run")
        scene = None
        if args.set:
            from .scene import override
            saved = open_run(args.resume)
            scene = override(saved.scene, args.set)
            saved.close()
        out = args.resume
    else:
        if args.scene is None:
            raise ValueError("run needs a scene (a TOML file or case1..case4) or --resume FILE")
        scene = resolve(args.scene, args.preset, args.set)
        out = args.out or scene.output.path or f"{scene.info.name}.h5"
    summary = run(scene, out=out, progress=not args.quiet, backend=args.backend,
                  resume=args.resume is not None, overwrite=args.overwrite)
    scene = summary.simulation.scene
    share = summary.coupling_seconds / summary.wall_seconds if summary.wall_seconds else 0.0
    print(f"{scene.info.name}: {summary.steps} steps to t = {summary.time:.6g} s in "
          f"{summary.wall_seconds:.1f} s ({summary.particles} particles; coupling + rigid "
          f"{share:.1%}); fluid inside blocks: {summary.inside_blocks}; wrote {out}"
          + (" (interrupted: cosim run --resume continues it)" if summary.interrupted else ""))
    for name, r in summary.simulation.records().items():
        print(f"  {name}: position {r.position.round(3).tolist()}")
    return 130 if summary.interrupted else 0


def _device_as_set(args) -> list[str]:
    """``--set`` with ``--device D`` as ``numerics.device=D``."""
    return args.set + ([f"numerics.device={args.device}"] if args.device else [])


def _plan(args) -> int:
    from .estimate import InsufficientMemory, check_memory, estimate
    from .plan import light_body_warnings, make_plan
    scene = resolve(args.scene, args.preset, _device_as_set(args))
    print(make_plan(scene).text())
    for line in light_body_warnings(scene):
        print(f"cosim: warning: {line}", file=sys.stderr)
    print(_resolved(scene, args.preset))
    print("\n".join(estimate(scene).lines()))
    try:
        check_memory(scene)
    except InsufficientMemory as err:
        print(f"cosim: error: {err}", file=sys.stderr)
        return 2
    return 0


def _resolved(scene, preset: str | None) -> str:
    """The scene's resolved numbers, as one line."""
    ch = scene.channel
    settings = scene.settings
    across = f" × {ch.width:g}" if scene.dimension == 3 else ""
    label = f"preset {preset}" if preset else "no preset"
    return (f"{scene.info.name} ({label}): {scene.dimension}D, spacing {settings.spacing:g} m, "
            f"channel {ch.length:g}{across} × {ch.height:g} m, end time "
            f"{scene.info.end_time:g} s, dt {scene.numerics.dt:g} s, Courant "
            f"{settings.courant:g}")


def _contacts(args) -> int:
    import rigid
    from .output import open_run
    run = open_run(args.file)
    used = run.step_time(args.time)
    print(f"contacts at the step t = {used:.6g} s"
          + (f" (the step nearest {args.time:g} s)" if abs(used - args.time) > 1e-9 else ""))
    print(rigid.contact_stack(run.contacts(args.time),
                              utilisation=run.utilisation(args.time)).text())
    print(margins_text(run.margins(args.time)))
    return 0


def margins_text(margins: dict) -> str:
    """One line per block: its tipping margins about the bottom edges and its
    lift-off margin (cosim.margins; below 1 the constraint fails)."""
    from .margins import EDGES
    lines = ["margins (holding / breaking; < 1 fails):"]
    for name, (tipping, lift_off) in margins.items():
        edges = " ".join(f"{e} {m:.3g}" for e, m in zip(EDGES, tipping))
        lines.append(f"  {name}: tipping {edges}; lift-off {lift_off:.3g}")
    return "\n".join(lines)


def _plot(args) -> int:
    import os

    from . import plots
    from .output import open_run
    run = open_run(args.file)
    prefix = args.out or os.path.splitext(args.file)[0]
    if args.bodies:
        written = [plots.body_history(run, f"{prefix}_bodies.png")]
    elif args.margins:
        written = [plots.margins_history(run, f"{prefix}_margins.png")]
    else:
        used = run.frame_time(args.time)
        print(f"frame {plots.frame_label(args.time, used)}")
        stem = f"{prefix}_t{used:.2f}"
        written = [plots.plan_view(run, args.time, f"{stem}_plan.png"),
                   plots.side_view(run, args.time, f"{stem}_side.png")]
    print("\n".join(written))
    return 0


def _study(args) -> int:
    import os
    import time

    from .studies import accuracy_cost as study
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1 (got {args.workers})")
    if args.threads is not None and args.threads < 1:
        raise ValueError(f"--threads must be >= 1 (got {args.threads})")
    notes = ""
    if args.notes:
        if not os.path.isfile(args.notes):
            raise ValueError(f"--notes {args.notes}: no such file")
        with open(args.notes, encoding="utf-8") as fh:
            notes = fh.read()
    for path in args.from_rows or ():
        if not os.path.isfile(path):
            raise ValueError(f"--from-rows {path}: no such file")
    loaded = (study.merge_rows([study.load_rows(p) for p in args.from_rows])
              if args.from_rows else None)
    out = study.report_path(args.out or time.strftime("study-%Y%m%d-%H%M%S"), args.overwrite)
    if loaded is not None:
        header, rows = loaded
        print("\n".join(study.write_report(rows, out, header, notes)))
        return 0
    jobs = study.make_jobs(study.QUICK_SWEEPS if args.quick else study.SWEEPS, args.only)
    where = args.scheduler or study.machine_line(args.threads, args.workers)
    print(f"{len(jobs)} runs on {where}; the report goes to {out}", flush=True)
    rows = study.run_study(jobs, scheduler=args.scheduler, workers=args.workers,
                           threads=args.threads, log=lambda line: print(line, flush=True))
    header = f"Measured on {where}, {time.strftime('%Y-%m-%d')}, {len(rows)} runs."
    print("\n".join(study.write_report(rows, out, header, notes)))
    return 1 if any(r.status != "ok" for r in rows) else 0


COMMANDS = {"run": _run, "plan": _plan, "contacts": _contacts, "plot": _plot, "study": _study}


if __name__ == "__main__":
    sys.exit(main())
