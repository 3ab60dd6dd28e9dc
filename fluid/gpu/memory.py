"""How much device memory the GPU step holds: every array it allocates, counted.

:class:`DeviceBytes` wraps numba-cuda's allocators (``cuda.device_array`` and
``cuda.to_device``, through which every array of this package is made) while
it is entered, and counts the bytes of the arrays alive and their peak. It
works the same on a GPU and under Numba's CUDA simulator, whose arrays are
host arrays of the same sizes: the peak of a step measured under the
simulator is what the step would hold on a device (the device's own
allocations besides — its context, the kernels' code, ``cuda.reduce``'s
partial sums — are not counted).
"""

from __future__ import annotations

import weakref

from numba import cuda


class DeviceBytes:
    """A context that counts the device arrays made inside it.

    Attributes:
        live: bytes of the counted arrays still alive.
        peak: the most ``live`` has been since the context was entered.
    """

    def __init__(self):
        self.live = 0
        self.peak = 0
        self._real = {}

    def __enter__(self) -> "DeviceBytes":
        for name in ("device_array", "to_device"):
            make = getattr(cuda, name)
            self._real[name] = make
            setattr(cuda, name, self._counted(make))
        return self

    def __exit__(self, *exc) -> None:
        for name, make in self._real.items():
            setattr(cuda, name, make)
        self._real = {}

    def _counted(self, make):
        def counted(*args, **kwargs):
            array = make(*args, **kwargs)
            size = int(array.nbytes)
            self.live += size
            self.peak = max(self.peak, self.live)
            weakref.finalize(_memory_of(array), self._freed, size)
            return array
        return counted

    def _freed(self, size: int) -> None:
        self.live -= size

    def restart_peak(self) -> None:
        """Let the peak start again from what is alive now."""
        self.peak = self.live


def _memory_of(array):
    """What holds a device array's memory, shared by every view of it (a
    slice or a reshape outlives the array it was taken from): the pointer
    that owns the allocation on a GPU (a view's pointer refers to it), the
    host array under the simulator (a view's base)."""
    pointer = getattr(array, "gpu_data", None)
    return array._ary if pointer is None else getattr(pointer, "owner", pointer)
