"""The driver: one time loop for every model.

It owns the schedule (outputs, checkpoints, range checks), the run directory, signals,
the progress bar and the log; the model owns the physics. Data flow::

    case file ──load_case──▶ config ──Model(config)──▶ state + kernels
        ──advance/check──▶ frames, diagnostics ──io──▶ DIR/

Restart (``--restart DIR``) reads ``DIR/case.toml`` and the newest checkpoint and continues
with the same schedule, so the result is bit-for-bit that of an uninterrupted run.

Distributed runs (mpiexec): every rank runs this loop and the model's collective calls
(``frame``, ``state_arrays``, ``diagnostics``, ``check``); only rank 0 writes files, logs
and shows progress; the stop flag of a signal is agreed by a reduction each chunk.
"""
from __future__ import annotations

import contextlib
import csv
import errno
import io as _io
import json
import logging
import math
import signal
import threading
import time as _time
from pathlib import Path

import numpy as np

from ._version import __version__
from .config import CaseBase, apply_overrides, dump_case, load_case, read_toml
from .errors import (CaseError, CheckpointError, Interrupted, MesosteelError, ModelRangeError, OutputError,
                     WriteError)
from .io import rundir
from .io.atomic import atomic_write_text
from .io.checkpoint import latest_checkpoint, read_checkpoint, write_checkpoint
from .io.frames import frame_kind, write_frame, write_xdmf
from .io.preview import plot_diagnostics, write_previews
from .model import Model
from .parallel.comm import get_comm, mpi_max
from .registry import get_model_class

log = logging.getLogger("mesosteel")


# --------------------------------------------------------------------------------------
# run directory

def _prepare_out(out: Path, force: bool, comm) -> None:
    """Create DIR on rank 0 (the same error on every rank if it cannot be used)."""
    err = None
    if comm.rank == 0:
        try:
            _prepare_out_root(out, force)
        except OutputError as exc:
            err = str(exc)
    err = comm.bcast(err, root=0)
    if err:
        raise OutputError(err)


def _prepare_out_root(out: Path, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out}: is a file, not a folder; choose a folder for the run")
    if out.exists() and any(out.iterdir()):
        if not force:
            raise OutputError(
                f"{out}: output directory exists and is not empty; use --force to replace it "
                f"or --restart {out} to continue it"
            )
        rundir.clear(out)  # only a marked run directory holding only run outputs
    try:
        out.mkdir(parents=True, exist_ok=True)
        rundir.mark(out)
    except OSError as exc:
        raise OutputError(f"--out {out}: cannot create the run directory ({exc.strerror or exc}); "
                          "choose a writable folder") from None


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        return
    keys = list(rows[0])
    for r in rows[1:]:
        keys += [k for k in r if k not in keys]
    buf = _io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    for r in rows:
        w.writerow(r)
    atomic_write_text(path, buf.getvalue())


def write_table(path: Path, columns: dict[str, np.ndarray]) -> None:
    n = max((len(np.atleast_1d(v)) for v in columns.values()), default=0)
    rows = [{k: (np.atleast_1d(v)[i].item() if i < len(np.atleast_1d(v)) else "") for k, v in columns.items()} for i in range(n)]
    _write_csv(path, rows)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else str(v)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


# --------------------------------------------------------------------------------------
# progress and logging

#: what the bar says until the first chunk of steps is done (Numba compiles then)
_FIRST_STEPS = "first steps: compiling kernels on a first run (cached for later runs)…"


class _Progress:
    """A rich progress bar with steps/s and ETA (silent when disabled). Until the first
    update it says that kernels may be compiling; the rate then counts from there."""

    def __init__(self, enabled: bool, total: int, start: int, label: str):
        self.enabled = enabled
        self._p = None
        self._label = label
        if enabled:
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            self._p = Progress(
                SpinnerColumn(), TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                TextColumn("{task.fields[rate]} steps/s"), TimeElapsedColumn(),
                TextColumn("ETA"), TimeRemainingColumn(), console=_console(),
            )
            self._p.start()
            self._task = self._p.add_task(f"{label}: {_FIRST_STEPS}", total=total, completed=start, rate="-")
        self._t0 = _time.perf_counter()
        self._s0 = start
        self._first = True

    def update(self, step: int) -> None:
        if self._p is None:
            return
        if self._first:  # compilation is over: the rate counts from here
            self._first = False
            self._p.update(self._task, completed=step, description=self._label)
            self._t0, self._s0 = _time.perf_counter(), step
            return
        dt = _time.perf_counter() - self._t0
        rate = (step - self._s0) / dt if dt > 0 else 0.0
        self._p.update(self._task, completed=step, rate=f"{rate:,.1f}")

    def close(self) -> None:
        if self._p is not None:
            self._p.stop()


def _console():
    from rich.console import Console

    return Console(stderr=True)


@contextlib.contextmanager
def _preparing(enabled: bool, what: str):
    """A spinner on stderr while the model is built (its set-up kernels may compile)."""
    if not enabled:
        yield
        return
    with _console().status(f"{what}: building the model (kernels compile on a first run, then are cached)…"):
        yield


@contextlib.contextmanager
def _logging(out: Path, console: bool, root: bool = True):
    if not root:
        yield
        return
    log.setLevel(logging.INFO)
    handlers = [logging.FileHandler(out / "run.log")]
    handlers[0].setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    if console:
        from rich.logging import RichHandler

        handlers.append(RichHandler(show_path=False, show_time=False))
    for h in handlers:
        log.addHandler(h)
    try:
        yield
    finally:
        for h in handlers:
            log.removeHandler(h)
            h.close()


@contextlib.contextmanager
def _signals(flag: dict):
    """SIGINT/SIGTERM set ``flag["signal"]``; the loop checkpoints and stops."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        flag["signal"] = signum

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


# --------------------------------------------------------------------------------------
# the loop

class Run:
    """One run of a model in a run directory (new or restarted)."""

    def __init__(self, case: CaseBase, out: Path, model: Model, history: dict | None = None):
        self.case = case
        self.out = out
        self.model = model
        self.comm = get_comm()
        self.root = self.comm.rank == 0
        self.kinds: list[str] | None = None
        h = history or {}
        self.diag_rows: list[dict] = h.get("diagnostics", [])
        self.entries: list[list] = h.get("entries", [])
        self.wall_before = float(h.get("wall_time_s", 0.0))
        self.stepping_before = float(h.get("stepping_s", 0.0))
        self.steps_before = int(h.get("steps_timed", 0))
        self.stepping = 0.0
        self.steps_timed = 0
        self.t_start = _time.perf_counter()

    # outputs -------------------------------------------------------------------------
    def output(self, previews: bool) -> None:
        m = self.model
        frame = m.frame()  # collective: gathered on rank 0
        # a model may hand several frames (a grid and particles, for coupled models)
        frames = list(frame) if isinstance(frame, (list, tuple)) else [frame]
        row = {"step": m.step, "time": float(m.time)}
        row.update({k: float(v) for k, v in m.diagnostics().items()})  # collective
        self.diag_rows = [r for r in self.diag_rows if r["step"] < m.step] + [row]
        self.kinds = self.kinds or self.comm.bcast([frame_kind(f) for f in frames] if self.root else None, root=0)
        rels = [f"{k}/{k}_{m.step:08d}.h5" for k in self.kinds]
        self.entries = [e for e in self.entries if e[0] < m.step] + [[m.step, float(m.time), r] for r in rels]
        if not self.root:
            return
        for kind, rel, fr in zip(self.kinds, rels, frames):
            write_frame(self.out / rel, fr, m.step, m.time)
            write_xdmf(self.out / f"{kind}.xdmf", [tuple(e) for e in self.entries if e[2].startswith(kind + "/")])
        _write_csv(self.out / "diagnostics.csv", self.diag_rows)
        if previews:
            for fr in frames:
                write_previews(self.out / "previews", fr, m.step, m.time, getattr(m, "time_unit", ""))

    def history(self) -> dict:
        return {
            "diagnostics": self.diag_rows, "entries": self.entries,
            "wall_time_s": self.wall_before + (_time.perf_counter() - self.t_start),
            "stepping_s": self.stepping_before + self.stepping, "steps_timed": self.steps_before + self.steps_timed,
        }

    def checkpoint(self) -> None:
        m = self.model
        meta = {
            "model": m.case.model, "step": m.step, "time": m.time, "dt": m.dt, "rng": m.rng_state(),
            "history": self.history(), "version": __version__, "ranks": self.comm.size,
        }
        arrays = m.checkpoint_arrays()  # collective: global arrays on rank 0, and the record
        if self.root:
            write_checkpoint(self.out / "checkpoints", m.step, arrays, meta, keep=self.case.run.keep_checkpoints)

    def summary(self, status: str) -> dict:
        m = self.model
        h = self.history()
        rate = m.n_updates * h["steps_timed"] / h["stepping_s"] if h["stepping_s"] > 0 else 0.0
        s = {
            "model": m.case.model, "case": self.case.name, "description": self.case.description,
            **self._size(), "status": status, "steps": m.step, "time": m.time, "dt": m.dt,
            "time_unit": getattr(m, "time_unit", ""),
            "wall_time_s": h["wall_time_s"], "updates_per_s": rate, "updates_per_step": m.n_updates,
            "diagnostics": self.diag_rows[-1] if self.diag_rows else {},
            "mesosteel_version": __version__, "out": str(self.out),
        }
        try:
            s.update(m.summary())  # collective where it reduces
        except MesosteelError:
            raise
        except Exception as exc:  # a summary must not hide the run's own outcome
            s["summary_error"] = repr(exc)
        s["ranks"] = self.comm.size
        if self.root:
            atomic_write_text(self.out / "summary.json", json.dumps(_jsonable(s), indent=2) + "\n")
        return s

    def _size(self) -> dict:
        """What was actually run: the grid shape (after every override) and the particles."""
        out = {}
        grid = getattr(self.case, "grid", None)
        if grid is not None and getattr(grid, "shape", None) is not None:
            out["grid_shape"] = [int(n) for n in grid.shape]
        pos = getattr(self.model, "pos", None)
        if isinstance(pos, np.ndarray):
            out["particles"] = int(pos.shape[0])
        return out

    def finish(self, status: str) -> dict:
        s = self.summary(status)
        try:
            tables = self.model.tables()
        except Exception as exc:  # noqa: BLE001 - a failed state may have no tables; its error goes first
            if not status.startswith("failed"):
                raise
            log.warning("tables of the failed state not written (%s: %s)", type(exc).__name__, exc)
            tables = {}
        if self.root:
            if self.diag_rows and len(self.diag_rows) > 1:
                plot_diagnostics(self.out / "previews" / "diagnostics.png", self.diag_rows)
            for name, cols in tables.items():
                write_table(self.out / f"{name}.csv", cols)
        return s

    def _write_failed(self, exc: OSError) -> WriteError:
        """The error for an output the file system refused (disk full, quota, permissions);
        records it in run.log and summary.json where they can still be written."""
        why = exc.strerror or str(exc)
        if exc.errno == errno.ENOSPC or "No space left" in str(exc):
            why = "no space left on the device"
        err = WriteError(f"step {self.model.step}: writing the outputs in {self.out} failed ({why}); what was written "
                         f"is kept: free space (or fix the folder) and continue with `mesosteel run --restart {self.out}`")
        log.error("%s", err)
        with contextlib.suppress(Exception):  # the disk may refuse this too: the error still reaches the user
            self.summary(f"failed: {err}")
        return err

    # loop ----------------------------------------------------------------------------
    def loop(self, progress: bool, fresh: bool) -> dict:
        m, rc = self.model, self.case.run
        total = rc.steps
        out_every = rc.output_every
        ck_every = rc.checkpoint_every or 10 * out_every
        previews_every = rc.previews == "every"
        flag: dict = {}
        bar = _Progress(False, total, m.step, "")
        log.info("model %s, %d updates/step, dt = %.6g, steps %d -> %d", m.case.model, m.n_updates, m.dt, m.step, total)
        try:
            if fresh:
                self.output(previews=previews_every)
            bar = _Progress(progress and self.root, total, m.step, self.case.name or m.case.model)
            with _signals(flag):
                while m.step < total and not m.finished:
                    s = m.step
                    nxt = min(total, *((s // e + 1) * e for e in (out_every, ck_every, rc.check_every)))
                    t0 = _time.perf_counter()
                    m.advance(nxt - s)
                    self.stepping += _time.perf_counter() - t0
                    self.steps_timed += m.step - s  # a model that finished early took fewer
                    m.check()
                    last = m.step >= total or m.finished
                    if m.step % out_every == 0 or last:
                        self.output(previews=previews_every or (last and rc.previews == "final"))
                    if m.step % ck_every == 0 or last:
                        self.checkpoint()
                    bar.update(m.step)
                    if self.comm.size > 1:  # every rank stops at the same step
                        flag["signal"] = mpi_max(self.comm, int(flag.get("signal", 0)))
                    if flag.get("signal") and not last:
                        self.checkpoint()
                        self.finish("interrupted")
                        name = signal.Signals(flag["signal"]).name
                        raise Interrupted(
                            f"{name} at step {m.step}: checkpoint written; continue with `mesosteel run --restart {self.out}`"
                        )
                    if last:
                        break
        except ModelRangeError as err:
            bar.close()
            log.error("%s", err)
            self.finish(f"failed: {err}")
            raise ModelRangeError(err.field, err.index, err.step, err.what, err.value) from None
        except OSError as exc:
            bar.close()
            raise self._write_failed(exc) from None
        finally:
            bar.close()
        try:
            s = self.finish("completed")
        except OSError as exc:
            raise self._write_failed(exc) from None
        log.info("done: %d steps in %.2f s (%.3g updates/s); outputs in %s", m.step, s["wall_time_s"], s["updates_per_s"], self.out)
        return s


def check_backend(cfg, ranks: int) -> None:
    """A CaseError if the validated case cannot run on ``ranks`` MPI ranks with its
    ``run.backend`` (checked before anything starts)."""
    cls = get_model_class(cfg.model)
    if ranks > 1 and not cls.distributed:
        why = f" ({cls.serial_reason})" if getattr(cls, "serial_reason", "") else ""
        raise CaseError(f"model = {cfg.model!r} does not run distributed yet{why}; run it on one rank "
                        "(without mpiexec/--ranks)")
    if cfg.run.backend == "cuda" and ranks > 1:
        raise CaseError("run.backend = 'cuda' runs on one rank; remove mpiexec/--ranks or use backend = 'cpu'")


#: case keys that a restart may change (the schedule, not the physics or the state's shape)
RESTART_KEYS = ("run.steps", "run.output_every", "run.checkpoint_every", "run.check_every",
                "run.keep_checkpoints", "run.previews", "run.backend", "sph.end_time_s")


def restart_overrides(overrides) -> dict:
    """The overrides of a restart, or a CaseError naming one that would change the physics."""
    flat = dict(as_flat_overrides(overrides))
    for key in flat:
        if key not in RESTART_KEYS:
            raise CaseError(f"--set {key}: a restart continues the same physics from its checkpoint; it may change "
                            f"only {', '.join(RESTART_KEYS)}; start a new run (--out) to change {key}")
    return flat


def _build_model(cfg):
    """The model of a validated case on its backend (``run.backend``); a CaseError if it
    cannot run on this many ranks."""
    comm = get_comm()
    check_backend(cfg, comm.size)
    cls = get_model_class(cfg.model)
    if cfg.run.backend == "cuda":
        try:
            from .gpu.dispatch import build_model
        except ModuleNotFoundError as exc:
            raise CaseError(f"run.backend = 'cuda': the CUDA path is not available ({exc}); use backend = 'cpu'") from None
        return build_model(cfg)
    return cls(cfg)


def build_model(cfg):
    """The model of a validated case, ready for its first step: on its backend, with
    ``run.end_time`` resolved into ``run.steps`` and ``run.dt`` (the step shortened so that
    ``steps x dt = end_time``), and ``cfg.run.dt`` set to the step it uses."""
    model = _build_model(cfg)
    end = cfg.run.end_time
    if end is not None:
        if getattr(model, "fixed_dt", 0.0) is None:
            raise CaseError("run.end_time: this case's time step is adaptive; set its own end time "
                            "(sph.end_time_s) instead")
        steps = max(1, math.ceil(end / model.dt * (1.0 - 1e-12)))
        dt = end / steps
        if dt != model.dt:
            cfg.run.dt = dt  # <= the model's step, hence within the stability limit
            model = _build_model(cfg)
        cfg.run.steps = steps
    cfg.run.dt = model.dt
    return model


def _restore(model: Model, arrays: dict, meta: dict) -> None:
    try:
        model.restore_arrays(arrays)
    except (ValueError, KeyError, IndexError) as exc:
        raise CheckpointError(f"the checkpoint does not fit this case ({exc}); restart with the case it was "
                              "written by (DIR/case.toml, unchanged)") from None
    model.clock.set(int(meta["step"]), float(meta["time"]))
    model.set_rng_state(meta["rng"])


def run(case=None, out=None, overrides=None, *, steps: int | None = None, restart=None,
        force: bool = False, progress: bool | None = None, console_log: bool = False) -> dict:
    """Run a case and write its outputs; return the summary dict.

    Parameters
    ----------
    case : path to a TOML case, a shipped case name, or a dict; ``None`` runs the default
        demo case (``cases/default.toml``). Ignored with ``restart``.
    out : output directory (default ``outputs/<case name>``).
    overrides : dotted-key overrides (dict, or list of ``"key=value"``).
    steps : total number of steps (same as ``overrides={"run.steps": steps}``).
    restart : a previous run directory to continue from its newest checkpoint.
    force : replace an existing run directory.
    progress : show a progress bar (default: when stderr is a terminal).
    """
    import sys

    overrides = dict(as_flat_overrides(overrides))
    if steps is not None:
        overrides["run.steps"] = int(steps)
    if progress is None:
        progress = sys.stderr.isatty()
    if restart is not None:
        restart_overrides(overrides)
        out = Path(restart)
        if not (out / "case.toml").is_file():
            raise CheckpointError(f"{out}: not a run directory (no case.toml); give the --out DIR of an earlier run")
        cfg = load_case(out / "case.toml", overrides)
        ckpt = latest_checkpoint(out / "checkpoints")
        arrays, meta = read_checkpoint(ckpt)
        if meta.get("model") != cfg.model:
            raise CheckpointError(f"{ckpt}: checkpoint of model {meta.get('model')!r}, case is {cfg.model!r}")
        with _preparing(progress and get_comm().rank == 0, cfg.name or cfg.model):
            model = _build_model(cfg)
        _restore(model, arrays, meta)
        if cfg.run.steps <= model.step:
            raise CheckpointError(
                f"{out}: checkpoint is at step {model.step} and run.steps = {cfg.run.steps}; "
                f"ask for more steps, e.g. --steps {model.step + cfg.run.steps}"
            )
        cfg.run.dt = model.dt
        comm = get_comm()
        if comm.rank == 0:
            atomic_write_text(out / "case.toml", dump_case(cfg))
        r = Run(cfg, out, model, meta.get("history"))
        # drop outputs beyond the checkpoint: they will be written again
        r.entries = [e for e in r.entries if e[0] <= model.step]
        r.diag_rows = [d for d in r.diag_rows if d["step"] <= model.step]
        with _logging(out, console_log, comm.rank == 0):
            log.info("restart from %s at step %d (%d ranks; checkpoint written by %s)", ckpt.name, model.step,
                     comm.size, meta.get("ranks", 1))
            return r.loop(progress, fresh=False)

    if case is None:
        case = "default"
    cfg = load_case(case, overrides)
    with _preparing(progress and get_comm().rank == 0, cfg.name or cfg.model):
        model = build_model(cfg)  # validates stability and memory: nothing written yet
    out = Path(out) if out is not None else Path("outputs") / (cfg.name or cfg.model)
    comm = get_comm()
    _prepare_out(out, force, comm)
    if comm.rank == 0:
        atomic_write_text(out / "case.toml", dump_case(cfg))
    comm.Barrier()
    r = Run(cfg, out, model)
    with _logging(out, console_log, comm.rank == 0):
        log.info("mesosteel %s: case %s -> %s", __version__, cfg.name or case, out)
        return r.loop(progress, fresh=True)


def as_flat_overrides(overrides) -> dict:
    """Overrides as a flat ``{dotted key: value}`` dict (from a dict or ``key=value`` strings)."""
    if not overrides:
        return {}
    if isinstance(overrides, dict):
        return overrides
    d = apply_overrides({}, overrides)
    flat = {}

    def walk(prefix, node):
        for k, v in node.items():
            key = f"{prefix}{k}"
            if isinstance(v, dict):
                walk(key + ".", v)
            else:
                flat[key] = v

    walk("", d)
    return flat
