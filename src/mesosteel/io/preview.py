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


def write_previews(folder: Path, frame, step: int, time: float, time_unit: str = "") -> list[Path]:
    """One PNG per field (grid: the z mid-plane for 3D) or per particle attribute."""
    plt = _figure()
    folder = Path(folder)
    written = []
    if isinstance(frame, GridFrame):
        items = frame.fields.items()
    else:
        items = [(k, v) for k, v in frame.attributes.items() if np.asarray(v).ndim == 1]
    for name, arr in items:
        fig, ax = plt.subplots(figsize=(5.2, 4.4), dpi=100)
        if isinstance(frame, GridFrame):
            a = np.asarray(arr, dtype=float)
            sl = a[:, :, a.shape[2] // 2] if a.ndim == 3 else a
            ext = [0, sl.shape[0] * frame.spacing[0], 0, sl.shape[1] * frame.spacing[1]]
            im = ax.imshow(sl.T, origin="lower", extent=ext, cmap="viridis", interpolation="nearest")
            ax.set_xlabel(f"x [{frame.length_unit}]")
            ax.set_ylabel(f"y [{frame.length_unit}]")
            where = " (z mid-plane)" if a.ndim == 3 else ""
        else:
            pos = np.asarray(frame.positions)
            y = pos[:, 1] if pos.shape[1] > 1 else np.zeros(len(pos))
            im = ax.scatter(pos[:, 0], y, c=np.asarray(arr, dtype=float), s=2, cmap="viridis")
            ax.set_aspect("equal" if pos.shape[1] > 1 else "auto")
            ax.set_xlabel(f"x [{frame.length_unit}]")
            ax.set_ylabel(f"y [{frame.length_unit}]")
            where = ""
        unit = frame.units.get(name, "")
        fig.colorbar(im, ax=ax, label=f"{name}" + (f" [{unit}]" if unit else ""))
        ax.set_title(f"{name}{where}, step {step}, t = {time:.4g}{(' ' + time_unit) if time_unit else ''}")
        fig.tight_layout()
        path = folder / f"{name}_{step:08d}.png"
        with atomic_write(path) as tmp:
            fig.savefig(tmp, format="png")
        plt.close(fig)
        written.append(path)
    return written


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
