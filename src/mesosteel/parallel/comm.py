"""The communicator of a run: MPI's COMM_WORLD when running under mpiexec with more than
one rank, else a serial stand-in with the same methods."""
from __future__ import annotations

import os

import numpy as np


class SerialComm:
    """The subset of mpi4py's communicator API used by mesosteel, for one process."""

    rank = 0
    size = 1

    def allreduce(self, value, op=None):
        return value

    def bcast(self, value, root=0):
        return value

    def gather(self, value, root=0):
        return [value]

    def allgather(self, value):
        return [value]

    def Barrier(self):
        pass

    barrier = Barrier


_COMM = None


def _launched_by_mpi() -> bool:
    return any(k in os.environ for k in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"))


def get_comm():
    """COMM_WORLD if this process was started by mpiexec with > 1 rank, else SerialComm.

    mpi4py is imported only under mpiexec, so serial runs never initialise MPI.
    """
    global _COMM
    if _COMM is None:
        comm = SerialComm()
        if _launched_by_mpi():
            try:
                from mpi4py import MPI
            except ModuleNotFoundError:
                from ..errors import CaseError

                raise CaseError("this run was started by mpiexec but mpi4py is not installed in this Python; "
                                "pip install 'mesosteel[mpi]' (or run without mpiexec)") from None

            if MPI.COMM_WORLD.Get_size() > 1:
                comm = MPI.COMM_WORLD
        _COMM = comm
    return _COMM


def is_root(comm=None) -> bool:
    return (comm or get_comm()).rank == 0


def mpi_sum(comm, value: float) -> float:
    """Sum over ranks of a float; the serial value unchanged on one rank."""
    if comm.size == 1:
        return value
    return float(comm.allreduce(float(value)))


def mpi_max(comm, value):
    if comm.size == 1:
        return value
    from mpi4py import MPI

    return comm.allreduce(value, op=MPI.MAX)


def allreduce_array(comm, a: np.ndarray, op: str = "sum") -> np.ndarray:
    """Elementwise sum (``op = "sum"``), max or min over ranks of a numeric array, every
    rank receiving the result (a copy; ``a`` itself when serial). Use it for integers
    (counts, flags): exact in any order."""
    if comm.size == 1:
        return a
    from mpi4py import MPI

    a = np.ascontiguousarray(a)
    out = np.empty_like(a)
    comm.Allreduce(a, out, op={"sum": MPI.SUM, "max": MPI.MAX, "min": MPI.MIN}[op])
    return out


def ordered_sum(comm, partials: np.ndarray) -> float:
    """Σ of per-x-plane partial sums in global plane order: the same bits on any number
    of ranks (each rank contributes its planes; rank 0 adds them in order)."""
    if comm.size == 1:
        return float(np.sum(partials))
    allp = comm.allgather(np.asarray(partials, dtype=np.float64))
    return float(np.sum(np.concatenate(allp)))
