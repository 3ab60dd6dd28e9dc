"""What a scene will cost before it runs: particles, memory and wall time.

Particle counts are exact at the start (the builders' own lattice counts, no
particle made) and add the inflow's supply to the end time. Memory is a
measured bytes-per-particle model (docs/results/reliability.md); a scene that needs
more than the machine has available is refused before anything is allocated;
on a GPU, the device memory likewise (a bytes-per-particle model counted
array by array, docs/results/performance.md).
Wall time is the work (particles × Courant substeps, summed over the steps)
times a rate: the rate of earlier runs on this machine where any were
recorded, else the package's reference rate measured on 2 cores.
"""

from __future__ import annotations

import dataclasses
import functools
import glob
import json
import math
import os
import statistics
from dataclasses import dataclass

import fluid

from .build import make_inflow, particle_counts
from .schema import Scene

#: resident memory (bytes) of a run before its particles: Python, NumPy, Numba,
#: PyBullet and the loaded kernels (measured: docs/results/reliability.md)
BASE_MEMORY = 300 * 2 ** 20
#: peak resident bytes per particle, by dimension: about twice the measured
#: growth (docs/results/reliability.md), which deeper water and a denser PPE raise later
BYTES_PER_PARTICLE = {2: 1500, 3: 1200}
#: peak device bytes per particle of the GPU step, by wall model and dimension:
#: the peak of a step counted array by array, extrapolated to every particle a
#: PPE row (particle walls: 2D ≈ 1,290, 3D ≈ 1,570; surface walls, whose
#: particles are all fluid and carry the walls' sums, measured at 2D 1,501
#: and 3D 1,431), and about 15 % over it (docs/results/performance.md)
DEVICE_BYTES_PER_PARTICLE = {("particles", 2): 1500, ("particles", 3): 1800,
                             ("surfaces", 2): 1750, ("surfaces", 3): 2000}
#: seconds per particle-substep on 2 cores when no run was recorded here, by
#: dimension (3D: Case 4 at the paper preset; 2D: the 2D tank; docs/results/reliability.md)
REFERENCE_RATE = {2: 2.4e-6, 3: 2.9e-6}
#: runs with less work than this (particle-substeps) are dominated by start-up
#: and are not recorded
MIN_RECORDED_WORK = 1e7
#: recorded runs kept per dimension
KEPT_RATES = 20


class InsufficientMemory(ValueError):
    """A scene that needs more memory than the machine has available."""


@dataclass(frozen=True)
class Estimate:
    """The cost of a scene, before it runs.

    Attributes:
        particles: (start, end) all particles.
        fluid: (start, end) FLUID particles (the end adds the inflow's supply).
        memory: peak resident memory (bytes) at the end's particle count.
        available: memory the machine has available now (bytes).
        steps: coupled steps of ``numerics.dt``.
        substeps: Courant substeps per step expected from the scene's speeds.
        wall: expected wall time (s) on this machine; None on a device no
            run was recorded on.
        rate: seconds per particle-substep used for ``wall`` (None with it).
        rate_source: where the rate comes from, in words.
        device: the line naming the device the fluid runs on.
        device_memory: peak device memory (bytes) at the end's particle
            count on a GPU; None on the CPU.
        device_free: the GPU's free memory now (bytes; infinite under the
            CUDA simulator, which has none of its own); None on the CPU.
    """

    particles: tuple[int, int]
    fluid: tuple[int, int]
    memory: float
    available: float
    steps: int
    substeps: int
    wall: float | None
    rate: float | None
    rate_source: str
    device: str
    device_memory: float | None = None
    device_free: float | None = None

    def lines(self) -> list[str]:
        """The estimate as the lines ``cosim plan`` prints."""
        (n0, n1), (f0, f1) = self.particles, self.fluid
        steps = f"{self.steps:,} steps × ≈ {self.substeps} Courant substep(s): wall time "
        if self.wall is None:
            steps += f"not estimated ({self.rate_source})"
        else:
            steps += (f"≈ {_duration(self.wall)} ({self.rate * 1e6:.2f} µs per "
                      f"particle-substep, {self.rate_source})")
        lines = [self.device,
                 f"particles ≈ {n0:,} at the start → {n1:,} at the end "
                 f"(fluid {f0:,} → {f1:,})",
                 f"memory ≈ {_gib(self.memory)} at the end, of {_gib(self.available)} "
                 "available"]
        if self.device_memory is not None:
            free = (f"{_gib(self.device_free)} free" if math.isfinite(self.device_free)
                    else "the simulator has no memory of its own")
            lines.append(f"device memory ≈ {_gib(self.device_memory)} at the end ({free})")
        return lines + [steps]


def _gib(n: float) -> str:
    return f"{n / 2 ** 30:.2f} GiB"


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def available_memory() -> float:
    """Memory (bytes) available to a new allocation now: MemAvailable on Linux,
    else the physical memory."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def counts(scene: Scene, spacing: float | None = None) -> tuple[tuple[int, int], tuple[int, int]]:
    """((start, end) all particles, (start, end) FLUID particles) of a scene, at
    its own spacing or at ``spacing`` (m). A dry scene has none."""
    if not scene.water and scene.inflow is None:
        return (0, 0), (0, 0)
    if spacing is not None:
        scene = dataclasses.replace(scene, numerics=dataclasses.replace(
            scene.numerics, fluid={**scene.numerics.fluid, "spacing": spacing}))
    total, water = particle_counts(scene)
    inflow = make_inflow(scene)
    supply = 0
    if inflow is not None:
        lattice = scene.settings.lattice
        slabs = scene.info.end_time * inflow.velocity / lattice.spacing
        supply = int(round(slabs * inflow.slab_count(lattice)))
    return (total, total + supply), (water, water + supply)


def memory_needed(dimension: int, particles: int) -> float:
    """Peak resident memory (bytes) of a run with ``particles`` particles."""
    return BASE_MEMORY + BYTES_PER_PARTICLE[dimension] * particles if particles else BASE_MEMORY


def device_memory_needed(dimension: int, particles: int, walls: str = "particles") -> float:
    """Peak device memory (bytes) of the GPU step with ``particles`` particles
    and the wall model ``walls`` (``numerics.walls``)."""
    return float(DEVICE_BYTES_PER_PARTICLE[walls, dimension] * particles)


def expected_substeps(scene: Scene) -> int:
    """Courant substeps per step: the fastest water or inflow speed plus the
    shallow-water wave speed √(g h) of the deepest water, against the cap."""
    g = math.sqrt(sum(v * v for v in scene.fluid.gravity))
    speeds = [math.sqrt(sum(v * v for v in w.velocity)) for w in scene.water]
    depths = [w.max[2] - w.min[2] for w in scene.water]
    if scene.inflow is not None:
        speeds.append(scene.inflow.velocity)
        depths.append(scene.inflow.depth)
    if not depths:
        return 1
    settings = scene.settings
    speed = max(speeds) + math.sqrt(g * max(depths))
    return max(1, math.ceil(speed * scene.numerics.dt / (settings.courant * settings.spacing)))


def rates_path() -> str:
    """Where measured rates are kept: $COSIM_CACHE_DIR, else ~/.cache/cosim."""
    root = os.environ.get("COSIM_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "cosim")
    return os.path.join(root, "rates.json")


def _read_rates() -> dict:
    try:
        with open(rates_path()) as fh:
            data = json.load(fh)
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def _rate_key(dimension: int, device: str) -> str:
    """The rates file's key: the dimension on the CPU, ``cuda-<dimension>`` on a GPU."""
    return str(dimension) if device == "cpu" else f"{device}-{dimension}"


def record_rate(dimension: int, wall: float, work: float, device: str = "cpu") -> None:
    """Keep the rate of a finished run (wall s over particle-substeps) on
    ``device`` for the plan's wall-time estimate. Best effort: a cache that
    cannot be written is skipped."""
    if work < MIN_RECORDED_WORK or wall <= 0:
        return
    data = _read_rates()
    key = _rate_key(dimension, device)
    kept = data.get(key, [])[-(KEPT_RATES - 1):] + [wall / work]
    data[key] = kept
    path = rates_path()
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tmp = f"{path}.{os.getpid()}.tmp"
        with open(tmp, "w") as fh:
            json.dump(data, fh)
        os.replace(tmp, path)
    except OSError:
        pass


def machine_rate(dimension: int, device: str = "cpu") -> tuple[float | None, str]:
    """(seconds per particle-substep, where it comes from); on a GPU no
    recorded run gives no rate (None): the GPU path has no measured rate yet
    (docs/explanation/gpu.md)."""
    kept = _read_rates().get(_rate_key(dimension, device), [])
    kept = [r for r in kept if isinstance(r, (int, float)) and r > 0]
    if kept:
        return statistics.median(kept), f"median of {len(kept)} earlier run(s) on this machine"
    if device != "cpu":
        return None, f"no {device} run recorded on this machine yet"
    return REFERENCE_RATE[dimension], "the package's reference rate on 2 cores; no run " \
                                      "recorded here yet"


def gpu_memory() -> tuple[str, float, float]:
    """(name, free bytes, total bytes) of the current CUDA GPU; both infinite
    under the CUDA simulator."""
    from numba import cuda
    gpu = cuda.get_current_device()
    name = getattr(gpu, "name", "the CUDA simulator")
    name = name.decode() if isinstance(name, bytes) else str(name)
    free, total = cuda.current_context().get_memory_info()
    return name, float(free), float(total)


def device_line(device: str) -> str:
    """What the fluid runs on, in one line: the CPU's cores, or the GPU's name
    and free memory."""
    if device == "cpu":
        return f"device: cpu ({os.cpu_count()} cores)"
    name, free, total = gpu_memory()
    memory = (f", {_gib(free)} free of {_gib(total)}" if math.isfinite(total)
              else " (no memory of its own)")
    return f"device: cuda — {name}{memory}"


def estimate(scene: Scene) -> Estimate:
    """The particles, memory and wall time a scene will need."""
    particles, fluid_counts = counts(scene)
    steps = math.ceil(scene.info.end_time / scene.numerics.dt - 1e-9)
    substeps = expected_substeps(scene)
    device = scene.settings.device
    rate, source = machine_rate(scene.dimension, device)
    work = steps * substeps * 0.5 * (particles[0] + particles[1])
    on_gpu = {}
    if device != "cpu":
        on_gpu = {"device_memory": device_memory_needed(scene.dimension, particles[1],
                                                        scene.settings.walls),
                  "device_free": gpu_memory()[1]}
    return Estimate(particles, fluid_counts, memory_needed(scene.dimension, particles[1]),
                    available_memory(), steps, substeps, None if rate is None else work * rate,
                    rate, source, device_line(device), **on_gpu)


def fitting_spacing(scene: Scene, memory: float, needed=memory_needed) -> float | None:
    """The finest spacing (m, to 3 significant figures) at which the scene's end
    count needs at most ``memory`` bytes by ``needed(dimension, particles)``;
    None if even 100 × coarser does not."""
    spacing = scene.settings.spacing

    def fits(l0):
        return needed(scene.dimension, counts(scene, l0)[0][1]) <= memory

    lo, hi = spacing, 100.0 * spacing
    if not fits(hi):
        return None
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if fits(mid) else (mid, hi)
    digits = 10 ** (math.floor(math.log10(hi)) - 2)
    return math.ceil(hi / digits) * digits


def check_memory(scene: Scene) -> Estimate:
    """The estimate, or InsufficientMemory when the scene needs more memory than is
    available (on a GPU also: more device memory than is free), with the
    numbers and the spacing that would fit."""
    e = estimate(scene)
    if e.memory > e.available:
        raise _too_big(scene, e.particles[1], e.memory, e.available, memory_needed,
                       "of memory", "available")
    if e.device_memory is not None and e.device_memory > e.device_free:
        raise _too_big(scene, e.particles[1], e.device_memory, e.device_free,
                       functools.partial(device_memory_needed, walls=scene.settings.walls),
                       "of device memory", "free on the GPU")
    return e


def _too_big(scene: Scene, particles: int, needed: float, available: float, model,
             what: str, where: str) -> InsufficientMemory:
    """The refusal of a scene of ``particles`` at the end needing ``needed``
    bytes by ``model`` where ``available`` are, with the spacing that would fit."""
    fit = fitting_spacing(scene, 0.8 * available, model)
    advice = (f"numerics.spacing = {fit:.3g} m would fit" if fit is not None
              else "no spacing makes it fit")
    return InsufficientMemory(
        f"numerics.spacing: {scene.settings.spacing} m needs ≈ {particles:,} "
        f"particles and {_gib(needed)} {what}, {_gib(available)} {where}; {advice}")


def kernels_cached() -> bool:
    """Whether Numba's cache holds compiled fluid kernels for this Python (a cold
    cache means the first step compiles them, about a minute)."""
    import sys
    tag = f"py{sys.version_info.major}{sys.version_info.minor}"
    here = os.path.join(os.path.dirname(fluid.__file__), "__pycache__", f"*{tag}*.nbi")
    roots = [here]
    cache_dir = os.environ.get("NUMBA_CACHE_DIR")
    if cache_dir:
        roots.append(os.path.join(cache_dir, "**", f"*{tag}*.nbi"))
    return any(glob.glob(r, recursive=True) for r in roots)
