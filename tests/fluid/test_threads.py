"""The solver keeps BLAS on one thread: OpenBLAS's spinning workers would take
the cores from Numba's (docs/results/performance.md, Cost)."""

from threadpoolctl import threadpool_info

from cosim.studies.fluid_problems import still_tank


def test_a_solver_limits_blas_to_one_thread():
    state, solver = still_tank(2, 0.1, 0.3, 0.5)
    solver.step(state, 0.002)  # Numba's np.dot brings SciPy's own OpenBLAS
    blas = [pool for pool in threadpool_info() if pool["user_api"] == "blas"]
    assert blas and all(pool["num_threads"] == 1 for pool in blas)
