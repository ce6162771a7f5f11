"""Figures of a finished ``sph_vdw`` run: the final particles and the radial profiles of
density, temperature and pressure (raw particle values and kernel-interpolated), with the
Maxwell coexistence densities (thesis Figs 4.21, 4.24, App. G Figs 1, 6, 7).

Reads only the run directory (``profile_particles.csv``, ``profile_grid.csv``,
``summary.json`` and the last ``particles/*.h5``), so it can be called on any finished
run, e.g. from ``mesosteel plot``::

    from mesosteel.sph.vdw_plot import plot_profiles
    plot_profiles("outputs/vdw_drop_vacuum")      # -> DIR/previews/vdw_profiles.png
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np


def _table(path: Path) -> dict[str, np.ndarray]:
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]} if rows else {}


def plot_profiles(run_dir, out=None, line: bool | None = None) -> Path:
    """Write a 2 x 2 PNG (particles coloured by density; density, temperature and
    pressure against the distance from the drop's centre, or, with ``line`` (default for
    periodic runs), along x through the largest drop's centre: the profile across drops
    of Fig. 4.21) and return its path (default ``DIR/previews/vdw_profiles.png``). All
    quantities in reduced units."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    from ..io.atomic import atomic_write
    from ..io.frames import list_outputs, load_frame

    run_dir = Path(run_dir)
    raw = _table(run_dir / "profile_particles.csv")
    grid = _table(run_dir / "profile_grid.csv")
    summ = json.loads((run_dir / "summary.json").read_text())
    frame, step, time = load_frame(list_outputs(run_dir)[-1])
    if line is None:
        line = summ.get("boundary") == "periodic"
    if line:
        lx = _table(run_dir / "line_x.csv")
        raw, grid = {}, {"r": lx["x"], **{k: lx[k] for k in ("density", "temperature", "pressure")}}
    fig, axs = plt.subplots(2, 2, figsize=(9, 7.5), dpi=90)
    ax = axs[0, 0]
    pos = np.asarray(frame.positions)
    sc = ax.scatter(pos[:, 0], pos[:, 1], c=frame.attributes["density"], s=6, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="density")
    ax.set_aspect("equal")
    ax.set_title(f"{summ.get('kernel', '')}, support {summ.get('support', float('nan')):.3g}, "
                 f"{'XSPH' if summ.get('xsph') else 'no XSPH'}; step {step}, t = {time:.4g}", fontsize=9)
    for ax, key, label in ((axs[0, 1], "density", "density"), (axs[1, 0], "temperature", "temperature"),
                           (axs[1, 1], "pressure", "pressure")):
        if raw:
            ax.plot(raw["r"], raw[key], ".", ms=3, alpha=0.5, label="particles (raw)")
        ax.plot(grid["r"], grid[key], "-", lw=1.5, label="kernel-interpolated")
        ax.set_xlabel("x, on the line through the largest drop's centre" if line else "distance from the drop's centre r")
        ax.set_ylabel(label)
    ax = axs[0, 1]
    if "maxwell_liquid_density" in summ:
        ax.axhline(summ["maxwell_liquid_density"], ls="--", c="k", lw=1,
                   label=f"Maxwell liquid, T = {summ['drop_temperature']:.3f}")
        ax.axhline(summ["maxwell_vapour_density"], ls=":", c="k", lw=1, label="Maxwell vapour")
    if "self_density_floor" in summ:
        ax.axhline(summ["self_density_floor"], ls="-.", c="r", lw=1, label="floor m W(0, h)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    out = Path(out) if out is not None else run_dir / "previews" / "vdw_profiles.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(out) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return out
