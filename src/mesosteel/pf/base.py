"""Shared plumbing of grid models: padded fields ↔ frames, checkpoints and checks."""
from __future__ import annotations

import contextlib

import numba
import numpy as np

from ..errors import ModelRangeError
from ..model import GridFrame, Model
from .grid import Grid


#: below this many cells a kernel runs on one thread: a parallel launch costs more than it
#: saves (measured on the 2-core VM: 200x200 Cahn-Hilliard ran 15x faster on one thread
#: than on two while the machine was loaded; see docs/performance.md)
PARALLEL_MIN_CELLS = 1 << 17


@contextlib.contextmanager
def kernel_threads(n_cells: int):
    """Run the enclosed Numba kernels on all threads, or on one for small grids."""
    old = numba.get_num_threads()
    numba.set_num_threads(old if n_cells >= PARALLEL_MIN_CELLS else 1)
    try:
        yield
    finally:
        numba.set_num_threads(old)


class GridModel(Model):
    """A model whose state is a dict ``self.fields`` of padded arrays on ``self.grid``.

    Subclasses fill ``self.fields`` (name → padded array) and implement :meth:`advance`;
    this class gives frames, checkpoints and the NaN/Inf check. ``output_fields`` names
    the fields written at each output (default: all).
    """

    grid: Grid
    fields: dict[str, np.ndarray]
    output_fields: tuple[str, ...] | None = None
    length_unit = "grid"
    field_units: dict[str, str] = {}

    @property
    def n_updates(self) -> int:
        return self.grid.n_cells

    def frame(self) -> GridFrame:
        names = self.output_fields or tuple(self.fields)
        g = self.grid
        return GridFrame(
            fields={n: np.array(g.interior(self.fields[n])) for n in names},
            spacing=(g.spacing,) * g.ndim,
            length_unit=self.length_unit,
            units=dict(self.field_units),
        )

    def state_arrays(self) -> dict[str, np.ndarray]:
        return dict(self.fields)

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        for name in self.fields:
            a = arrays[name]
            if a.shape != self.fields[name].shape:
                raise ValueError(f"checkpoint field {name} has shape {a.shape}, expected {self.fields[name].shape}")
            self.fields[name][...] = a

    def check(self) -> None:
        """NaN/Inf anywhere in the interior: report the field, the cell (0-based) and step."""
        for name, a in self.fields.items():
            v = self.grid.interior(a)
            if v.dtype.kind != "f":
                continue
            bad = ~np.isfinite(v)
            if bad.any():
                idx = np.unravel_index(int(np.argmax(bad)), v.shape)
                raise ModelRangeError(name, idx, self.step, value=float(v[idx]))
