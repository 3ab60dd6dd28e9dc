"""The run loop: time, output schedule, checkpoints, progress, Ctrl-C and SIGTERM."""

from __future__ import annotations

import os
import pickle
import signal
import sys
import time as clock
from dataclasses import dataclass

from .output import RunWriter
from .scene import Scene
from .simulation import Simulation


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
    """The checkpoint file of a run file: same name, ``.ckpt``."""
    return os.path.splitext(out)[0] + ".ckpt"


def write_checkpoint(path: str, sim: Simulation) -> None:
    """Pickle the simulation's checkpoint, atomically (a kill leaves the old one)."""
    tmp = path + ".tmp"
    with open(tmp, "wb") as fh:
        pickle.dump(sim.checkpoint(), fh, protocol=pickle.HIGHEST_PROTOCOL)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def read_checkpoint(path: str) -> dict:
    """A checkpoint written by :func:`write_checkpoint` (only open your own files)."""
    if not os.path.exists(path):
        raise ValueError(f"no checkpoint {path}: nothing to resume")
    try:
        with open(path, "rb") as fh:
            return pickle.load(fh)
    except (pickle.UnpicklingError, EOFError) as err:
        raise ValueError(f"{path}: not a readable checkpoint ({err})") from None


def _progress(sim: Simulation, end: float, started: float, start_steps: int,
              particles: int) -> None:
    elapsed = clock.perf_counter() - started
    rate = (sim.steps - start_steps) / elapsed if elapsed > 0 else 0.0
    remaining = (end - sim.time) / sim.scene.numerics.dt / rate if rate > 0 else float("nan")
    sys.stderr.write(f"\r  t = {sim.time:7.3f} / {end:.3f} s  {rate:6.2f} steps/s  "
                     f"{particles:8d} particles  ETA {remaining:7.0f} s ")
    sys.stderr.flush()


def _install_stop_handlers(stop: dict) -> dict:
    """Make Ctrl-C and SIGTERM ask the loop to stop after the current step (so no
    half step is ever checkpointed); returns the previous handlers."""
    def ask(signum, frame):
        stop["signal"] = signum

    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[sig] = signal.signal(sig, ask)
        except ValueError:  # not the main thread: no signal handling
            pass
    return previous


def run(scene: Scene | None, out: str | None = None, progress: bool = True,
        backend: str | None = None, end_time: float | None = None, callback=None,
        resume: bool = False) -> RunSummary:
    """Run a scene to its end time (or ``end_time``), writing ``out`` (HDF5) if given.

    A checkpoint (``out`` with ``.ckpt``) is written every
    ``output.checkpoint_every`` s and when the run ends or is stopped; ``resume=True``
    continues ``out`` from it (``scene`` may be None, or must be the run's own).
    ``callback(simulation, report)`` is called after every step. Ctrl-C and
    SIGTERM stop at the end of the current step, checkpoint, and leave the files
    valid.
    """
    path = out or (scene.output.path if scene is not None else None) or None
    snapshot = None
    if resume:
        if path is None:
            raise ValueError("resume needs the run file (out)")
        snapshot = read_checkpoint(checkpoint_path(path))
        if scene is not None and scene != snapshot["scene"]:
            raise ValueError(f"{path} was made by another scene: not resumed")
        scene = snapshot["scene"]
    sim = Simulation(scene, backend=backend)
    if snapshot is not None:
        sim.restore(snapshot)
    end = scene.scene.end_time if end_time is None else end_time
    dt = scene.numerics.dt
    writer = (RunWriter(path, sim.scene, [b.name for b in sim.blocks],
                        resume_at=sim.time if resume else None) if path else None)
    every = max(1, round(scene.output.every / dt))
    checkpoint_every = max(1, round(scene.output.checkpoint_every / dt))
    started = last_report = clock.perf_counter()
    start_steps = sim.steps
    interrupted = complete = False
    stop = {"signal": None}
    previous = _install_stop_handlers(stop)
    try:
        if writer and sim.state is not None and not resume:
            writer.frame(0.0, sim.state)
        while sim.time < end - 1e-9:
            report = sim.step()
            if callback is not None:
                callback(sim, report)
            if writer:
                writer.step(sim.time, report.blocks,
                            sim.rigid.contacts() if sim.rigid is not None else [])
                if sim.steps % every == 0 and sim.state is not None:
                    writer.frame(sim.time, sim.state)
                if sim.steps % checkpoint_every == 0:
                    write_checkpoint(checkpoint_path(path), sim)
            if progress and clock.perf_counter() - last_report > 1.0:
                _progress(sim, end, started, start_steps, report.particles)
                last_report = clock.perf_counter()
            if stop["signal"] is not None:
                interrupted = True
                break
        complete = not interrupted
    finally:
        if writer:
            write_checkpoint(checkpoint_path(path), sim)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if writer:
            writer.close(complete)
        if progress:
            sys.stderr.write("\n")
    return RunSummary(path, sim.time, sim.steps, 0 if sim.state is None else sim.state.size,
                      clock.perf_counter() - started, sim.coupling_seconds, interrupted,
                      sim.particles_inside_blocks(), sim)
