"""Cost of one rigid step: the Case 4 stack (six blocks two high on the floor).

Prints the median time per ``step()`` (contact gathering and the kinetic
friction included) over repeated runs, at rest and while the upper blocks are
pushed sliding, for each backend with contact, and its ratio to PyBullet's
measured in the same run.

    python benchmarks/rigid_step.py [--steps 2000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import rigid
from rigid import BoxSpec

BLOCK = dict(size=(0.5, 1.5, 0.5), density=2300.0, static_friction=0.4, dynamic_friction=0.3)
MASS = 0.5 * 1.5 * 0.5 * 2300.0


def case4(name: str, substeps: int):
    backend = rigid.make_backend(name, dt=0.005, substeps=substeps)
    backend.add_box(BoxSpec(size=(41, 5, 0.2), center=(20.5, 2.5, -0.1), fixed=True,
                            name="floor"))
    bodies = []
    for level in (0, 1):
        for y0, y1 in [(0.1, 1.6), (1.8, 3.3), (3.4, 4.9)]:
            bodies.append(backend.add_box(BoxSpec(
                center=(10.25, 0.5 * (y0 + y1), 0.25 + 0.5 * level), **BLOCK)))
    return backend, bodies


def time_steps(name: str, steps: int, substeps: int, sliding: bool) -> float:
    """Seconds per step over ``steps`` steps."""
    backend, bodies = case4(name, substeps)
    push = 0.45 * MASS * 9.81 if sliding else 0.0
    start = time.perf_counter()
    for _ in range(steps):
        for body in bodies:
            backend.apply_wrench(body, (push if body in bodies[3:] else 0.0, 0, 0), (0, 0, 0))
        backend.step()
        backend.contacts()
    return (time.perf_counter() - start) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"{'backend':10} {'substeps':>8} {'state':>8} {'median ms/step':>15} {'min':>7} "
          f"{'/ pybullet':>10}")
    first = {}
    for name in rigid.backends():
        if rigid.unavailable(name):
            print(f"{name:10} skipped: {rigid.unavailable(name)}")
            continue
        if "contact" not in rigid.make_backend(name).features:
            continue
        for substeps in (1, 2, 4):
            for sliding in (False, True):
                runs = [time_steps(name, args.steps, substeps, sliding)
                        for _ in range(args.repeats)]
                median = statistics.median(runs)
                base = first.setdefault((substeps, sliding), median)
                print(f"{name:10} {substeps:8d} {'sliding' if sliding else 'rest':>8} "
                      f"{1e3 * median:15.3f} {1e3 * min(runs):7.3f} {median / base:10.2f}")


if __name__ == "__main__":
    main()
