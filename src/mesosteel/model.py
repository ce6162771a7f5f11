"""The contract between a model and the driver.

A model owns its state (NumPy arrays) and its kernels; the driver owns the time loop, the
schedule, checkpoints and the writers. A model never writes files: it hands the driver a
:class:`GridFrame` or :class:`ParticleFrame` to write, scalar ``diagnostics()`` for the
time series, ``tables()`` for CSV output and ``summary()`` for ``summary.json``.

Standard names (shared by every model, used as HDF5 dataset / XDMF attribute names):
grid fields ``phi``, ``c`` (carbon, mole fraction), ``T`` (K), ``grain_id``,
``driving_force`` (J/m^3); particle attributes ``mass``, ``density``, ``pressure``,
``velocity``, ``temperature``, ``internal_energy``, ``entropy``, ``fluid_type``.
"""
from __future__ import annotations

import contextlib
import json
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .clock import Clock
from .config import CaseBase
from .errors import CaseError, ModelRangeError
from .record import Record, without_record


@dataclass
class GridFrame:
    """Fields on a uniform grid, to be written at one output time.

    ``fields`` maps a name to an array of the grid's shape, indexed ``[i, j(, k)]`` with
    ``i`` along x. ``spacing`` and ``origin`` are in ``length_unit`` (``"m"``, or
    ``"grid"`` for dimensionless models).
    """

    fields: dict[str, np.ndarray]
    spacing: tuple[float, ...]
    origin: tuple[float, ...] | None = None
    length_unit: str = "m"
    units: dict[str, str] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, ...]:
        return next(iter(self.fields.values())).shape


@dataclass
class ParticleFrame:
    """Particles at one output time: ``positions`` of shape (N, d) and attributes of shape
    (N,) or (N, d). Wall and virtual particles, if written, carry ``fluid_type = -1``."""

    positions: np.ndarray
    attributes: dict[str, np.ndarray]
    length_unit: str = "m"
    units: dict[str, str] = field(default_factory=dict)


class Model(ABC):
    """Base class of every model run by the driver.

    Subclasses set ``Config`` (their case schema), build their state in ``__init__``
    (validating shapes, stability and memory there, raising :class:`CaseError`), and
    implement :meth:`take_step` (one step; the clock counts it), :meth:`frame`, :meth:`state_arrays` and
    :meth:`load_state_arrays`.
    """

    Config: ClassVar[type[CaseBase]]
    #: whether the model runs distributed over MPI ranks (see mesosteel.parallel)
    distributed: ClassVar[bool] = False
    #: why a model that does not run distributed cannot (named in the one-line error)
    serial_reason: ClassVar[str] = ""

    #: the time is ``step × dt`` (a model with a fixed step: no accumulated rounding)
    #: rather than the sum of the steps
    time_from_steps: ClassVar[bool] = False

    def __init__(self, case: CaseBase):
        self.case = case
        self.clock = Clock()     # steps taken and model time: advanced by Clock.run only
        self.record = Record()   # the series the model reports; saved and restored by the driver
        self.rng = np.random.default_rng(case.run.seed)

    @property
    def step(self) -> int:
        """Steps taken (the clock's; setting it sets the clock, as a restart does)."""
        return self.clock.step

    @step.setter
    def step(self, value: int) -> None:
        self.clock.set(step=value)

    @property
    def time(self) -> float:
        """Model time (s for SI models, model units otherwise; the clock's)."""
        return self.clock.time

    @time.setter
    def time(self, value: float) -> None:
        self.clock.set(time=value)

    # --- required ------------------------------------------------------------------
    dt: float
    #: cell or particle updates per step (for updates_per_s)
    n_updates: int

    def advance(self, nsteps: int) -> None:
        """Take ``nsteps`` time steps (fewer if the model finishes): :meth:`Clock.run
        <mesosteel.clock.Clock.run>`, which calls :meth:`next_dt`, :meth:`take_step` and
        :meth:`stepped` per step and advances ``step`` and ``time``."""
        self.clock.run(self, nsteps)

    def take_step(self, dt: float) -> None:
        """Compute one step of ``dt`` from the state at ``self.time`` (the clock still
        shows the start of the step; :attr:`Clock.current_step
        <mesosteel.clock.Clock.current_step>` is the step being computed). Every model
        implements it, except one made of other models (``couple``), whose ``advance``
        advances its parts and shares the clock of one of them."""
        raise NotImplementedError(f"{type(self).__name__} does not take single steps")

    def next_dt(self) -> float:
        """The size of the next step (default: the fixed ``self.dt``)."""
        return self.dt

    def stepped(self) -> None:
        """After each step, with the clock advanced (records, end-of-step bookkeeping)."""

    def stepping(self):
        """Context around a batch of steps (thread count, halo fills); default none."""
        return contextlib.nullcontext()

    @property
    def stop_time(self) -> float | None:
        """A time the model stops at (the step reaching it is shortened to land on it)."""
        return None

    @abstractmethod
    def frame(self) -> GridFrame | ParticleFrame | list:
        """What to write at an output time: one frame, or a list of frames of different
        kinds (a grid and particles: written as ``fields/`` and ``particles/``, each with
        its ``.xdmf``)."""

    @abstractmethod
    def state_arrays(self) -> dict[str, np.ndarray]:
        """Every array needed to continue bit-for-bit (RNG, step, time and the
        :attr:`record` are saved by the driver)."""

    @abstractmethod
    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore the arrays returned by :meth:`state_arrays`."""

    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        """What a checkpoint stores for the model: :meth:`state_arrays` (collective) and
        the :attr:`record`'s series (``record.*``)."""
        return {**self.state_arrays(), **self.record.arrays()}

    def restore_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`checkpoint_arrays` returned (or a checkpoint written before
        the record, whose series are among the model's arrays)."""
        self.load_state_arrays(without_record(arrays))
        self.record.load(arrays)

    # --- optional ------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """True when the model has reached its own end (an end time, a converged state)
        before ``run.steps``: the driver then writes the final output and stops."""
        return False

    def diagnostics(self) -> dict[str, float]:
        """Cheap scalar diagnostics recorded at each output (free energy, fractions...)."""
        return {}

    def summary(self) -> dict:
        """Key figures of the run for ``summary.json`` (model-specific keys)."""
        return {}

    def tables(self) -> dict[str, dict[str, np.ndarray]]:
        """Tables (name → columns) written as CSV at the end of the run."""
        return {}

    def check(self) -> None:
        """Raise :class:`ModelRangeError` if the state left the valid range.

        The default checks that every state array is finite and names the first bad
        cell/particle.
        """
        for name, arr in self.state_arrays().items():
            a = np.asarray(arr)
            if a.dtype.kind != "f":
                continue
            bad = ~np.isfinite(a)
            if bad.any():
                idx = np.unravel_index(int(np.argmax(bad)), a.shape)
                raise ModelRangeError(name, idx, self.step, value=float(a[idx]))

    # --- helpers used by the driver --------------------------------------------------
    def rng_state(self) -> str:
        return json.dumps(self.rng.bit_generator.state)

    def set_rng_state(self, text: str) -> None:
        self.rng.bit_generator.state = json.loads(text)


def choose_dt(requested: float | None, limit: float, safety: float, key: str = "run.dt", what: str = "") -> float:
    """Time step from the explicit stability ``limit``: ``safety*limit`` if none was
    requested; an error naming the limit if the requested one exceeds it."""
    if requested is None:
        return safety * limit
    if requested > limit:
        raise CaseError(
            f"{key} = {requested:g} exceeds the explicit stability limit {limit:.6g}{(' of ' + what) if what else ''}; "
            f"set {key} <= {limit:.6g} or remove it to use {safety:g} x the limit"
        )
    return requested


def load_float_arrays(obj, arrays: dict, names) -> None:
    """Set ``obj.<name>`` from checkpoint ``arrays`` for each of ``names`` (contiguous
    float64), checking each shape against the current attribute; a mismatch is a CaseError
    naming the array."""
    from .errors import CaseError

    for k in names:
        a = np.asarray(arrays[k])
        if a.shape != getattr(obj, k).shape:
            raise CaseError(f"checkpoint array {k} has shape {a.shape}, expected {getattr(obj, k).shape}")
        setattr(obj, k, np.ascontiguousarray(a, dtype=np.float64))


def available_memory_bytes() -> int:
    """MemAvailable from /proc/meminfo (Linux), else physical memory."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    import os

    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def check_memory(nbytes: int, key: str, fix: str) -> None:
    """Raise CaseError if ``nbytes`` does not fit in 80% of the available memory."""
    avail = available_memory_bytes()
    if nbytes > 0.8 * avail:
        raise CaseError(
            f"{key}: the state needs {nbytes / 2**30:.1f} GiB but only {avail / 2**30:.1f} GiB of memory is available; {fix}"
        )


@contextlib.contextmanager
def numba_threads(n: int):
    """Run the enclosed Numba kernels on ``n`` threads (at most the configured number),
    then restore the previous setting."""
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(old)
