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
import io as _io
import json
import logging
import shutil
import signal
import threading
import time as _time
from pathlib import Path

import numpy as np

from . import __version__
from .config import CaseBase, apply_overrides, dump_case, load_case, read_toml
from .errors import CaseError, CheckpointError, Interrupted, MesosteelError, ModelRangeError, OutputError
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
    if out.exists() and any(out.iterdir()):
        if not force:
            raise OutputError(
                f"{out}: output directory exists and is not empty; use --force to replace it "
                f"or --restart {out} to continue it"
            )
        if not (out / "case.toml").exists():
            raise OutputError(f"{out}: not a mesosteel run directory (no case.toml); refusing to delete it, choose another --out")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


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

class _Progress:
    """A rich progress bar with steps/s and ETA (silent when disabled)."""

    def __init__(self, enabled: bool, total: int, start: int, label: str):
        self.enabled = enabled
        self._p = None
        if enabled:
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            self._p = Progress(
                TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                TextColumn("{task.fields[rate]} steps/s"), TimeElapsedColumn(),
                TextColumn("ETA"), TimeRemainingColumn(),
            )
            self._p.start()
            self._task = self._p.add_task(label, total=total, completed=start, rate="-")
        self._t0 = _time.perf_counter()
        self._s0 = start

    def update(self, step: int) -> None:
        if self._p is not None:
            dt = _time.perf_counter() - self._t0
            rate = (step - self._s0) / dt if dt > 0 else 0.0
            self._p.update(self._task, completed=step, rate=f"{rate:,.1f}")

    def close(self) -> None:
        if self._p is not None:
            self._p.stop()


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
        row = {"step": m.step, "time": m.time}
        row.update({k: float(v) for k, v in m.diagnostics().items()})  # collective
        self.diag_rows = [r for r in self.diag_rows if r["step"] < m.step] + [row]
        self.kinds = self.kinds or self.comm.bcast([frame_kind(f) for f in frames] if self.root else None, root=0)
        rels = [f"{k}/{k}_{m.step:08d}.h5" for k in self.kinds]
        self.entries = [e for e in self.entries if e[0] < m.step] + [[m.step, m.time, r] for r in rels]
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
        arrays = m.state_arrays()  # collective: global arrays on rank 0
        if self.root:
            write_checkpoint(self.out / "checkpoints", m.step, arrays, meta, keep=self.case.run.keep_checkpoints)

    def summary(self, status: str) -> dict:
        m = self.model
        h = self.history()
        rate = m.n_updates * h["steps_timed"] / h["stepping_s"] if h["stepping_s"] > 0 else 0.0
        s = {
            "model": m.case.model, "case": self.case.name, "description": self.case.description,
            "status": status, "steps": m.step, "time": m.time, "dt": m.dt,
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

    def finish(self, status: str) -> dict:
        s = self.summary(status)
        tables = self.model.tables()
        if self.root:
            if self.diag_rows and len(self.diag_rows) > 1:
                plot_diagnostics(self.out / "previews" / "diagnostics.png", self.diag_rows)
            for name, cols in tables.items():
                write_table(self.out / f"{name}.csv", cols)
        return s

    # loop ----------------------------------------------------------------------------
    def loop(self, progress: bool, fresh: bool) -> dict:
        m, rc = self.model, self.case.run
        total = rc.steps
        out_every = rc.output_every
        ck_every = rc.checkpoint_every or 10 * out_every
        previews_every = rc.previews == "every"
        if fresh:
            self.output(previews=previews_every)
        flag: dict = {}
        bar = _Progress(progress and self.root, total, m.step, self.case.name or m.case.model)
        log.info("model %s, %d updates/step, dt = %.6g, steps %d -> %d", m.case.model, m.n_updates, m.dt, m.step, total)
        try:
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
        finally:
            bar.close()
        s = self.finish("completed")
        log.info("done: %d steps in %.2f s (%.3g updates/s); outputs in %s", m.step, s["wall_time_s"], s["updates_per_s"], self.out)
        return s


def _build_model(cfg):
    """The model of a validated case on its backend (``run.backend``); a CaseError if it
    cannot run on this many ranks."""
    cls = get_model_class(cfg.model)
    comm = get_comm()
    if comm.size > 1 and not cls.distributed:
        why = f" ({cls.serial_reason})" if cls.serial_reason else ""
        raise CaseError(f"model = {cfg.model!r} does not run distributed yet{why}; run it on one rank (without mpiexec/--ranks)")
    if cfg.run.backend == "cuda":
        if comm.size > 1:
            raise CaseError("run.backend = 'cuda' runs on one rank; remove mpiexec/--ranks or use backend = 'cpu'")
        try:
            from .gpu.dispatch import build_model
        except ModuleNotFoundError as exc:
            raise CaseError(f"run.backend = 'cuda': the CUDA path is not available ({exc}); use backend = 'cpu'") from None
        return build_model(cfg)
    return cls(cfg)


def _restore(model: Model, arrays: dict, meta: dict) -> None:
    model.load_state_arrays(arrays)
    model.step = int(meta["step"])
    model.time = float(meta["time"])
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

    overrides = dict(_as_dict(overrides))
    if steps is not None:
        overrides["run.steps"] = int(steps)
    if progress is None:
        progress = sys.stderr.isatty()
    if restart is not None:
        out = Path(restart)
        if not (out / "case.toml").is_file():
            raise CheckpointError(f"{out}: not a run directory (no case.toml); give the --out DIR of an earlier run")
        cfg = load_case(out / "case.toml", overrides)
        ckpt = latest_checkpoint(out / "checkpoints")
        arrays, meta = read_checkpoint(ckpt)
        if meta.get("model") != cfg.model:
            raise CheckpointError(f"{ckpt}: checkpoint of model {meta.get('model')!r}, case is {cfg.model!r}")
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
    model = _build_model(cfg)  # validates stability and memory: nothing written yet
    cfg.run.dt = model.dt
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


def _as_dict(overrides) -> dict:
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
