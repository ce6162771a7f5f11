"""Is there a CUDA device, what is it, and its peak memory bandwidth.

The peak is computed from the device attributes, 2 (double data rate) x memory clock
x bus width: ``2 * MEMORY_CLOCK_RATE [kHz] * 1e3 * GLOBAL_MEMORY_BUS_WIDTH [bit] / 8``
bytes/s. For HBM parts this is the figure the vendor quotes (H100 SXM: 2 x 2.619 GHz x
5120 bit / 8 = 3.35 TB/s).
"""
from __future__ import annotations

import importlib.util
import os
from dataclasses import dataclass

from ..errors import CaseError


class CudaUnavailable(CaseError):
    """``run.backend = "cuda"`` was asked for but cannot run here (the message says why)."""


def simulator_enabled() -> bool:
    """True when Numba's CUDA simulator was requested (``NUMBA_ENABLE_CUDASIM=1``)."""
    return os.environ.get("NUMBA_ENABLE_CUDASIM", "0") not in ("", "0")


def cuda_status() -> tuple[bool, str]:
    """(usable, reason): whether CUDA kernels can run in this process, and why not.

    Usable means numba-cuda imports and either a GPU is visible or the simulator is on.
    """
    if importlib.util.find_spec("numba_cuda") is None:
        return False, "numba-cuda is not installed (pip install 'mesosteel[cuda]')"
    try:
        from numba import cuda
    except Exception as exc:  # the CUDA runtime library missing, broken driver...
        return False, f"numba.cuda does not import: {exc}"
    if simulator_enabled():
        return True, "Numba CUDA simulator (NUMBA_ENABLE_CUDASIM=1): runs on the CPU, slowly"
    try:
        if cuda.is_available():
            return True, f"CUDA device {cuda.get_current_device().name}"
    except Exception as exc:  # pragma: no cover - depends on the driver
        return False, f"no usable CUDA device: {exc}"
    return False, "no CUDA GPU/driver found (numba.cuda.is_available() is False)"


def require_cuda(key: str = "run.backend") -> None:
    """Raise :class:`CudaUnavailable` naming ``key`` and the fix if CUDA cannot run."""
    ok, why = cuda_status()
    if not ok:
        raise CudaUnavailable(f"{key} = 'cuda': {why}; use {key} = 'cpu'")


@dataclass(frozen=True)
class DeviceInfo:
    """The attributes the benchmark reports."""

    name: str
    compute_capability: tuple[int, int]
    memory_clock_khz: int
    bus_width_bit: int
    multiprocessors: int

    @property
    def peak_bandwidth_Bps(self) -> float:
        """Peak DRAM bandwidth [bytes/s] = 2 x clock x bus width / 8 (double data rate)."""
        return peak_bandwidth(self.memory_clock_khz, self.bus_width_bit)


def peak_bandwidth(memory_clock_khz: float, bus_width_bit: float) -> float:
    """Peak bandwidth [bytes/s] of a DDR memory: 2 transfers per clock, bus width in bits."""
    return 2.0 * memory_clock_khz * 1e3 * bus_width_bit / 8.0


def device_info() -> DeviceInfo:
    """Attributes of the current CUDA device (needs a real GPU, not the simulator)."""
    from numba import cuda

    d = cuda.get_current_device()
    return DeviceInfo(
        name=d.name.decode() if isinstance(d.name, bytes) else str(d.name),
        compute_capability=tuple(d.compute_capability),
        memory_clock_khz=int(d.MEMORY_CLOCK_RATE),
        bus_width_bit=int(d.GLOBAL_MEMORY_BUS_WIDTH),
        multiprocessors=int(d.MULTIPROCESSOR_COUNT),
    )


def check_device_memory(nbytes: int, key: str, fix: str) -> None:
    """CaseError if ``nbytes`` do not fit in 90 % of the GPU's free memory (no check in
    the simulator, whose "device" arrays are host arrays)."""
    if simulator_enabled():
        return
    from numba import cuda

    free, _total = cuda.current_context().get_memory_info()
    if nbytes > 0.9 * free:
        raise CaseError(f"{key}: the CUDA backend needs {nbytes / 2**30:.2f} GiB of GPU memory, "
                        f"{free / 2**30:.2f} GiB are free; {fix}")
