"""Compile every GPU kernel for a real device, on a machine without a GPU.

The CUDA simulator runs the kernels as Python, so it cannot catch what only
the device compiler refuses (a type it cannot lower, a NumPy call with no
CUDA version). This records each kernel's argument types while a few steps
of the tests' scenes run under the simulator, then compiles every kernel for
those types to PTX with libNVVM (``pip install nvidia-nvvm
nvidia-cuda-nvrtc``; no GPU needed), in a second process with the simulator
off. It prints one line per kernel and exits 1 if one fails (2 without
libNVVM).

    python benchmarks/gpu_compile.py [--cc 9.0]
"""

from __future__ import annotations

import argparse
import os
import pickle
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
#: the exit code when libNVVM or NVRTC is not installed
NO_COMPILER = 2


def record(path: str) -> None:
    """Run the scenes under the simulator and pickle {kernel: {signatures}} to ``path``."""
    import numpy as np
    from numba import typeof

    sys.path.insert(0, os.path.join(HERE, os.pardir, "tests", "fluid"))
    import fluid
    import test_gpu
    from fluid.gpu import kernels
    from fluid.gpu.solver import CudaSolver, upload

    seen: dict[str, set] = {}
    launch = kernels.launch

    def type_of(value):
        host = getattr(value, "_ary", value)  # the simulator's array holds a NumPy one
        return typeof(host if isinstance(host, np.ndarray) else value)

    def recording(kernel, n):
        configured = launch(kernel, n)

        def call(*args):
            seen.setdefault(kernel.fn.__name__, set()).add(tuple(type_of(a) for a in args))
            return configured(*args)
        return call

    kernels.launch = recording
    for scene in (test_gpu.column_2d, test_gpu.block_3d):
        state, settings, domain = scene()
        gpu = CudaSolver(settings, domain)
        device = upload(state)
        frames = fluid.BodyFrames.at_rest([(0.25, 0.0, 0.05)])
        frames.velocity[0] = (-0.5, 0.0, 0.1)
        for _ in range(2):
            gpu.place_bodies(device, frames)
            gpu.advance(device, 0.01, frames)
        gpu.fluid_in_box(device, (-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))
        for source in ("standard",):
            s = fluid.Settings(**{**settings.__dict__, "pressure_source": source,
                                  "preconditioner": "none"})
            CudaSolver(s, domain).step(upload(state), 0.005)
    state, settings, domain = test_gpu.column_2d()
    s = fluid.Settings(**{**settings.__dict__, "preconditioner": "deflation",
                          "deflation_cell": 2.0})
    CudaSolver(s, domain).advance(upload(state), 0.01)
    for scene in (test_gpu.column_2d_surfaces, test_gpu.block_3d_surfaces):
        state, settings, domain, boxes = scene()
        gpu, device = CudaSolver(settings, domain, fixed_boxes=boxes), upload(state)
        for _ in range(2):
            gpu.advance(device, 0.01, fluid.BodyFrames.at_rest([boxes[0][1].center]))
    state, settings, domain = test_gpu.column_2d()
    s = fluid.Settings(**{**settings.__dict__, "dormancy": True, "dormancy_margin": 2.0,
                          "dormancy_after": 0.02})
    gpu, device = CudaSolver(s, domain), upload(state)
    for _ in range(4):
        gpu.advance(device, 0.01)
    s = fluid.Settings(spacing=0.05, dimension=2, preconditioner="jacobi")
    inflow = fluid.Inflow(x=0.0, depth=0.1, velocity=1.0)
    up = inflow.buffer_length(s.lattice)
    walls, domain = fluid.tank((-up, 0, 0), (0.4, 0, 0), 0.2, s.lattice, open_ends=(True, True))
    gpu = CudaSolver(s, domain, inflow=inflow)
    device = upload(fluid.concatenate([fluid.initial_buffer(inflow, s.lattice), walls]))
    for _ in range(3):
        gpu.advance(device, 0.01)
    state, settings, domain = test_gpu.block_3d()
    state.position[0, 0] = -0.3  # out through the open end: removed
    CudaSolver(settings, domain).check_domain(upload(state))
    state.velocity[3, 0] = np.nan
    try:
        CudaSolver(settings, domain).check_domain(upload(state))
    except fluid.SimulationError:
        pass
    kernels.exclusive_scan(upload(state).kind)
    with open(path, "wb") as fh:
        pickle.dump(seen, fh)


def compile_all(path: str, cc: tuple[int, int]) -> int:
    """Compile every recorded kernel for ``cc``; the exit code (1 if one
    failed, :data:`NO_COMPILER` without a device compiler)."""
    from types import SimpleNamespace

    from numba import cuda, float64
    from numba.cuda import dispatcher
    from numba.cuda.cudadrv.error import NvrtcSupportError, NvvmSupportError

    missing_library = (NvvmSupportError, NvrtcSupportError)
    try:  # newer numba-cuda finds NVRTC through cuda-pathfinder, with its own error
        from cuda.pathfinder import DynamicLibNotFoundError
        missing_library += (DynamicLibNotFoundError,)
    except ImportError:
        pass

    from fluid.gpu import kernels

    # a device function compiles for the current device's compute capability,
    # which asks the driver; without a GPU it is told the chosen one instead
    dispatcher.get_current_device = lambda: SimpleNamespace(compute_capability=cc)
    try:
        cuda.compile_ptx(kernels.product.py_func, (float64[:], float64[:], float64[:]), cc=cc)
    except missing_library as error:
        print(f"cannot compile for a device here: {str(error).strip().splitlines()[0]} "
              "(pip install -e '.[cuda]')")
        return NO_COMPILER
    with open(path, "rb") as fh:
        seen = pickle.load(fh)
    failed = 0
    for name in sorted(seen):
        for signature in sorted(seen[name], key=str):
            try:
                cuda.compile_ptx(getattr(kernels, name).py_func, signature, cc=cc)
                print(f"ok      {name}{signature}")
            except Exception as error:  # noqa: BLE001 - every failure is reported
                failed += 1
                first = str(error).strip().splitlines()[0]
                print(f"FAILED  {name}{signature}: {type(error).__name__}: {first}")
    missing = sorted(n for n, f in vars(kernels).items()
                     if hasattr(f, "py_func") and n not in seen and not n.startswith("_"))
    print(f"{sum(len(s) for s in seen.values())} kernel signatures, {failed} failed; "
          f"not launched by the scenes: {', '.join(missing) or 'none'}")
    return 1 if failed else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cc", default="9.0", help="compute capability (H100: 9.0)")
    parser.add_argument("--record", help=argparse.SUPPRESS)
    parser.add_argument("--compile", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.record:
        record(args.record)
        return 0
    cc = tuple(int(v) for v in args.cc.split("."))
    if args.compile:
        return compile_all(args.compile, cc)
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "signatures.pickle")
        env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1")
        subprocess.run([sys.executable, __file__, "--record", path], env=env, check=True)
        env["NUMBA_ENABLE_CUDASIM"] = "0"
        return subprocess.run([sys.executable, __file__, "--compile", path, "--cc", args.cc],
                              env=env).returncode


if __name__ == "__main__":
    sys.exit(main())
