"""Uniform grids with ghost layers and boundary conditions (the phase-field engine's base).

Boundary conditions per axis (case-file names):

- ``periodic``: ghost = the opposite interior layer.
- ``noflux``:   ghost = the adjacent interior cell (zero normal gradient at the face).
- ``fixed``:    Dirichlet value v on the face: ghost = 2 v − adjacent interior cell
  (second-order accurate on the cell-centred grid).

Cells are centred: cell ``i`` spans ``[i dx, (i+1) dx]`` from the origin.
"""
from __future__ import annotations

from typing import Literal

import numba as nb
import numpy as np
from pydantic import Field, field_validator, model_validator

from ..config import StrictModel
from ..errors import CaseError
from ..model import check_memory

BC = Literal["periodic", "noflux", "fixed"]
BC_CODES = {"periodic": 0, "noflux": 1, "fixed": 2}
AXES = ("x", "y", "z")


class BoundaryConfig(StrictModel):
    """Boundary condition per axis (``periodic``, ``noflux`` or ``fixed``)."""

    x: BC = "periodic"
    y: BC = "periodic"
    z: BC = "periodic"


class GridConfig(StrictModel):
    """The ``[grid]`` section: a uniform 2D or 3D grid."""

    shape: list[int] = Field(description="number of cells along x, y(, z); 2 or 3 entries, each >= 1")
    spacing: float = Field(1.0, gt=0, description="cell size; m for SI models, model length units for dimensionless ones")
    boundary: BC | BoundaryConfig = Field("periodic", description="one condition for all axes, or a table per axis")
    fixed_values: dict[Literal["x", "y", "z"], list[float]] = Field(
        default_factory=dict, description="[low, high] face values of the order parameter on axes with fixed boundaries"
    )

    @field_validator("shape")
    @classmethod
    def _shape(cls, v):
        if len(v) not in (2, 3) or any(n < 1 for n in v):
            raise ValueError("expected 2 or 3 cell counts, each >= 1, e.g. [128, 128, 128]")
        return v

    @model_validator(mode="after")
    def _fixed(self):
        b = self.boundary_per_axis()
        for ax in AXES[: len(self.shape)]:
            if b[ax] == "fixed":
                vals = self.fixed_values.get(ax)
                if vals is None or len(vals) != 2:
                    raise ValueError(f"boundary {ax} is 'fixed': set grid.fixed_values.{ax} = [low, high]")
        return self

    def boundary_per_axis(self) -> dict[str, str]:
        if isinstance(self.boundary, str):
            return {ax: self.boundary for ax in AXES}
        return self.boundary.model_dump()


@nb.njit(cache=True)
def fill_ghosts(a, codes, lo, hi, do_xlo, do_xhi):
    """Fill the ghost layers of padded array ``a`` (nx+2, ny+2, nz+2) in place.

    ``codes[axis]``: 0 periodic, 1 noflux, 2 fixed; ``lo``/``hi``: face values for fixed.
    Order: z faces (interior i, j), then y faces (interior i, every k), then x faces over
    whole planes, so edges and corners are consistent for 27-point stencils. The x faces
    are filled only where ``do_xlo``/``do_xhi``: in a distributed run the other x ghost
    planes come from the neighbouring ranks (whole planes, y and z ghosts included), which
    gives the same values as a serial fill.
    """
    nx = a.shape[0] - 2
    ny = a.shape[1] - 2
    nz = a.shape[2] - 2
    c = codes[2]
    for i in range(1, nx + 1):
        for j in range(1, ny + 1):
            if c == 0:
                a[i, j, 0] = a[i, j, nz]
                a[i, j, nz + 1] = a[i, j, 1]
            elif c == 1:
                a[i, j, 0] = a[i, j, 1]
                a[i, j, nz + 1] = a[i, j, nz]
            else:
                a[i, j, 0] = 2.0 * lo[2] - a[i, j, 1]
                a[i, j, nz + 1] = 2.0 * hi[2] - a[i, j, nz]
    c = codes[1]
    for i in range(1, nx + 1):
        for k in range(0, nz + 2):
            if c == 0:
                a[i, 0, k] = a[i, ny, k]
                a[i, ny + 1, k] = a[i, 1, k]
            elif c == 1:
                a[i, 0, k] = a[i, 1, k]
                a[i, ny + 1, k] = a[i, ny, k]
            else:
                a[i, 0, k] = 2.0 * lo[1] - a[i, 1, k]
                a[i, ny + 1, k] = 2.0 * hi[1] - a[i, ny, k]
    c = codes[0]
    for j in range(0, ny + 2):
        for k in range(0, nz + 2):
            if do_xlo:
                if c == 0:
                    a[0, j, k] = a[nx, j, k]
                elif c == 1:
                    a[0, j, k] = a[1, j, k]
                else:
                    a[0, j, k] = 2.0 * lo[0] - a[1, j, k]
            if do_xhi:
                if c == 0:
                    a[nx + 1, j, k] = a[1, j, k]
                elif c == 1:
                    a[nx + 1, j, k] = a[nx, j, k]
                else:
                    a[nx + 1, j, k] = 2.0 * hi[0] - a[nx, j, k]


class Grid:
    """A uniform grid: shape, spacing, boundary conditions and padded-array helpers.

    Parameters
    ----------
    shape : 2 or 3 cell counts (x, y(, z))
    spacing : cell size (units as the model documents)
    boundary : {"x": bc, "y": bc, "z": bc}
    fixed_values : {"x": (low, high), ...} face values where bc == "fixed"
    """

    def __init__(self, shape, spacing=1.0, boundary=None, fixed_values=None, comm=None):
        from ..parallel.comm import SerialComm
        from ..parallel.slab import Slab

        shape = tuple(int(n) for n in shape)
        self.ndim = len(shape)
        self.global_shape = shape if self.ndim == 3 else shape + (1,)
        self.spacing = float(spacing)
        boundary = boundary or {}
        if isinstance(boundary, str):
            boundary = {ax: boundary for ax in AXES}
        self.boundary = {ax: boundary.get(ax, "periodic") for ax in AXES}
        if self.ndim == 2:
            self.boundary["z"] = "periodic"
        self.codes = np.array([BC_CODES[self.boundary[ax]] for ax in AXES], dtype=np.int64)
        fixed_values = fixed_values or {}
        self.lo = np.array([float(fixed_values.get(ax, (0.0, 0.0))[0]) for ax in AXES])
        self.hi = np.array([float(fixed_values.get(ax, (0.0, 0.0))[1]) for ax in AXES])
        # this rank's slab along x (the whole axis when serial)
        self.comm = comm if comm is not None else SerialComm()
        self.slab = Slab(self.comm, self.global_shape[0], self.boundary["x"] == "periodic") if self.comm.size > 1 else None
        nx = self.slab.nx if self.slab else self.global_shape[0]
        self.i0 = self.slab.i0 if self.slab else 0
        self.shape = (nx,) + self.global_shape[1:]
        self._do_xlo = self.slab is None or self.slab.lo is None
        self._do_xhi = self.slab is None or self.slab.hi is None

    @classmethod
    def from_config(cls, cfg: GridConfig, comm=None) -> "Grid":
        """The grid of a ``[grid]`` section; distributed over ``comm`` (default: the run's)."""
        if comm is None:
            from ..parallel.comm import get_comm

            comm = get_comm()
        return cls(cfg.shape, cfg.spacing, cfg.boundary_per_axis(), {k: tuple(v) for k, v in cfg.fixed_values.items()},
                   comm=comm)

    @property
    def distributed(self) -> bool:
        return self.slab is not None

    # --- sizes ---------------------------------------------------------------------
    @property
    def n_cells(self) -> int:
        """Cells of this rank (all cells when serial)."""
        return int(np.prod(self.shape))

    @property
    def n_cells_global(self) -> int:
        return int(np.prod(self.global_shape))

    @property
    def padded_shape(self) -> tuple[int, int, int]:
        return tuple(n + 2 for n in self.shape)

    @property
    def cell_volume(self) -> float:
        return self.spacing ** self.ndim

    def check_memory(self, n_fields: int, key: str = "grid.shape") -> None:
        """CaseError if ``n_fields`` padded float64 fields of every rank on this machine do
        not fit in its memory (ranks are assumed to share one node: a safe bound)."""
        nbytes = n_fields * 8 * int(np.prod(self.padded_shape)) * self.comm.size
        check_memory(nbytes, key, "reduce grid.shape or spread the ranks over more nodes")

    # --- arrays --------------------------------------------------------------------
    def zeros(self, dtype=np.float64) -> np.ndarray:
        return np.zeros(self.padded_shape, dtype=dtype)

    def interior(self, a: np.ndarray) -> np.ndarray:
        """View of the interior cells, shape ``(nx, ny)`` in 2D or ``(nx, ny, nz)``."""
        v = a[1:-1, 1:-1, 1:-1]
        return v[:, :, 0] if self.ndim == 2 else v

    def from_interior(self, values, dtype=np.float64) -> np.ndarray:
        """A padded array whose interior is ``values`` (ghosts filled)."""
        a = self.zeros(dtype)
        v = np.asarray(values, dtype=dtype)
        if self.ndim == 2 and v.ndim == 2:
            v = v[:, :, None]
        a[1:-1, 1:-1, 1:-1] = v
        if dtype == np.float64:
            self.fill(a)
        return a

    def fill_begin(self, a: np.ndarray, codes=None, lo=None, hi=None) -> list:
        """Fill the local ghosts of ``a`` and post the halo exchange; finish with
        :meth:`fill_end`. Between the two, a kernel may update planes 2..nx-1."""
        fill_ghosts(a, self.codes if codes is None else codes, self.lo if lo is None else lo,
                    self.hi if hi is None else hi, self._do_xlo, self._do_xhi)
        return self.slab.exchange_begin(a) if self.slab else []

    def exchange_begin(self, a: np.ndarray) -> list:
        """Post the halo exchange of ``a`` only (no boundary fill: models that keep constant
        ghosts, as martensite's φ = 0 / id −1); finish with :meth:`fill_end`."""
        return self.slab.exchange_begin(a) if self.slab else []

    def exchange(self, *arrays: np.ndarray) -> None:
        """Halo exchange of ``arrays`` (blocking; nothing when serial)."""
        if self.slab:
            self.fill_end([r for a in arrays for r in self.slab.exchange_begin(a)])

    def owner(self, i_global: int) -> int:
        """Rank owning global interior x-plane ``i_global`` (0-based; 0 when serial)."""
        if not self.slab:
            return 0
        for r, (start, cnt) in enumerate(self.slab.parts):
            if start <= i_global < start + cnt:
                return r
        raise IndexError(f"x-plane {i_global} outside the grid")

    def fill_end(self, reqs: list) -> None:
        if self.slab:
            self.slab.exchange_end(reqs)

    def fill(self, a: np.ndarray, codes=None, lo=None, hi=None) -> None:
        """Fill ghosts of ``a`` with the grid's boundary conditions (or those given),
        halos from the neighbouring ranks included."""
        self.fill_end(self.fill_begin(a, codes, lo, hi))

    def centres(self) -> list[np.ndarray]:
        """Cell-centre coordinates of this rank's cells along each of the ``ndim`` axes."""
        starts = [self.i0, 0, 0]
        # (global index + ½)·Δx, so a distributed run has the same coordinates to the bit
        return [(np.arange(n) + (s + 0.5)) * self.spacing for n, s in zip(self.shape[: self.ndim], starts)]

    def gather(self, local: np.ndarray):
        """The global interior array on rank 0 (None on other ranks); ``local`` itself
        when serial."""
        return self.slab.gather(local) if self.slab else local

    def scatter(self, global_interior: np.ndarray) -> np.ndarray:
        """This rank's part of a global interior array."""
        return self.slab.scatter(global_interior) if self.slab else global_interior

    def stable_dt_diffusion(self, diffusivity: float) -> float:
        """Explicit-Euler limit dx²/(2 d D) of ∂u/∂t = D ∇²u on this grid."""
        return self.spacing**2 / (2 * self.ndim * diffusivity)


def require_bc(grid: Grid, allowed: set[str], model: str) -> None:
    """CaseError if the grid uses a boundary condition the model cannot honour."""
    for ax in AXES[: grid.ndim]:
        if grid.boundary[ax] not in allowed:
            raise CaseError(
                f"grid.boundary.{ax} = {grid.boundary[ax]!r}: not supported by {model}; use one of {sorted(allowed)}"
            )
