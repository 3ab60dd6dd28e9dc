"""2D dam break (Martin & Moyce 1952; Koshizuka & Oka 1996), the MPS validation.

A water column a wide and 2a high collapses in a tank 5a long. The surge front
Z = x/a against T = t·√(2g/a) and the residual column height H = h/(2a)
against τ = t·√(g/a) are compared with the experiment and with Koshizuka &
Oka's MPS result (SPEC §5).

    python examples/dam_break.py [--quick] [--resolution N] [--source mixed|standard]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import fluid
from fluid import Kind

G = 9.81
#: Martin & Moyce 1952: surge front Z = x/a at T = t√(2g/a)
MM_FRONT = np.array([[0.41, 1.11], [0.84, 1.22], [1.19, 1.44], [1.43, 1.67], [1.63, 1.89],
                     [1.83, 2.11], [1.98, 2.33], [2.20, 2.56], [2.32, 2.78], [2.51, 3.00],
                     [2.65, 3.22], [2.83, 3.44], [2.98, 3.67], [3.11, 3.89], [3.33, 4.11]])
#: Martin & Moyce 1952: residual column height H = h/(2a) at τ = t√(g/a)
MM_HEIGHT = np.array([[0.56, 0.94], [0.77, 0.89], [0.93, 0.83], [1.08, 0.78], [1.28, 0.72],
                      [1.46, 0.67], [1.66, 0.61], [1.84, 0.56], [2.00, 0.50], [2.21, 0.44],
                      [2.45, 0.39], [2.70, 0.33], [3.06, 0.28], [3.44, 0.22], [4.20, 0.17],
                      [5.25, 0.11], [7.40, 0.06]])
#: Koshizuka & Oka 1996 (MPS): x/L at t√(2g/L)
KO_FRONT = np.array([[0.381, 1.111], [0.769, 1.252], [1.153, 1.505], [1.537, 1.892],
                     [1.935, 2.241], [2.323, 2.615], [2.719, 3.003], [3.096, 3.624]])


def setup(resolution: int = 40, width: float = 0.25, **settings):
    """The dam-break scene: (state, solver).

    Args:
        resolution: particles across the column width a.
        width: the column width a (m).
        settings: overrides of :class:`fluid.Settings`.
    """
    spacing = width / resolution
    s = fluid.Settings(spacing=spacing, dimension=2, **settings)
    walls, domain = fluid.tank((0, 0, 0), (5 * width, 0, 0), 2.5 * width, spacing, 2,
                               s.wall_layers, s.max_radius)
    water = fluid.fill_box((0, 0, 0), (width, 0, 2 * width), spacing, 2)
    return fluid.concatenate([water, walls]), fluid.Solver(s, domain)


def measure(state, solver, width):
    """(front x, column height) of the current state, in metres.

    The front is the furthest FLUID particle with at least half the full number
    density in reach (spray ahead of the surge does not count); the column height
    is the highest FLUID particle within one spacing of the back wall.
    """
    f = state.kind == Kind.FLUID
    connected = f & (state.number_density >= 0.5 * solver.n0)
    front = state.position[connected, 0].max()
    back = f & (state.position[:, 0] < solver.settings.spacing)
    height = state.position[back, 2].max() if back.any() else 0.0
    return front, height


def run(resolution: int = 40, width: float = 0.25, end_T: float = 3.4, **settings):
    """Run the dam break; return its histories and errors against the references.

    Returns:
        dict with ``T``, ``Z`` (front), ``tau``, ``H`` (column), the relative
        errors against Koshizuka & Oka (``ko_error``) and Martin & Moyce
        (``mm_error``, T ≥ 1) of the front and of the height (``height_error``),
        ``particles``, ``steps`` and ``seconds`` of wall time.
    """
    state, solver = setup(resolution, width, **settings)
    scale_T = np.sqrt(2 * G / width)
    end_time = max(end_T / scale_T, 7.4 / np.sqrt(G / width) * 0.62)
    dt = 0.2 * solver.settings.spacing / np.sqrt(2 * G * 2 * width)
    times, fronts, heights = [0.0], [width], [2 * width]
    steps = 0
    clock = time.perf_counter()
    while state.time < end_time - 1e-12:
        steps += solver.advance(state, dt).substeps
        front, height = measure(state, solver, width)
        times.append(state.time)
        fronts.append(front)
        heights.append(height)
    seconds = time.perf_counter() - clock
    t = np.array(times)
    T, Z = t * scale_T, np.array(fronts) / width
    tau, H = t * np.sqrt(G / width), np.array(heights) / (2 * width)
    ko = KO_FRONT[KO_FRONT[:, 0] <= T[-1]]
    mm = MM_FRONT[(MM_FRONT[:, 0] >= 1.0) & (MM_FRONT[:, 0] <= T[-1])]
    mh = MM_HEIGHT[MM_HEIGHT[:, 0] <= tau[-1]]
    return {
        "T": T, "Z": Z, "tau": tau, "H": H,
        "ko_error": np.abs(np.interp(ko[:, 0], T, Z) / ko[:, 1] - 1),
        "mm_error": np.abs(np.interp(mm[:, 0], T, Z) / mm[:, 1] - 1),
        "height_error": np.abs(np.interp(mh[:, 0], tau, H) / mh[:, 1] - 1),
        "height_points": mh,
        "particles": state.size, "fluid": state.count(Kind.FLUID), "steps": steps,
        "seconds": seconds,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=40, help="particles across a")
    parser.add_argument("--quick", action="store_true", help="resolution 20")
    parser.add_argument("--source", default="mixed", choices=["mixed", "standard"])
    args = parser.parse_args()
    resolution = 20 if args.quick else args.resolution
    out = run(resolution, pressure_source=args.source)
    print(f"2D dam break, a/l0 = {resolution}: {out['particles']} particles "
          f"({out['fluid']} fluid), {out['steps']} steps in {out['seconds']:.1f} s")
    print("front  T     Z(MPS)  Z(K&O)  Z(M&M)")
    for T_ref, Z_ref in MM_FRONT:
        ko = np.interp(T_ref, KO_FRONT[:, 0], KO_FRONT[:, 1])
        print(f"      {T_ref:4.2f}  {np.interp(T_ref, out['T'], out['Z']):6.3f}  {ko:6.3f}  "
              f"{Z_ref:6.3f}")
    print("column tau   H(MPS)  H(M&M)")
    for tau_ref, H_ref in out["height_points"]:
        print(f"      {tau_ref:4.2f}  {np.interp(tau_ref, out['tau'], out['H']):6.3f}  {H_ref:6.3f}")
    print(f"max error: front vs K&O {out['ko_error'].max():.1%}, vs M&M (T ≥ 1) "
          f"{out['mm_error'].max():.1%}, column height {out['height_error'].max():.1%}")


if __name__ == "__main__":
    main()
