"""2D dam break (Martin & Moyce 1952; Koshizuka & Oka 1996), the MPS validation.

A water column a wide and 2a high collapses in a tank 5a long. The surge front
Z = x/a against T = t·√(2g/a) and the residual column height H = h/(2a)
against τ = t·√(g/a) are compared with Martin & Moyce's experiment (the
simulation read ΔT = 0.25 earlier: the experiment's gate takes time to clear),
its late front speed, and Koshizuka & Oka's MPS computation (docs/explanation/cases.md);
the problem itself is :mod:`cosim.studies.fluid_problems`.

    python examples/dam_break.py [--quick] [--resolution N] [--source mixed|standard]
"""

from __future__ import annotations

import argparse

import numpy as np

from cosim.studies.fluid_problems import KO_MPS, MM_FRONT, RELEASE_OFFSET, run_dam_break


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=40, help="particles across a")
    parser.add_argument("--quick", action="store_true", help="resolution 20")
    parser.add_argument("--source", default="mixed", choices=["mixed", "standard"])
    args = parser.parse_args()
    resolution = 20 if args.quick else args.resolution
    out = run_dam_break(resolution, pressure_source=args.source)
    print(f"2D dam break, a/l0 = {resolution}: {out['particles']} particles "
          f"({out['fluid']} fluid), {out['steps']} steps in {out['seconds']:.1f} s")
    print(f"front  T     Z(here)  Z(here, T−{RELEASE_OFFSET})  Z(M&M)  Z(K&O MPS)")
    for T_ref, Z_ref in MM_FRONT:
        ko = np.interp(T_ref, KO_MPS[:, 0], KO_MPS[:, 1])
        print(f"      {T_ref:4.2f}  {np.interp(T_ref, out['T'], out['Z']):7.3f}  "
              f"{np.interp(T_ref - RELEASE_OFFSET, out['T'], out['Z']):17.3f}  {Z_ref:6.3f}  "
              f"{ko:10.3f}")
    print("column tau   H(MPS)  H(M&M)")
    for tau_ref, H_ref in out["height_points"]:
        print(f"      {tau_ref:4.2f}  {np.interp(tau_ref, out['tau'], out['H']):6.3f}  {H_ref:6.3f}")
    print(f"front vs M&M at T − {RELEASE_OFFSET} (T ≥ 1): {out['mm_offset_error'].max():.1%} "
          f"(criterion 5 %); late front speed {out['speed_error']:+.1%} (5 %); "
          f"vs K&O's MPS computation {out['ko_mps_error'].max():.1%} (5 % at a/l0 = 40)")
    print(f"unshifted (reported): vs M&M {out['mm_error'].max():.1%}, vs K&O's experiment "
          f"{out['ko_experiment_error'].max():.1%}; column height {out['height_error'].max():.1%}")


if __name__ == "__main__":
    main()
