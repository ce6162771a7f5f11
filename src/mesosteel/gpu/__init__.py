"""CUDA backend: Numba-CUDA kernels of the phase-field and SPH hot loops.

What this package owns
----------------------
- :mod:`.device`: is a GPU there (:func:`cuda_status`), device attributes, peak memory
  bandwidth (memory clock x bus width).
- :mod:`.grid_cuda`: ghost fill on the device (same order and conditions as
  :func:`mesosteel.pf.grid.fill_ghosts`).
- :mod:`.pf_cuda`: device kernels of the Allen–Cahn step and the martensite step
  (:func:`mesosteel.pf.martensite_kernel.step_kernel`), one thread per cell.
- :mod:`.models`: :class:`~.models.AllenCahnCuda` and :class:`~.models.MartensiteCuda`,
  subclasses of the CPU models whose fields stay on the device between steps and are
  copied back only when the driver asks for a frame, a checkpoint or a check.
- :mod:`.sph_cuda`: cell-linked list (sort by cell), summation density, EOS and the pair
  rates (forces, energy, continuity, XSPH) on the device.
- :mod:`.dispatch`: ``run.backend`` → the class to build (:func:`model_class`).
- :mod:`.support`: what the CUDA path implements; a case asking for more is refused
  before step 1 (:func:`~.support.require_supported`).

Nothing here imports ``numba.cuda`` at package import: :func:`cuda_status` and
:func:`model_class` work (and explain) on machines without numba-cuda or without a GPU.
Under ``NUMBA_ENABLE_CUDASIM=1`` (set before Numba is imported) every kernel runs in
Numba's CUDA simulator on the CPU; the tests use that (``tests/gpu``).
"""
from __future__ import annotations

from .device import CudaUnavailable, cuda_status, require_cuda
from .dispatch import BACKENDS, CUDA_MODELS, model_class

__all__ = ["BACKENDS", "CUDA_MODELS", "CudaUnavailable", "cuda_status", "model_class", "require_cuda"]
