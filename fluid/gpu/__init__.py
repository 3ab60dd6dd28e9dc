"""The MPS step on a CUDA GPU (experimental; docs/explanation/gpu.md).

Needs numba-cuda (``pip install 'cosim-mps[cuda]'``) and a CUDA GPU, or
Numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``), on which the tests run
it on machines without a GPU. Importing this package without numba-cuda
raises ImportError naming it.
"""

import importlib.util

if importlib.util.find_spec("numba.cuda") is None:
    raise ImportError("fluid.gpu needs numba-cuda: pip install 'cosim-mps[cuda]'")

from .solver import CudaSolver, DeviceState, UnsupportedOnDevice, check_device

__all__ = ["CudaSolver", "DeviceState", "UnsupportedOnDevice", "check_device"]
