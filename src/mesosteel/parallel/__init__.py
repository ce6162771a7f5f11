"""Distributed runs with MPI (mpi4py): domain decomposition of grid models into slabs
along x, halo exchange with non-blocking messages overlapped with the interior update,
reductions for diagnostics, and gathered I/O on rank 0.

A run is distributed when started under ``mpiexec -n N mesosteel run ...`` (or
``mesosteel run --ranks N ...``, which launches that). Without MPI, or with one rank,
everything runs serially through the same code path (:class:`SerialComm`).
"""
from .comm import SerialComm, get_comm, is_root

__all__ = ["SerialComm", "get_comm", "is_root"]
