"""PNG previews: mid-plane slices of grid fields and scatter plots of particles, each with
a colour bar and the time. Uses matplotlib's non-interactive Agg backend."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model import GridFrame, ParticleFrame
from .atomic import atomic_write


def _figure():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def scalar_items(frame) -> dict[str, np.ndarray]:
    """The plottable scalar quantities of a frame (vectors give their magnitude)."""
    if isinstance(frame, GridFrame):
        return dict(frame.fields)
    out = {}
    for k, v in frame.attributes.items():
        v = np.asarray(v)
        out[k if v.ndim == 1 else f"{k}_magnitude"] = v if v.ndim == 1 else np.linalg.norm(v, axis=1)
    return out


def draw(ax, frame, name: str, values: np.ndarray, vmin=None, vmax=None):
    """Draw one quantity of a frame on ``ax`` (z mid-plane of 3D grids); return the artist."""
    if isinstance(frame, GridFrame):
        a = np.asarray(values, dtype=float)
        sl = a[:, :, a.shape[2] // 2] if a.ndim == 3 else a
        ext = [0, sl.shape[0] * frame.spacing[0], 0, sl.shape[1] * frame.spacing[1]]
        im = ax.imshow(sl.T, origin="lower", extent=ext, cmap="viridis", interpolation="nearest", vmin=vmin, vmax=vmax)
    else:
        pos = np.asarray(frame.positions)
        y = pos[:, 1] if pos.shape[1] > 1 else np.asarray(values, dtype=float)
        c = np.asarray(values, dtype=float)
        im = ax.scatter(pos[:, 0], y, c=c, s=2 if pos.shape[1] > 1 else 4, cmap="viridis", vmin=vmin, vmax=vmax)
        if pos.shape[1] > 1:
            ax.set_aspect("equal")
    ax.set_xlabel(f"x [{frame.length_unit}]")
    ax.set_ylabel(f"y [{frame.length_unit}]" if isinstance(frame, GridFrame) or np.asarray(frame.positions).shape[1] > 1
                  else name)
    return im


def _title(frame, name, step, time, time_unit):
    three_d = isinstance(frame, GridFrame) and len(frame.shape) == 3
    return f"{name}{' (z mid-plane)' if three_d else ''}, step {step}, t = {time:.4g}{(' ' + time_unit) if time_unit else ''}"


def plot_frame(path: Path, frame, name: str, step: int, time: float, time_unit: str = "") -> Path:
    """One PNG of quantity ``name`` with colour bar and time."""
    plt = _figure()
    values = scalar_items(frame)[name]
    fig, ax = plt.subplots(figsize=(5.2, 4.4), dpi=100)
    im = draw(ax, frame, name, values)
    unit = frame.units.get(name, "")
    fig.colorbar(im, ax=ax, label=name + (f" [{unit}]" if unit else ""))
    ax.set_title(_title(frame, name, step, time, time_unit))
    fig.tight_layout()
    with atomic_write(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return Path(path)


def write_previews(folder: Path, frame, step: int, time: float, time_unit: str = "") -> list[Path]:
    """One PNG per field (grid: the z mid-plane for 3D) or per particle attribute."""
    folder = Path(folder)
    return [plot_frame(folder / f"{name}_{step:08d}.png", frame, name, step, time, time_unit)
            for name in scalar_items(frame)]


def write_movie(path: Path, files: list[Path], name: str, fps: int = 8, time_unit: str = "") -> Path:
    """An animated GIF of quantity ``name`` over the output files, with fixed colour limits."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    from .frames import load_frame

    plt = _figure()
    frames = [load_frame(f) for f in files]
    vals = [scalar_items(fr)[name] for fr, _, _ in frames]
    vmin = min(float(np.nanmin(v)) for v in vals)
    vmax = max(float(np.nanmax(v)) for v in vals)
    fig, ax = plt.subplots(figsize=(5.2, 4.4), dpi=90)

    def update(i):
        fig.clf()
        ax = fig.add_subplot()
        fr, step, t = frames[i]
        im = draw(ax, fr, name, vals[i], vmin, vmax)
        fig.colorbar(im, ax=ax, label=name)
        ax.set_title(_title(fr, name, step, t, time_unit))
        return []

    del ax
    anim = FuncAnimation(fig, update, frames=len(frames), blit=False)
    with atomic_write(path) as tmp:
        anim.save(str(tmp), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return Path(path)


def plot_diagnostics(path: Path, rows: list[dict]) -> None:
    """Each diagnostic against time, one panel per quantity."""
    if not rows:
        return
    plt = _figure()
    keys = [k for k in rows[0] if k not in ("step", "time")]
    if not keys:
        return
    t = np.array([r["time"] for r in rows])
    fig, axes = plt.subplots(len(keys), 1, figsize=(6, 2.0 * len(keys) + 0.6), dpi=100, sharex=True, squeeze=False)
    for ax, k in zip(axes[:, 0], keys):
        ax.plot(t, [r[k] for r in rows], "-o", ms=2)
        ax.set_ylabel(k)
    axes[-1, 0].set_xlabel("time")
    fig.tight_layout()
    with atomic_write(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
