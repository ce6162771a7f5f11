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
def fill_ghosts(a, codes, lo, hi):
    """Fill the ghost layers of padded array ``a`` (nx+2, ny+2, nz+2) in place.

    ``codes[axis]``: 0 periodic, 1 noflux, 2 fixed; ``lo``/``hi``: face values for fixed.
    Axes are filled in order x, y, z over the already-filled range, so edges and corners
    are consistent for 27-point stencils.
    """
    nx = a.shape[0] - 2
    ny = a.shape[1] - 2
    nz = a.shape[2] - 2
    # x faces (interior j, k)
    for j in range(1, ny + 1):
        for k in range(1, nz + 1):
            c = codes[0]
            if c == 0:
                a[0, j, k] = a[nx, j, k]
                a[nx + 1, j, k] = a[1, j, k]
            elif c == 1:
                a[0, j, k] = a[1, j, k]
                a[nx + 1, j, k] = a[nx, j, k]
            else:
                a[0, j, k] = 2.0 * lo[0] - a[1, j, k]
                a[nx + 1, j, k] = 2.0 * hi[0] - a[nx, j, k]
    # y faces (all i, interior k)
    for i in range(0, nx + 2):
        for k in range(1, nz + 1):
            c = codes[1]
            if c == 0:
                a[i, 0, k] = a[i, ny, k]
                a[i, ny + 1, k] = a[i, 1, k]
            elif c == 1:
                a[i, 0, k] = a[i, 1, k]
                a[i, ny + 1, k] = a[i, ny, k]
            else:
                a[i, 0, k] = 2.0 * lo[1] - a[i, 1, k]
                a[i, ny + 1, k] = 2.0 * hi[1] - a[i, ny, k]
    # z faces (all i, j)
    for i in range(0, nx + 2):
        for j in range(0, ny + 2):
            c = codes[2]
            if c == 0:
                a[i, j, 0] = a[i, j, nz]
                a[i, j, nz + 1] = a[i, j, 1]
            elif c == 1:
                a[i, j, 0] = a[i, j, 1]
                a[i, j, nz + 1] = a[i, j, nz]
            else:
                a[i, j, 0] = 2.0 * lo[2] - a[i, j, 1]
                a[i, j, nz + 1] = 2.0 * hi[2] - a[i, j, nz]


class Grid:
    """A uniform grid: shape, spacing, boundary conditions and padded-array helpers.

    Parameters
    ----------
    shape : 2 or 3 cell counts (x, y(, z))
    spacing : cell size (units as the model documents)
    boundary : {"x": bc, "y": bc, "z": bc}
    fixed_values : {"x": (low, high), ...} face values where bc == "fixed"
    """

    def __init__(self, shape, spacing=1.0, boundary=None, fixed_values=None):
        shape = tuple(int(n) for n in shape)
        self.ndim = len(shape)
        self.shape = shape if self.ndim == 3 else shape + (1,)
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

    @classmethod
    def from_config(cls, cfg: GridConfig) -> "Grid":
        return cls(cfg.shape, cfg.spacing, cfg.boundary_per_axis(), {k: tuple(v) for k, v in cfg.fixed_values.items()})

    # --- sizes ---------------------------------------------------------------------
    @property
    def n_cells(self) -> int:
        return int(np.prod(self.shape))

    @property
    def padded_shape(self) -> tuple[int, int, int]:
        return tuple(n + 2 for n in self.shape)

    @property
    def cell_volume(self) -> float:
        return self.spacing ** self.ndim

    def check_memory(self, n_fields: int, key: str = "grid.shape") -> None:
        """CaseError if ``n_fields`` padded float64 fields do not fit in memory."""
        nbytes = n_fields * 8 * int(np.prod(self.padded_shape))
        check_memory(nbytes, key, "reduce grid.shape or use more ranks (mpiexec)")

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

    def fill(self, a: np.ndarray, codes=None, lo=None, hi=None) -> None:
        """Fill ghosts of ``a`` with the grid's boundary conditions (or those given)."""
        fill_ghosts(a, self.codes if codes is None else codes, self.lo if lo is None else lo,
                    self.hi if hi is None else hi)

    def centres(self) -> list[np.ndarray]:
        """Cell-centre coordinates along each of the ``ndim`` axes."""
        return [(np.arange(n) + 0.5) * self.spacing for n in self.shape[: self.ndim]]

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
