"""Slab decomposition of a grid along x, halo exchange, gather and scatter.

x is the slowest axis of every padded array, so an x-plane ``a[i]`` is contiguous: halos
are sent without packing. Rank r owns global interior planes ``i0 .. i0 + nx - 1``
(0-based); the counts differ by at most one between ranks.
"""
from __future__ import annotations

import numpy as np

from ..errors import CaseError


def split(n: int, size: int) -> list[tuple[int, int]]:
    """(start, count) of each of ``size`` nearly equal parts of ``range(n)``."""
    base, extra = divmod(n, size)
    out, start = [], 0
    for r in range(size):
        cnt = base + (1 if r < extra else 0)
        out.append((start, cnt))
        start += cnt
    return out


class Slab:
    """This rank's slab of an ``nx_global``-cell x axis.

    Parameters
    ----------
    comm : the run's communicator (MPI or :class:`~mesosteel.parallel.comm.SerialComm`)
    nx_global : number of interior cells along x
    periodic : whether x is periodic (the first and last ranks then exchange halos)
    """

    def __init__(self, comm, nx_global: int, periodic: bool):
        self.comm = comm
        self.size, self.rank = comm.size, comm.rank
        self.nx_global = nx_global
        self.parts = split(nx_global, self.size)
        if min(c for _, c in self.parts) < 2:
            raise CaseError(
                f"grid.shape: {nx_global} cells along x cannot be split over {self.size} ranks "
                f"(each needs at least 2 planes); use fewer ranks or a longer x axis"
            )
        self.i0, self.nx = self.parts[self.rank]
        self.periodic = periodic
        lo, hi = self.rank - 1, self.rank + 1
        if periodic:
            lo, hi = lo % self.size, hi % self.size
        self.lo = lo if 0 <= lo < self.size else None
        self.hi = hi if 0 <= hi < self.size else None

    @property
    def distributed(self) -> bool:
        return self.size > 1

    @property
    def at_low_face(self) -> bool:
        return self.rank == 0

    @property
    def at_high_face(self) -> bool:
        return self.rank == self.size - 1

    # --- halos --------------------------------------------------------------------
    def exchange_begin(self, a: np.ndarray) -> list:
        """Post the halo exchange of padded ``a``: a[1] → low neighbour's a[nx+1],
        a[nx] → high neighbour's a[0]. Returns requests for :meth:`exchange_end`."""
        if not self.distributed:
            return []
        nx = a.shape[0] - 2
        reqs = []
        if self.lo is not None:
            reqs.append(self.comm.Irecv(a[0], source=self.lo, tag=1))
            reqs.append(self.comm.Isend(a[1], dest=self.lo, tag=2))
        if self.hi is not None:
            reqs.append(self.comm.Irecv(a[nx + 1], source=self.hi, tag=2))
            reqs.append(self.comm.Isend(a[nx], dest=self.hi, tag=1))
        return reqs

    def exchange_end(self, reqs: list) -> None:
        if reqs:
            from mpi4py import MPI

            MPI.Request.Waitall(reqs)

    # --- global arrays ------------------------------------------------------------
    def gather(self, local: np.ndarray) -> np.ndarray | None:
        """Concatenate the ranks' interior blocks along x on rank 0 (None elsewhere)."""
        if not self.distributed:
            return local
        blocks = self.comm.gather(np.ascontiguousarray(local), root=0)
        return np.concatenate(blocks, axis=0) if self.rank == 0 else None

    def scatter(self, global_interior: np.ndarray) -> np.ndarray:
        """This rank's planes of a global interior array that every rank holds (a
        checkpoint read by every rank)."""
        return np.ascontiguousarray(global_interior[self.i0:self.i0 + self.nx])
