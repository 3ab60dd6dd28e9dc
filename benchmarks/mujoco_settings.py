"""The MuJoCo backend's contact settings, measured (docs/results/engines.md).

MuJoCo's contacts are soft: a resting box sinks until the constraint's spring
carries it, static friction creeps, and a stiffer or harder contact costs
solver work. For the backend's defaults and for each setting changed alone,
this prints, for a 0.5 × 1.5 × 0.5 m concrete block (μs 0.4, μd 0.3, dt 5 ms):

- sink: how far the block resting on the floor sits below its true height (mm);
- creep: how far it moves in 2 s under 0.99 μs W along the floor (mm);
- slide: the error of its acceleration under 1.01 μs W (%, against (F − μd N)/m);
- hop: the highest it rises while sliding (mm);
- drift: the largest move of the Case 4 stack (six blocks, two high) resting
  10 s (mm), and the error of the floor's load against the six weights (%);
- cost: median ms per step of that stack.

    python benchmarks/mujoco_settings.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np

import rigid
from rigid import BoxSpec

G = 9.81
BLOCK = dict(size=(0.5, 1.5, 0.5), density=2300.0, static_friction=0.4, dynamic_friction=0.3)
WEIGHT = 0.5 * 1.5 * 0.5 * 2300.0 * G
VARIANTS = [("defaults", {}), ("impedance 0.99", dict(impedance=0.99)),
            ("impedance 0.9", dict(impedance=0.9)),
            ("time constant 4 dt", dict(time_constant=0.02)),
            ("impratio 1", dict(impratio=1.0)), ("no-slip iterations 0", dict(noslip_iterations=0)),
            ("pyramidal cone", dict(cone="pyramidal")),
            ("solver iterations 20", dict(solver_iterations=20)),
            ("tolerance 1e-6", dict(tolerance=1e-6))]


def _floor(backend) -> None:
    backend.add_box(BoxSpec(size=(41, 5, 0.2), center=(20.5, 2.5, -0.1), fixed=True,
                            name="floor"))


def block_on_floor(settings: dict):
    backend = rigid.make_backend("mujoco", dt=0.005, **settings)
    _floor(backend)
    body = backend.add_box(BoxSpec(center=(10.25, 2.45, 0.25), name="b0", **BLOCK))
    for _ in range(20):
        backend.step()
    return backend, body


def pushed(settings: dict, share: float, steps: int = 400):
    """(start position, positions (steps, 3), x velocities (steps,)) of the
    block pushed along x with ``share`` × μs W."""
    backend, body = block_on_floor(settings)
    start = backend.pose(body)[0]
    positions, speeds = [], []
    for _ in range(steps):
        backend.apply_wrench(body, (share * 0.4 * WEIGHT, 0, 0), (0, 0, 0))
        backend.step()
        positions.append(backend.pose(body)[0])
        speeds.append(backend.velocity(body)[0][0])
    return start, np.array(positions), np.array(speeds)


def case4(settings: dict):
    backend = rigid.make_backend("mujoco", dt=0.005, **settings)
    _floor(backend)
    for level in (0, 1):
        for y0, y1 in [(0.1, 1.6), (1.8, 3.3), (3.4, 4.9)]:
            backend.add_box(BoxSpec(center=(10.25, 0.5 * (y0 + y1), 0.25 + 0.5 * level),
                                    **BLOCK))
    return backend


def measure(settings: dict) -> dict:
    backend, body = block_on_floor(settings)
    sink = 0.25 - backend.pose(body)[0][2]
    start, positions, _ = pushed(settings, 0.99)
    creep = abs(positions[-1][0] - start[0])
    start, positions, speeds = pushed(settings, 1.01)
    accel = (speeds[-1] - speeds[99]) / (300 * 0.005)
    slide = accel / ((1.01 * 0.4 - 0.3) * G) - 1.0
    hop = positions[:, 2].max() - start[2]
    stack = case4(settings)
    rest = [stack.pose(k)[0] for k in range(1, 7)]
    seconds = []
    for _ in range(2000):
        began = time.perf_counter()
        stack.step()
        seconds.append(time.perf_counter() - began)
    drift = max(np.linalg.norm(stack.pose(k)[0] - p) for k, p in zip(range(1, 7), rest))
    load = rigid.contact_stack(stack.contacts()).load_on("floor") / (6 * WEIGHT) - 1.0
    return dict(sink=sink, creep=creep, slide=slide, hop=hop, drift=drift, load=load,
                cost=statistics.median(seconds))


def main() -> None:
    print(f"{'setting':22} {'sink mm':>9} {'creep mm':>9} {'slide %':>8} {'hop mm':>8} "
          f"{'drift mm':>9} {'load %':>7} {'ms/step':>8}")
    for label, settings in VARIANTS:
        m = measure(settings)
        print(f"{label:22} {1e3 * m['sink']:9.2g} {1e3 * m['creep']:9.2g} "
              f"{100 * m['slide']:8.2g} {1e3 * m['hop']:8.2g} {1e3 * m['drift']:9.2g} "
              f"{100 * m['load']:7.2g} {1e3 * m['cost']:8.3f}")


if __name__ == "__main__":
    main()
