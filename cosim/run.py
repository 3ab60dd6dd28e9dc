"""The run loop: time, output schedule, progress, health checks, Ctrl-C."""

from __future__ import annotations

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


def _progress(sim: Simulation, end: float, started: float, particles: int) -> None:
    elapsed = clock.perf_counter() - started
    rate = sim.steps / elapsed if elapsed > 0 else 0.0
    remaining = (end - sim.time) / sim.scene.numerics.dt / rate if rate > 0 else float("nan")
    sys.stderr.write(f"\r  t = {sim.time:7.3f} / {end:.3f} s  {rate:6.2f} steps/s  "
                     f"{particles:8d} particles  ETA {remaining:7.0f} s ")
    sys.stderr.flush()


def run(scene: Scene, out: str | None = None, progress: bool = True,
        backend: str | None = None, end_time: float | None = None,
        callback=None) -> RunSummary:
    """Run a scene to its end time (or ``end_time``), writing ``out`` (HDF5) if given.

    ``callback(simulation, report)`` is called after every step. Ctrl-C stops at
    the end of the current step and leaves the file valid.
    """
    sim = Simulation(scene, backend=backend)
    end = scene.scene.end_time if end_time is None else end_time
    dt = scene.numerics.dt
    path = out or scene.output.path or None
    writer = RunWriter(path, sim.scene, [b.name for b in sim.blocks]) if path else None
    every = max(1, round(scene.output.every / dt))
    started = last_report = clock.perf_counter()
    interrupted = False
    complete = False
    try:
        if writer and sim.state is not None:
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
            if progress and clock.perf_counter() - last_report > 1.0:
                _progress(sim, end, started, report.particles)
                last_report = clock.perf_counter()
        complete = True
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if writer:
            writer.close(complete)
        if progress:
            sys.stderr.write("\n")
    return RunSummary(path, sim.time, sim.steps, 0 if sim.state is None else sim.state.size,
                      clock.perf_counter() - started, sim.coupling_seconds, interrupted,
                      sim.particles_inside_blocks(), sim)
