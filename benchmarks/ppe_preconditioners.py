"""Which preconditioner for the PPE: deflated and Jacobi PCG, IC(0)-PCG (Numba), ILU and AMG (SciPy CG).

Takes the pressure system of a 3D dam-break step (the benchmark scene of
``fluid_step.py``) and solves it from the previous step's pressure with each
preconditioner to the default tolerance. Prints setup and solve time (medians
of repeated calls), iterations and the residual reached; pyamg is optional
(``pip install pyamg``).

    python benchmarks/ppe_preconditioners.py [--particles 100000] [--repeat 5] [--no-ilu]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from numba import njit

import fluid

from fluid.ppe import Csr, Deflation, Stop, _spmv_dot, aggregate_rows, deflated_pcg, pcg

from fluid_step import dam_break_3d, spacing_for


#: the solver's default subdomain edge, in l0
DEFLATION_CELL = fluid.Settings().deflation_cell


@njit(cache=True)
def ic0_factor(indptr, indices, values):
    """Incomplete Cholesky IC(0), in place on the lower triangle of A (CSR,
    columns sorted, the diagonal last in each row): L with L Lᵀ ≈ A on A's pattern."""
    for i in range(indptr.shape[0] - 1):
        lo = indptr[i]
        for p in range(lo, indptr[i + 1]):
            j = indices[p]
            s = values[p]
            pi, pj, end_j = lo, indptr[j], indptr[j + 1] - 1
            while pi < p and pj < end_j:
                if indices[pi] == indices[pj]:
                    s -= values[pi] * values[pj]
                    pi += 1
                    pj += 1
                elif indices[pi] < indices[pj]:
                    pi += 1
                else:
                    pj += 1
            values[p] = s / values[end_j] if j < i else np.sqrt(s)


@njit(cache=True)
def _ic_apply(indptr, indices, values, r, z):
    """z = (L Lᵀ)⁻¹ r: a forward and a backward substitution (sequential)."""
    n = r.shape[0]
    for i in range(n):
        s = r[i]
        for p in range(indptr[i], indptr[i + 1] - 1):
            s -= values[p] * z[indices[p]]
        z[i] = s / values[indptr[i + 1] - 1]
    for i in range(n - 1, -1, -1):
        z[i] /= values[indptr[i + 1] - 1]
        for p in range(indptr[i], indptr[i + 1] - 1):
            z[indices[p]] -= values[p] * z[i]


@njit(cache=True)
def ic_pcg(matrix, l_ptr, l_idx, l_val, b, x, tol, max_iter):
    """CG preconditioned by IC(0), in place on the warm start x; returns iterations."""
    n = b.shape[0]
    bnorm = np.sqrt(np.dot(b, b))
    q = np.empty(n)
    z = np.empty(n)
    _spmv_dot(matrix, x, q)
    r = b - q
    _ic_apply(l_ptr, l_idx, l_val, r, z)
    p = z.copy()
    rz = np.dot(r, z)
    it = 0
    while np.sqrt(np.dot(r, r)) > tol * bnorm and it < max_iter:
        alpha = rz / _spmv_dot(matrix, p, q)
        x += alpha * p
        r -= alpha * q
        _ic_apply(l_ptr, l_idx, l_val, r, z)
        rz_new = np.dot(r, z)
        p = z + (rz_new / rz) * p
        rz = rz_new
        it += 1
    return it


def capture_system(particles: int):
    """(A, b, x0, tolerance) of the PPE of a dam-break step at about ``particles``."""
    spacing = spacing_for(particles)
    state, solver = dam_break_3d(spacing)
    dt = 0.2 * spacing / np.sqrt(2 * 9.81)
    for _ in range(5):
        solver.step(state, dt)
    system = solver.pose_pressure_system(state, dt)
    return (system.matrix(), system.source, state.pressure[system.unknowns].copy(),
            solver.settings.solver_tolerance, state.size,
            state.position[system.unknowns] / spacing)


def timed(fn, repeat: int):
    """(fn()'s last result, the median wall seconds of ``repeat`` calls), after one
    untimed call that compiles what it needs."""
    out = fn()
    seconds = []
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        seconds.append(time.perf_counter() - start)
    return out, float(np.median(seconds))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=100000)
    parser.add_argument("--repeat", type=int, default=5,
                        help="timed calls of each setup and solve; the median is reported")
    parser.add_argument("--no-ilu", action="store_true", help="skip the (slow) ILU row")
    args = parser.parse_args()
    a, b, x0, tol, n, rows_at = capture_system(args.particles)
    print(f"{n} particles, {b.size} unknowns, {a.nnz} non-zeros, tolerance {tol:g}; "
          f"median of {args.repeat} calls")
    rows = []

    def report(name, setup, solve, iterations, x):
        res = np.linalg.norm(b - a @ x) / np.linalg.norm(b)
        rows.append((name, setup, solve, iterations, res))

    def warm_started(solve):
        """Solve from the previous pressure: (iterations, solution)."""
        x = x0.copy()
        return solve(x), x

    inv = 1.0 / a.diagonal()
    csr = Csr(a.indptr, a.indices, a.data)
    ((it, _), x), t = timed(lambda: warm_started(
        lambda x: pcg(csr, b, inv, x, Stop(tol, 5000))), args.repeat)
    report("Jacobi PCG (Numba, 2 threads)", 0.0, t, it, x)

    def deflation():
        agg = aggregate_rows(rows_at, np.arange(b.size), DEFLATION_CELL)
        return Deflation(csr, agg)

    coarse, t_setup = timed(deflation, args.repeat)
    ((it, _), x), t = timed(lambda: warm_started(
        lambda x: deflated_pcg(csr, b, inv, x, Stop(tol, 5000), coarse)),
        args.repeat)
    report(f"deflated PCG, {DEFLATION_CELL:g} l0 (Numba)", t_setup, t, it, x)

    def incomplete_cholesky():
        lower = sp.tril(a, format="csr")
        lower.sort_indices()
        ic0_factor(lower.indptr, lower.indices, lower.data)
        return lower

    lower, t_setup = timed(incomplete_cholesky, args.repeat)
    (it, x), t = timed(lambda: warm_started(
        lambda x: ic_pcg(csr, lower.indptr, lower.indices,
                         lower.data, b, x, tol, 5000)), args.repeat)
    report("IC(0) PCG (Numba, substitutions serial)", t_setup, t, it, x)

    def scipy_cg(m, repeat):
        count = [0]

        def solve():
            count[0] = 0
            return spla.cg(a, b, x0=x0, rtol=tol, maxiter=5000, M=m,
                           callback=lambda _: count.__setitem__(0, count[0] + 1))[0]
        x, t = timed(solve, repeat)
        return x, t, count[0]

    if not args.no_ilu:
        # SuperLU's incomplete LU is not symmetric, so CG on it may stall: a measured
        # negative result, kept so that the table shows it (one call: it takes a minute)
        ilu, t_setup = timed(lambda: spla.spilu(a.tocsc(), drop_tol=1e-4, fill_factor=5), 1)
        x, t, it = scipy_cg(spla.LinearOperator(a.shape, ilu.solve), 1)
        report("ILU(1e-4) + SciPy CG", t_setup, t, it, x)
    try:
        import pyamg
    except ImportError:
        print("pyamg not installed: AMG skipped")
    else:
        ml, t_setup = timed(lambda: pyamg.smoothed_aggregation_solver(a, symmetry="symmetric"),
                            args.repeat)
        x, t, it = scipy_cg(ml.aspreconditioner(cycle="V"), args.repeat)
        report("pyamg SA-AMG + SciPy CG", t_setup, t, it, x)
    print(f"{'preconditioner':40} {'setup s':>8} {'solve s':>8} {'total s':>8} {'iter':>5} "
          f"{'residual':>9}")
    for name, setup, solve, it, res in rows:
        print(f"{name:40} {setup:8.3f} {solve:8.3f} {setup + solve:8.3f} {it:5d} {res:9.1e}")


if __name__ == "__main__":
    main()
