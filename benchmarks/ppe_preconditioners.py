"""Which preconditioner for the PPE: Jacobi-PCG (Numba) against ILU and AMG (SciPy CG).

Takes the pressure system of a 3D dam-break step (the benchmark scene of
``fluid_step.py``) and solves it from the previous step's pressure with each
preconditioner to the default tolerance. Prints setup and solve time, iterations
and the residual reached; pyamg is optional (``pip install pyamg``).

    python benchmarks/ppe_preconditioners.py [--particles 100000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fluid.ppe import pcg

from fluid_step import dam_break_3d, spacing_for


def capture_system(particles: int):
    """(A, b, x0, tolerance) of the PPE of a dam-break step at about ``particles``."""
    spacing = spacing_for(particles)
    state, solver = dam_break_3d(spacing)
    dt = 0.2 * spacing / np.sqrt(2 * 9.81)
    for _ in range(5):
        solver.step(state, dt)
    solver._refresh(state, reorder=True)
    nl = solver._neighbors
    n_k = solver._explicit(state, nl, np.flatnonzero(state.kind == 0), dt)
    system = solver._pressure_system(state, nl, dt, n_k)
    indptr, cols, vals, b, diag, particle, _ = system
    a = sp.csr_matrix((vals, cols, indptr), shape=(b.size, b.size))
    return a, b, state.pressure[particle].copy(), solver.settings.solver_tolerance, state.size


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=100000)
    parser.add_argument("--no-ilu", action="store_true", help="skip the (slow) ILU row")
    args = parser.parse_args()
    a, b, x0, tol, n = capture_system(args.particles)
    print(f"{n} particles, {b.size} unknowns, {a.nnz} non-zeros, tolerance {tol:g}")
    rows = []

    def report(name, setup, solve, iterations, x):
        res = np.linalg.norm(b - a @ x) / np.linalg.norm(b)
        rows.append((name, setup, solve, iterations, res))

    inv = 1.0 / a.diagonal()
    x = x0.copy()
    pcg(a.indptr, a.indices, a.data, b, inv, x, tol, 5000)
    x = x0.copy()
    (it, _), t = timed(lambda: pcg(a.indptr, a.indices, a.data, b, inv, x, tol, 5000))
    report("Jacobi PCG (Numba, 2 threads)", 0.0, t, it, x)

    def scipy_cg(m):
        count = [0]
        out, t = timed(lambda: spla.cg(a, b, x0=x0, rtol=tol, maxiter=5000, M=m,
                                       callback=lambda _: count.__setitem__(0, count[0] + 1)))
        return out[0], t, count[0]

    if not args.no_ilu:
        # SuperLU's incomplete LU is not symmetric, so CG on it may stall: a measured
        # negative result, kept so that the table shows it
        ilu, t_setup = timed(lambda: spla.spilu(a.tocsc(), drop_tol=1e-4, fill_factor=5))
        x, t, it = scipy_cg(spla.LinearOperator(a.shape, ilu.solve))
        report("ILU(1e-4) + SciPy CG", t_setup, t, it, x)
    try:
        import pyamg
    except ImportError:
        print("pyamg not installed: AMG skipped")
    else:
        ml, t_setup = timed(lambda: pyamg.smoothed_aggregation_solver(a, symmetry="symmetric"))
        x, t, it = scipy_cg(ml.aspreconditioner(cycle="V"))
        report("pyamg SA-AMG + SciPy CG", t_setup, t, it, x)
    print(f"{'preconditioner':32} {'setup s':>8} {'solve s':>8} {'total s':>8} {'iter':>5} "
          f"{'residual':>9}")
    for name, setup, solve, it, res in rows:
        print(f"{name:32} {setup:8.3f} {solve:8.3f} {setup + solve:8.3f} {it:5d} {res:9.1e}")


if __name__ == "__main__":
    main()
