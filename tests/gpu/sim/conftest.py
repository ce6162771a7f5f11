"""Tests of the CUDA kernels, run in Numba's CUDA simulator (or on a real GPU).

These files are collected only when ``NUMBA_ENABLE_CUDASIM=1`` was set before Numba was
imported (``tests/gpu/test_gpu_simulator.py`` starts such a pytest in a subprocess) or
when ``MESOSTEEL_GPU_TESTS=1`` asks for a run on a real GPU. In an ordinary test session
they are ignored, so the rest of the suite never sees the simulator.
"""
import os

_ON = os.environ.get("NUMBA_ENABLE_CUDASIM", "0") not in ("", "0") or os.environ.get("MESOSTEEL_GPU_TESTS") == "1"

if not _ON:
    collect_ignore_glob = ["test_*.py"]
