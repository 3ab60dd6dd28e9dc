"""What accuracy costs in time: validation problems swept over the numerics.

Each :class:`Job` is one validation problem (:data:`PROBLEMS`) at one set of
numerical settings. The sweep varies one axis at a time away from a base —
particle spacing, pressure-solver tolerance, pressure source, rigid substeps,
time step, wall model (particles or surfaces) — and every job runs as a task on dask.distributed (a LocalCluster
by default, or a scheduler the user already runs). A job that fails is
reported with its error; the others still complete. :func:`write_report`
turns the gathered rows into ``docs/results/accuracy_cost.md`` (tables and the
cheapest settings for 5 % and 1 %), a log–log PNG of error against cost and
the raw rows as JSON.

Cost is wall seconds per simulated second on the worker, with ``threads``
Numba threads per task (1 by default: more threads beside a dask worker's own
slow a small run many-fold, docs/results/accuracy_cost.md); error is relative, against
the problem's reference:

- ``dam_break``: the 2D surge front against Martin & Moyce (max over T ≥ 1);
- ``still_water``: the time-mean bottom pressure against ρg(h − l0/2); the
  noise (standard deviation over ρgh) is reported beside it;
- ``submerged_box``: the time-mean vertical force on a fixed box against ρgV;
- ``block2d``: the 2D analogue of Case 2 (cosim.studies.validation.bore_on_block: the
  paper's bore over its 0.1 m film hitting a free 0.5 m block) — the block's
  displacement at BLOCK_TIME against its converged value, the Richardson
  extrapolation of the three spacing levels (the finest run where their
  differences do not shrink monotonically); the onset time and the most
  fluid particles found inside the block are reported beside it. It replaces
  the quick-preset Case 2 rows, whose spacings changed the film's depth.
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
import traceback
from dataclasses import asdict, dataclass, field

import numba
from fluid import settings as fluid_settings

from .fluid_problems import run_dam_break, run_still_water, run_submerged_box

from .convergence import observed_order
from ..scene import override
from ..simulation import Simulation
from .validation import BLOCK_ONSET, bore_on_block

#: relative errors the report's recommendation asks for
TARGETS = (0.05, 0.01)
#: the 2D block is compared at this time (s): the bore reaches it at ≈ 0.43 s,
#: so it has been sliding for ≈ 2 s.
BLOCK_TIME = 2.5


@dataclass(frozen=True)
class Job:
    """One run of the sweep: ``problem`` at base settings with ``params`` changed.

    ``axes`` are the (axis, position along it) pairs this run belongs to (the
    base run belongs to every axis of its problem)."""

    problem: str
    params: tuple
    changed: tuple = ()
    axes: tuple = ()

    @property
    def settings(self) -> dict:
        return dict(self.params)

    def label(self) -> str:
        """What differs from the base ("base" for the base run)."""
        return ", ".join(f"{k}={v}" for k, v in self.changed) or "base"


@dataclass
class Row:
    """The outcome of one job: cost, size, error, or the failure."""

    job: Job
    status: str
    error: float = math.nan
    particles: int = 0
    cost: float = math.nan  # wall s per simulated s
    seconds: float = math.nan
    extra: dict = field(default_factory=dict)
    message: str = ""


# ------------------------------------------------------------------- problems
def _dam_break(resolution=20, courant=0.2, **settings) -> dict:
    out = run_dam_break(resolution, courant=courant, step_courant=courant, **settings)
    return {"error": float(out["mm_offset_error"].max()), "particles": out["particles"],
            "seconds": out["seconds"], "simulated": out["simulated"],
            "extra": {"speed": float(out["speed_error"]),
                      "vs K&O MPS": float(out["ko_mps_error"].max()),
                      "vs M&M unshifted": float(out["mm_error"].max())}}


def _still_water(spacing=0.05, dt=0.002, **settings) -> dict:
    out = run_still_water(2, spacing, 0.5, 1.0, dt, 1.5, **settings)
    if out["lost"]:
        raise RuntimeError(f"{out['lost']} particles lost from a closed tank")
    return {"error": out["error"], "particles": out["particles"], "seconds": out["seconds"],
            "simulated": out["simulated"],
            "extra": {"noise": out["noise"], "peak speed/√(gh)":
                      out["peak_speed"] / math.sqrt(9.81 * 0.5)}}


def _submerged_box(spacing=0.05, dt=0.002, **settings) -> dict:
    out = run_submerged_box(2, spacing, dt=dt, **settings)
    return {"error": out["error"], "particles": out["particles"], "seconds": out["seconds"],
            "simulated": out["simulated"], "extra": {"|F_x|/ρgV": out["sideways"]}}


def _block2d(spacing=0.05, substeps=1, dt=0.002, end_time=BLOCK_TIME, **settings) -> dict:
    scene = override(bore_on_block(spacing, dt, end_time, motion="dynamic", substeps=substeps),
                     [f"numerics.{k}={json.dumps(v)}" for k, v in settings.items()])
    sim = Simulation(scene)
    start = sim.frames.center[0].copy()
    inside, onset = 0, math.nan
    clock = time.perf_counter()
    while sim.time < end_time - 1e-9:
        sim.step()
        inside = max(inside, sim.particles_inside_blocks())
        if math.isnan(onset) and abs(sim.frames.center[0][0] - start[0]) > BLOCK_ONSET:
            onset = sim.time
    seconds = time.perf_counter() - clock
    moved = sim.frames.center[0] - start
    return {"error": math.nan, "particles": sim.state.size, "seconds": seconds,
            "simulated": sim.time, "extra": {"displacement (m)": float(moved[0]),
                                             "onset (s)": onset,
                                             "most fluid in block": inside}}


PROBLEMS = {"dam_break": _dam_break, "still_water": _still_water,
            "submerged_box": _submerged_box, "block2d": _block2d}

#: base settings and the axes swept away from them, per problem
TOLERANCES = (1e-2, 1e-3, 1e-4, 1e-6, 1e-8)
#: the wall models (fluid.Settings.walls); the 2D block's scene keeps its particle walls
WALLS = fluid_settings.WALLS
SWEEPS = {
    "dam_break": ({"resolution": 20, "solver_tolerance": 1e-6, "pressure_source": "mixed",
                   "courant": 0.2, "walls": "particles"}, {
        "spacing": ("resolution", (10, 20, 40)),
        "tolerance": ("solver_tolerance", TOLERANCES),
        "source": ("pressure_source", ("mixed", "standard")),
        "time step": ("courant", (0.1, 0.2, 0.4)),
        "walls": ("walls", WALLS)}),
    "still_water": ({"spacing": 0.05, "solver_tolerance": 1e-6, "pressure_source": "mixed",
                     "dt": 0.002, "walls": "particles"}, {
        "spacing": ("spacing", (0.1, 0.05, 0.025)),
        "tolerance": ("solver_tolerance", TOLERANCES),
        "source": ("pressure_source", ("mixed", "standard")),
        "time step": ("dt", (0.001, 0.002, 0.004)),
        "walls": ("walls", WALLS)}),
    "submerged_box": ({"spacing": 0.05, "solver_tolerance": 1e-6, "pressure_source": "mixed",
                       "dt": 0.002, "walls": "particles"}, {
        "spacing": ("spacing", (0.1, 0.05, 0.025)),
        "tolerance": ("solver_tolerance", TOLERANCES),
        "source": ("pressure_source", ("mixed", "standard")),
        "time step": ("dt", (0.001, 0.002, 0.004)),
        "walls": ("walls", WALLS)}),
    "block2d": ({"spacing": 0.05, "substeps": 1, "dt": 0.002, "solver_tolerance": 1e-6,
                 "courant": 0.2}, {
        "spacing": ("spacing", (0.1, 0.05, 0.025)),
        "substeps": ("substeps", (1, 2, 4)),
        "time step": ("courant", (0.1, 0.2, 0.4)),
        "tolerance": ("solver_tolerance", (1e-3, 1e-6))}),
}
#: a smoke-test sweep (a minute): coarse, short, two levels per axis
QUICK_SWEEPS = {
    "dam_break": ({"resolution": 8, "solver_tolerance": 1e-6, "pressure_source": "mixed",
                   "courant": 0.2}, {
        "spacing": ("resolution", (8, 12)),
        "tolerance": ("solver_tolerance", (1e-3, 1e-6)),
        "source": ("pressure_source", ("mixed", "standard")),
        "time step": ("courant", (0.2, 0.4))}),
    "still_water": ({"spacing": 0.1, "solver_tolerance": 1e-6, "pressure_source": "mixed",
                     "dt": 0.002}, {
        "spacing": ("spacing", (0.1, 0.0625)),
        "tolerance": ("solver_tolerance", (1e-3, 1e-6)),
        "source": ("pressure_source", ("mixed", "standard")),
        "time step": ("dt", (0.002, 0.004))}),
}

def make_jobs(sweeps: dict | None = None, only=None) -> list[Job]:
    """The jobs of a sweep table (default :data:`SWEEPS`), one per distinct run.

    Args:
        sweeps: {problem: (base params, {axis: (param, values)})}.
        only: problem names to keep (None: all).
    """
    sweeps = SWEEPS if sweeps is None else sweeps
    unknown = sorted(set(only or ()) - set(sweeps))
    if unknown:
        raise ValueError(f"unknown study problem(s) {unknown}; choose from {sorted(sweeps)}")
    jobs: dict[tuple, tuple] = {}
    for problem, (base, axes) in sweeps.items():
        if only and problem not in only:
            continue
        for axis, (param, values) in axes.items():
            for position, value in enumerate(values):
                params = {**base, param: value}
                changed = tuple((k, v) for k, v in params.items() if base.get(k) != v)
                key = (problem, tuple(sorted(params.items())))
                jobs.setdefault(key, (changed, set()))[1].add((axis, position))
    return [Job(problem, params, changed, tuple(sorted(axes)))
            for (problem, params), (changed, axes) in jobs.items()]


def execute(job: Job, threads: int | None = None) -> dict:
    """Run one job (on a worker); ``threads`` Numba threads (None: all)."""
    if threads:
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    return PROBLEMS[job.problem](**job.settings)


def warm_up() -> None:
    """Load (or compile) the Numba kernels on a worker in a 2D and a 3D step, so
    that no job's cost includes them."""
    for dimension in (2, 3):
        run_still_water(dimension, 0.1, 0.3, 0.5, 0.002, 0.004)


# ----------------------------------------------------------------- the sweep
def _client(scheduler: str | None, workers: int):
    from dask.distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster), cluster


def run_study(jobs: list[Job], client=None, scheduler: str | None = None, workers: int = 1,
              threads: int | None = 1, log=print) -> list[Row]:
    """Run every job as a dask task and gather one :class:`Row` each.

    Args:
        jobs: from :func:`make_jobs`.
        client: a ``dask.distributed.Client`` to use as it is; otherwise one is
            made for ``scheduler`` (an address) or a LocalCluster of ``workers``
            processes, and closed at the end.
        threads: Numba threads per task (None: all of the worker's cores).
            Every worker first runs :func:`warm_up`.
        log: called with one line per finished job.
    """
    from dask.distributed import as_completed
    own = client is None
    cluster = None
    if own:
        client, cluster = _client(scheduler, workers)
    try:
        client.run(warm_up)
        futures = {client.submit(execute, job, threads, pure=False, retries=0): k
                   for k, job in enumerate(jobs)}
        rows: list[Row] = [None] * len(jobs)
        for done, future in enumerate(as_completed(futures), 1):
            job = jobs[futures[future]]
            try:
                out = future.result()
                row = Row(job, "ok", out["error"], int(out["particles"]),
                          out["seconds"] / out["simulated"], out["seconds"], out["extra"])
            except Exception as err:  # a failed run is a row, not the end of the sweep
                text = "".join(traceback.format_exception_only(type(err), err)).strip()
                row = Row(job, "failed", message=text)
            rows[futures[future]] = row
            log(f"[{done}/{len(jobs)}] {job.problem} {job.label()}: "
                + (f"{row.seconds:.1f} s, error {row.error:.3g}" if row.status == "ok"
                   else f"FAILED: {row.message}"))
    finally:
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    score_self_convergence(rows)
    return rows


def score_self_convergence(rows: list[Row]) -> None:
    """The 2D block's error, in place: its displacement against the Richardson
    extrapolation of the spacing levels run at the base's other settings
    (``extra["reference (m)"]``), or against the finest of them (marked
    ``reference``) when there are fewer than three or their differences do not
    shrink monotonically."""
    block = [r for r in rows if r.job.problem == "block2d" and r.status == "ok"]
    if not block:
        return
    levels = sorted((r for r in block if set(dict(r.job.changed)) <= {"spacing"}),
                    key=lambda r: -r.job.settings["spacing"])
    finest = levels[-1] if levels else min(block, key=lambda r: r.job.settings["spacing"])
    reference = finest.extra["displacement (m)"]
    order = None
    if len(levels) >= 3:
        order = observed_order(*(r.extra["displacement (m)"] for r in levels[-3:]))
        if order.monotone:
            reference = order.extrapolated
    for r in block:
        r.extra["reference (m)"] = reference
        if (order is None or not order.monotone) and r is finest:
            r.error = math.nan
            r.extra["reference"] = True
        elif reference != 0:
            r.error = abs(r.extra["displacement (m)"] / reference - 1)


def cheapest(rows: list[Row], target: float) -> Row | None:
    """The cheapest successful row (per simulated second) with error ≤ ``target``."""
    good = [r for r in rows if r.status == "ok" and math.isfinite(r.error) and r.error <= target]
    return min(good, key=lambda r: r.cost) if good else None


# ------------------------------------------------------------------ reports
def _fmt(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else ""
    if isinstance(value, float):
        return "–" if not math.isfinite(value) else f"{value:.3g}"
    return str(value)


AXIS_ORDER = ("spacing", "tolerance", "source", "time step", "substeps")


def _axis_rank(axis: str) -> tuple:
    return (AXIS_ORDER.index(axis) if axis in AXIS_ORDER else len(AXIS_ORDER), axis)


def _table(rows: list[Row], problem: str) -> list[str]:
    mine = [r for r in rows if r.job.problem == problem]
    extras = sorted({k for r in mine for k in r.extra if k != "reference"})
    head = ["axis", "changed from base", "particles", "wall s / sim s", "error"] + extras
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for axis in sorted({a for r in mine for a, _ in r.job.axes}, key=_axis_rank):
        along = [r for r in mine if axis in dict(r.job.axes)]
        for r in sorted(along, key=lambda r: dict(r.job.axes)[axis]):
            error = "reference" if r.extra.get("reference") else (
                _fmt(r.error) if r.status == "ok" else "FAILED")
            cells = [axis, r.job.label(), _fmt(r.particles) if r.status == "ok" else "",
                     _fmt(r.cost), error] + [_fmt(r.extra.get(k, "")) for k in extras]
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def _recommendation(rows: list[Row], problem: str) -> list[str]:
    mine = [r for r in rows if r.job.problem == problem]
    lines = []
    for target in TARGETS:
        best = cheapest(mine, target)
        lines.append(f"- **{problem}**, error ≤ {target:.0%}: " + (
            f"{best.job.label()} — {best.cost:.3g} wall s per simulated s, "
            f"{best.particles} particles, error {best.error:.2%}" if best else
            "no setting of the sweep reaches it"))
    return lines


def machine_line(threads: int | None, workers: int) -> str:
    """Where the figures were measured."""
    return (f"{platform.node() or 'host'}: {os.cpu_count()} cores, {platform.machine()}, "
            f"Python {platform.python_version()}; {workers} worker process(es), "
            f"{threads or 'all'} Numba thread(s) per run")


def write_report(rows: list[Row], path: str, header: str | dict[str, str] = "",
                 notes: str = "") -> list[str]:
    """Write the Markdown tables at ``path``, the plot (``.png``) and the rows
    (``.json``) beside it; ``header`` says where the rows were measured (one
    line, or per problem); ``notes`` (Markdown) go at the end, under "Reading
    the results". Returns the paths written."""
    stem = os.path.splitext(path)[0]
    problems = list(dict.fromkeys(r.job.problem for r in rows))
    headers = header if isinstance(header, dict) else {p: header for p in problems}
    header = header_text(headers)
    lines = ["# What accuracy costs in time", "",
             "Written by `cosim study` (`cosim/studies/accuracy_cost.py`); one axis at a time is changed "
             "from each problem's base. Cost is wall seconds per simulated second; error "
             "is relative (see the module docstring for each reference).", ""]
    if header:
        lines += [header, ""]
    lines += [f"![error against cost]({os.path.basename(stem)}.png)", ""]
    for problem in problems:
        lines += [f"## {problem}", ""] + _table(rows, problem) + [""]
    lines += ["## Cheapest settings of the sweep", ""]
    for problem in problems:
        lines += _recommendation(rows, problem)
    failed = [r for r in rows if r.status != "ok"]
    if failed:
        lines += ["", "## Failed runs", ""]
        lines += [f"- {r.job.problem} {r.job.label()}: `{r.message}`" for r in failed]
    if notes:
        lines += ["", "## Reading the results", "", notes.strip()]
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    with open(stem + ".json", "w", encoding="utf-8") as fh:
        json.dump({"header": header, "headers": headers,
                   "rows": [{**asdict(r), "job": asdict(r.job)} for r in rows]},
                  fh, indent=1, default=str)
    return [path, plot_error_cost(rows, stem + ".png"), stem + ".json"]


def load_rows(path: str) -> tuple[dict[str, str], list[Row]]:
    """(header per problem, rows) of a study's JSON (written by
    :func:`write_report`); ValueError naming the file when it is not one."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
        rows = []
        for item in data["rows"]:
            job = item.pop("job")
            job = Job(job["problem"], tuple(map(tuple, job["params"])),
                      tuple(map(tuple, job["changed"])), tuple(map(tuple, job["axes"])))
            rows.append(Row(job=job, **item))
        headers = data.get("headers") or {r.job.problem: data["header"] for r in rows}
        return headers, rows
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a study's rows (not text)") from None
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not a study's rows (not JSON: {err})") from None
    except (KeyError, TypeError, AttributeError) as err:
        raise ValueError(f"{path}: not a study's rows (JSON without the study's "
                         f"fields: {err})") from None


def merge_rows(studies: list[tuple[dict[str, str], list[Row]]]
               ) -> tuple[dict[str, str], list[Row]]:
    """One report's (header per problem, rows) from several studies', in order:
    a problem's rows, and the header saying where they were measured, come
    from the last study that ran it, so a problem re-run alone replaces its
    rows in an earlier sweep."""
    source: dict[str, int] = {}
    for index, (_, rows) in enumerate(studies):
        for row in rows:
            source[row.job.problem] = index
    rows = [row for index, (_, rows) in enumerate(studies) for row in rows
            if source[row.job.problem] == index]
    return {p: studies[i][0].get(p, "") for p, i in source.items()}, rows


def header_text(headers: dict[str, str]) -> str:
    """One line from a header per problem: the header alone where every
    problem shares it, else each header after the problems it belongs to."""
    distinct = list(dict.fromkeys(headers.values()))
    if len(distinct) <= 1:
        return distinct[0] if distinct else ""
    return " ".join(", ".join(p for p, h in headers.items() if h == text) + f": {text}"
                    for text in distinct)


#: the files a study writes in its folder
REPORT_NAMES = ("accuracy_cost.md", "accuracy_cost.png", "accuracy_cost.json")


def report_path(folder: str, overwrite: bool = False) -> str:
    """The report's path in ``folder`` (made if missing); ValueError when it would
    replace an earlier study's files and ``overwrite`` is false."""
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise ValueError(f"--out {folder}: a file, not a folder")
    for name in REPORT_NAMES:
        existing = os.path.join(folder, name)
        if os.path.exists(existing) and not overwrite:
            raise ValueError(f"{existing} exists (an earlier study): pass --overwrite to "
                             "replace it, or choose another --out")
    os.makedirs(folder, exist_ok=True)
    return os.path.join(folder, REPORT_NAMES[0])


def plot_error_cost(rows: list[Row], path: str) -> str:
    """Error against wall time per simulated second, log–log, one colour per
    problem and one marker per axis; errors below 1e-4 are drawn at 1e-4."""
    from ..plots import _pyplot
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5))
    markers = dict(zip(AXIS_ORDER, "osD^v"))
    problems = list(dict.fromkeys(r.job.problem for r in rows))
    for colour, problem in zip(plt.rcParams["axes.prop_cycle"].by_key()["color"], problems):
        for r in rows:
            if r.job.problem != problem or r.status != "ok" or not math.isfinite(r.error):
                continue
            axis = r.job.axes[0][0] if len(r.job.axes) == 1 else "base"
            ax.loglog(r.cost, max(r.error, 1e-4), markers.get(axis, "*"),
                      color=colour, mfc="none")
        ax.plot([], [], "o", color=colour, mfc="none", label=problem)
    for axis, m in {**markers, "base": "*"}.items():
        ax.plot([], [], m, color="grey", mfc="none", label=f"axis: {axis}")
    for target in TARGETS:
        ax.axhline(target, color="k", lw=0.6, ls=":")
    ax.set_xlabel("wall seconds per simulated second")
    ax.set_ylabel("relative error")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
