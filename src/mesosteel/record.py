"""The run's record: the time series that models report at their own record steps.

The driver writes ``diagnostics.csv`` at output times; a model may also report rows more
often (fractions and sub-unit counts every ``analysis.record_every`` steps, energies and the
surge front every ``sph.record_every`` steps, probe readings, rigid-body states). Those rows
go into the :class:`Record` that every model carries beside its :class:`~mesosteel.clock.Clock`
(``model.record``): the model declares a series once (its columns) and adds rows; the driver
stores the whole record in every checkpoint and restores it on a restart, so a continued run
has the same rows, bit for bit, as an uninterrupted one. Analysis (``tables()``,
``summary()``, tests, scripts) reads the series back with :meth:`Record.table` or
:meth:`Record.array`.

Checkpoint layout: one float64 dataset ``record.<series>`` of shape (rows, columns) per
series (``record.<part>.<series>`` for the parts of a composed model). Checkpoints written
before the record existed kept each series among the model's own arrays; a series declared
with ``legacy=`` is read from there when its ``record.`` dataset is absent.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

PREFIX = "record."


class Series:
    """One series: named columns and rows of numbers (``ints`` are integer columns)."""

    __slots__ = ("columns", "ints", "rows", "legacy")

    def __init__(self, columns: Sequence[str], ints: Iterable[str], legacy: tuple[str, str] | None):
        self.columns = tuple(columns)
        self.ints = frozenset(ints)
        self.rows: list[list[float]] = []
        self.legacy = legacy


class Record:
    """Named series of rows (see the module docstring)."""

    def __init__(self):
        self._series: dict[str, Series] = {}
        self._parts: dict[str, Record] = {}

    # --- what a model calls -----------------------------------------------------------
    def declare(self, name: str, columns: Sequence[str], *, ints: Iterable[str] = ("step",),
                legacy: tuple[str, str] | None = None) -> None:
        """Declare series ``name`` with ``columns`` (its rows are emptied). ``legacy =
        (array name, "rows" | "columns")`` names where checkpoints from before the record
        kept it: an array of one row per entry, or one row per column."""
        self._series[name] = Series(columns, ints, legacy)

    def add(self, name: str, row: Sequence[float]) -> None:
        """Append one row (one value per column, in the declared order)."""
        s = self._series[name]
        if len(row) != len(s.columns):
            raise ValueError(f"record {name}: a row of {len(row)} values for {len(s.columns)} columns")
        s.rows.append([float(v) for v in row])

    def attach(self, prefix: str, part: Record) -> None:
        """Keep the record of a part of a composed model (saved as ``record.<prefix>.*``)."""
        self._parts[prefix] = part

    # --- what analysis reads ------------------------------------------------------------
    def __contains__(self, name: str) -> bool:
        return name in self._series

    def n_rows(self, name: str) -> int:
        return len(self._series[name].rows)

    def row(self, name: str, i: int = -1) -> dict[str, float]:
        """Row ``i`` (default the last) as ``{column: value}``."""
        s = self._series[name]
        return dict(zip(s.columns, s.rows[i]))

    def array(self, name: str) -> np.ndarray:
        """The rows as a float64 array of shape (rows, columns)."""
        s = self._series[name]
        return np.array(s.rows, dtype=np.float64).reshape(-1, len(s.columns))

    def table(self, name: str) -> dict[str, np.ndarray]:
        """The series as columns (integer columns as int64), ready for a CSV table."""
        s, a = self._series[name], self.array(name)
        return {c: a[:, k].astype(np.int64) if c in s.ints else a[:, k] for k, c in enumerate(s.columns)}

    # --- what the driver calls ----------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        """Every series (and part's series) as checkpoint arrays ``record.<name>``."""
        out = {PREFIX + name: self.array(name) for name in self._series}
        for prefix, part in self._parts.items():
            out.update({PREFIX + prefix + "." + k[len(PREFIX):]: v for k, v in part.arrays().items()})
        return out

    def load(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore the rows of every declared series from checkpoint ``arrays``: its
        ``record.<name>`` array, else its legacy array; a series found in neither is left
        empty. A ValueError if a stored series has the wrong number of columns."""
        for name, s in self._series.items():
            a = arrays.get(PREFIX + name)
            if a is None and s.legacy is not None and s.legacy[0] in arrays:
                a = np.asarray(arrays[s.legacy[0]], dtype=np.float64)
                a = a.T if s.legacy[1] == "columns" else a
            if a is None:
                s.rows = []
                continue
            a = np.asarray(a, dtype=np.float64)
            if a.size == 0:
                a = a.reshape(0, len(s.columns))
            if a.ndim != 2 or a.shape[1] != len(s.columns):
                raise ValueError(f"checkpoint record {name} has shape {a.shape}, expected (rows, {len(s.columns)})")
            s.rows = [[float(v) for v in r] for r in a]
        for prefix, part in self._parts.items():  # a part's arrays are saved as <prefix>.<name>
            own, sub = prefix + ".", PREFIX + prefix + "."
            part.load({**{k[len(own):]: v for k, v in arrays.items() if k.startswith(own)},
                       **{PREFIX + k[len(sub):]: v for k, v in arrays.items() if k.startswith(sub)}})


def without_record(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Checkpoint ``arrays`` less the record's (``record.*``): the model's own."""
    return {k: v for k, v in arrays.items() if not k.startswith(PREFIX)}
