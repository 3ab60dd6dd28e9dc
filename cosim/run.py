"""The run loop: time, output schedule, checkpoints, progress, Ctrl-C and SIGTERM.

A run file never loses what it holds (docs/results/reliability.md):

- an existing run file, its XDMF index or its checkpoint is replaced only with
  ``overwrite=True`` (``--overwrite``);
- every run has an identity (a random run id and the hash of its resolved
  scene) stored in the run file and in its checkpoint ``RUN.h5.ckpt``;
  resuming refuses a checkpoint with another run id, or whose scene does not
  match its hash, and then changes nothing;
- a lock (``RUN.h5.lock``) refuses a second run aimed at a file in use;
- the checkpoint is written atomically, never from a state that failed;
- Ctrl-C and SIGTERM end the run after the current Courant substep.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import math
import os
import signal
import sys
import time as clock
import uuid
from collections.abc import Callable
from dataclasses import dataclass, replace

from . import checkpoint, estimate
from .output import FRAME_BYTES_PER_PARTICLE, RunWriter, open_run, read_identity, xdmf_path
from .schema import Scene, changed_keys, scene_hash
from .simulation import Simulation

#: keys a resumed run may change: it extends a finished run or changes its output
EXTENSIBLE = ("scene.end_time", "output.")


class RunError(ValueError):
    """A run that cannot start or go on; the message names the file and what to do."""


class RunStopped(RunError):
    """A run stopped (Ctrl-C, SIGTERM) before its end; its checkpoint resumes it."""


@dataclass
class RunSummary:
    """How a run went."""

    path: str | None
    time: float
    steps: int
    particles: int
    wall_seconds: float
    coupling_seconds: float
    interrupted: bool
    inside_blocks: int
    simulation: Simulation


def checkpoint_path(out: str) -> str:
    """The checkpoint of a run file: the whole file name with ``.ckpt``."""
    return f"{out}.ckpt"


def run_files(out: str) -> tuple[str, str, str]:
    """(run file, XDMF index, checkpoint) of a run."""
    return out, xdmf_path(out), checkpoint_path(out)


def write_checkpoint(path: str, sim: Simulation, identity: dict, writer: RunWriter) -> None:
    """Write the simulation's checkpoint with the run's identity, as data only
    (:mod:`cosim.checkpoint`), atomically: the run file accepts its SHA-256
    before it replaces the last one and forgets the last one after, so that a
    kill, or a full disk, leaves a checkpoint the run file accepts."""
    data = checkpoint.dump({**sim.checkpoint(), **identity})
    new = checkpoint.digest(data)
    writer.accept_checkpoints([*writer.checkpoints[-1:], new])
    tmp = path + ".tmp"
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise
    writer.accept_checkpoints([new])


def read_checkpoint(path: str, accepted: list[str]) -> dict:
    """The checkpoint at ``path``, verified against the SHA-256 its run file
    accepts before anything of it is parsed (RunError naming the file)."""
    if not os.path.exists(path):
        raise RunError(f"no checkpoint {path}: nothing to resume")
    try:
        with open(path, "rb") as fh:
            data = fh.read()
        return checkpoint.load(data, path, accepted)
    except OSError as err:
        raise RunError(f"{path}: cannot read the checkpoint ({err.strerror})") from None
    except checkpoint.CheckpointError as err:
        raise RunError(str(err)) from None


@contextlib.contextmanager
def run_lock(out: str):
    """Hold ``out.lock`` for a run; refuse when another process holds it."""
    path = f"{out}.lock"
    try:
        fh = open(path, "a+")
    except OSError as err:
        raise RunError(f"cannot write beside {out}: {err.strerror}") from None
    try:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunError(f"{out} is in use by another run (its lock {path} is held)") \
                from None
        try:
            yield
        finally:
            with contextlib.suppress(OSError):
                os.remove(path)
            fcntl.flock(fh, fcntl.LOCK_UN)
    finally:
        fh.close()


def check_output_path(out: str) -> None:
    """Raise RunError when ``out`` cannot be a run file: a directory, or in a
    directory that does not exist."""
    if os.path.isdir(out):
        raise RunError(f"{out} is a directory: give the run file's name "
                       f"(e.g. {os.path.join(out, 'run.h5')})")
    parent = os.path.dirname(out) or "."
    if not os.path.isdir(parent):
        raise RunError(f"{out}: no directory {parent}")


def _refuse_overwrite(out: str) -> None:
    for path in run_files(out):
        if os.path.exists(path):
            raise RunError(f"{path} exists (from an earlier run): pass --overwrite "
                           f"(overwrite=True) to replace the run {out}, or choose another --out")


def _resume_point(out: str, scene: Scene | None, backend: str | None):
    """(checkpoint, scene to run, identity) of a run to resume; checks that the
    checkpoint is this file's and that only extensible keys changed."""
    if not os.path.exists(out):
        raise RunError(f"no run file {out}: nothing to resume")
    identity = read_identity(out)
    on_file = identity["run_id"]
    snapshot = read_checkpoint(checkpoint_path(out), identity["checkpoints"])
    mine = snapshot.get("run_id")
    if on_file is None or mine != on_file:
        raise RunError(f"{checkpoint_path(out)} belongs to another run (run id {mine}, "
                       f"{out} has {on_file}): not resumed, nothing changed")
    old = snapshot["scene"]
    if snapshot.get("scene_hash") != scene_hash(old):
        raise RunError(f"{checkpoint_path(out)}: its scene does not match its hash (a damaged "
                       "or edited checkpoint): not resumed, nothing changed")
    scene = old if scene is None else scene
    if backend is not None:
        scene = replace(scene, rigid=replace(scene.rigid, backend=backend))
    fixed = [k for k in changed_keys(old, scene) if not k.startswith(EXTENSIBLE)]
    if fixed:
        raise RunError(f"resuming {out} cannot change {', '.join(fixed)} (only scene.end_time "
                       "and output.* may change): start a new run instead")
    if scene.info.end_time <= snapshot["time"] + _eps(scene):
        raise RunError(f"{out} already reaches t = {snapshot['time']:.6g} s: nothing to resume "
                       f"(extend it with --set scene.end_time=T, T > {snapshot['time']:.6g})")
    snapshot["scene"] = scene
    return snapshot, scene, {"run_id": on_file, "scene_hash": scene_hash(scene)}


def _eps(scene: Scene) -> float:
    """Time tolerance (s): far below a step, far above the round-off of a sum of steps."""
    return 1e-6 * scene.numerics.dt


def _next_time(t: float, every: float, eps: float) -> float:
    """The first multiple of ``every`` after ``t``."""
    return every * (math.floor((t + eps) / every) + 1)


class _Progress:
    """tqdm's bar over simulated seconds, started after the first step so that
    Numba's compilation does not enter its rate and ETA."""

    def __init__(self, sim: Simulation, end: float, show: bool):
        self.show, self.end, self.bar = show, end, None
        if show and sim.state is not None and not estimate.kernels_cached():
            sys.stderr.write("compiling the Numba kernels (the first run on this machine, "
                             "about a minute) …\n")
            sys.stderr.flush()

    def update(self, sim: Simulation, report) -> None:
        if not self.show:
            return
        done = min(sim.time, self.end)
        if self.bar is None:
            from tqdm import tqdm
            self.bar = tqdm(total=self.end, initial=done, file=sys.stderr, smoothing=0.1,
                            bar_format="t = {n:.3f} / {total:.3f} s |{bar}| "
                                       "[{elapsed} < {remaining}] {desc}")
        self.bar.set_description_str(f"{report.particles:,} particles, "
                                     f"{report.substeps} substep(s)", refresh=False)
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _install_stop_handlers(stop: dict) -> dict:
    """Make Ctrl-C and SIGTERM ask the loop to stop after the current Courant
    substep (so no half substep is ever checkpointed); returns the previous handlers."""
    def ask(signum, frame):
        stop["signal"] = signum

    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[sig] = signal.signal(sig, ask)
        except ValueError:  # not the main thread: no signal handling
            pass
    return previous


def _write_bytes(sim: Simulation, ckpt: str, frame: bool, checkpoint: bool) -> float:
    """Bytes this step's writes may need: the frame uncompressed, the checkpoint
    as large as the last one (or twice the frame), a step's rows."""
    n = 0 if sim.state is None else sim.state.size
    frame_bytes = n * FRAME_BYTES_PER_PARTICLE
    need = 64 * 1024 + (frame_bytes if frame else 0)
    if checkpoint:
        need += os.path.getsize(ckpt) if os.path.exists(ckpt) else 2 * frame_bytes
    return need


def _write_failed(out: str, err: OSError, sim: Simulation, saved: float | None) -> RunError:
    kept = "no checkpoint yet" if saved is None else f"the checkpoint at t = {saved:.6g} s"
    hint = " (free some space)" if err.errno == errno.ENOSPC else ""
    return RunError(f"writing {out} failed at t = {sim.time:.6g} s: {err.strerror or err}"
                    f"{hint}; what was written before is readable and {kept} is intact: "
                    f"cosim run --resume {out}")


def run(scene: Scene | None, out: str | None = None, progress: bool = True,
        backend: str | None = None, callback=None, resume: bool = False,
        overwrite: bool = False) -> RunSummary:
    """Run a scene to its ``scene.end_time``, writing ``out`` (HDF5) if given.

    The last step is shortened so that the run ends exactly at the end time.
    A checkpoint (``out`` + ``.ckpt``) is written every ``output.checkpoint_every``
    s and when the run ends or is stopped. An existing run file is refused
    unless ``overwrite``. ``resume=True`` continues ``out`` from its checkpoint;
    ``scene`` may then be None (the run's own) or the run's scene with a later
    ``scene.end_time`` or other ``output.*`` (extending a finished run).
    ``callback(simulation, report)`` is called after every step. Ctrl-C and
    SIGTERM stop after the current Courant substep, checkpoint, and leave the
    files valid.

    Raises:
        estimate.InsufficientMemory: the scene needs more memory than is available.
        RunError: the files forbid the run (existing output, another run's
            checkpoint, a file in use, a path that cannot be written).
        fluid.SimulationError: the simulation failed; the checkpoint keeps the
            last periodic state, the run file everything written before.
    """
    path = out or (scene.output.path if scene is not None else None) or None
    if resume and path is None:
        raise RunError("resume needs the run file (out)")
    if path is None:
        return _loop(scene, None, backend, progress, callback, None, None)
    check_output_path(path)
    with run_lock(path):
        if resume:
            snapshot, scene, identity = _resume_point(path, scene, backend)
        else:
            if not overwrite:
                _refuse_overwrite(path)
            with contextlib.suppress(FileNotFoundError):
                os.remove(checkpoint_path(path))
            snapshot = None
            identity = {"run_id": uuid.uuid4().hex, "scene_hash": scene_hash(scene)}
        return _loop(scene, path, backend, progress, callback, snapshot, identity)


def run_or_resume(path: str, make_scene: Callable[[], Scene],
                  until: float | None = None) -> RunSummary | None:
    """Make the run file ``path`` cover ``until`` (s; None: its end): for
    studies that gather many runs over several sittings.

    Returns None where the file already does (finished, or holding the steps
    up to ``until``), else the summary of this call's part: the run resumed
    from its checkpoint when there is one, else run from ``make_scene()`` (to
    its own end time, without progress output).

    Raises:
        RunStopped: the run was stopped before its end; calling again resumes it.
        RunError: as :func:`run`; an unfinished file without a checkpoint is
            refused, not overwritten.
    """
    if os.path.exists(path):
        with contextlib.closing(open_run(path)) as done:
            if done.reaches(math.inf if until is None else until):
                return None
    resume = os.path.exists(checkpoint_path(path))
    summary = run(None if resume else make_scene(), out=path, progress=False, resume=resume)
    if summary.interrupted:
        raise RunStopped(f"{path}: stopped at t = {summary.time:.3f} s; run it again to resume")
    return summary


def _loop(scene, path, backend, progress, callback, snapshot, identity) -> RunSummary:
    estimate.check_memory(scene)
    sim = Simulation(scene, backend=backend)
    if snapshot is not None:
        sim.restore(snapshot)
    scene = sim.scene
    end, dt, eps = scene.info.end_time, scene.numerics.dt, _eps(scene)
    resumed = snapshot is not None
    saved = snapshot["time"] if resumed else None
    ckpt = checkpoint_path(path) if path else None
    try:
        writer = (RunWriter(path, scene, [b.name for b in sim.blocks], identity,
                            resume_at=sim.time if resumed else None) if path else None)
        if resumed and snapshot["scene_hash"] != identity["scene_hash"]:
            write_checkpoint(ckpt, sim, identity, writer)  # an extension survives a kill from here
    except OSError as err:
        raise _write_failed(path, err, sim, saved) from None
    next_frame = _next_time(sim.time, scene.output.every, eps)
    next_checkpoint = _next_time(sim.time, scene.output.checkpoint_every, eps)
    started = clock.perf_counter()
    bar = _Progress(sim, end, progress)
    interrupted = complete = False
    stop = {"signal": None}
    previous = _install_stop_handlers(stop)
    work = 0.0
    try:
        if writer and sim.state is not None and not resumed:
            writer.frame(0.0, sim.fluid_state(), sim.block_corners(), sim.last_force)
        while end - sim.time > eps:
            remaining = end - sim.time
            report = sim.step(dt if remaining > dt - eps else remaining,
                              stop=lambda: stop["signal"] is not None)
            work += report.particles * report.substeps
            if callback is not None:
                callback(sim, report)
            if writer:
                frame_due = sim.time >= next_frame - eps and sim.state is not None
                checkpoint_due = sim.time >= next_checkpoint - eps
                writer.reserve(_write_bytes(sim, ckpt, frame_due, checkpoint_due))
                writer.step(sim.time, report.blocks, report.contacts, report.utilisation)
                if frame_due:
                    writer.frame(sim.time, sim.fluid_state(), sim.block_corners(),
                                 sim.last_force)
                    next_frame = _next_time(sim.time, scene.output.every, eps)
                if checkpoint_due:
                    write_checkpoint(ckpt, sim, identity, writer)
                    saved = sim.time
                    next_checkpoint = _next_time(sim.time, scene.output.checkpoint_every, eps)
            bar.update(sim, report)
            if stop["signal"] is not None:
                interrupted = True
                break
        complete = not interrupted
        if writer and saved != sim.time:
            write_checkpoint(ckpt, sim, identity, writer)
            saved = sim.time
    except OSError as err:
        raise _write_failed(path, err, sim, saved) from None
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        bar.close()
        if writer:
            with contextlib.suppress(OSError):
                writer.close(complete)
    wall = clock.perf_counter() - started
    if complete and sim.state is not None:
        estimate.record_rate(scene.dimension, wall, work, scene.settings.device)
    return RunSummary(path, sim.time, sim.steps, 0 if sim.state is None else sim.state.size,
                      wall, sim.coupling_seconds, interrupted,
                      sim.particles_inside_blocks(), sim)
