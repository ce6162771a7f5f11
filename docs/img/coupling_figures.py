"""Figures of docs/coupling.md from run directories of the coupled cases.

    PYTHONPATH=src python3 docs/img/coupling_figures.py RUN_DIR OUT.png [--title T] [--trajectory]
        [--frames 3,6,-1]

The last output of RUN_DIR (or, with --frames, the outputs of those indices side by side): φ on the grid (colour), the liquid particles' velocity
(arrows, every 3rd particle), floating-crystal particles (white dots) and frozen (wall-
attached) ones (black dots); with --trajectory, a second panel with the heaviest crystal's
depth and settling speed against time (bodies.csv) and, if the summary has it, the Stokes
(Faxén) estimate.
"""
from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mesosteel.io.frames import read_frame  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--title", default="")
    ap.add_argument("--trajectory", action="store_true")
    ap.add_argument("--frames", default="-1", help="comma-separated output indices")
    a = ap.parse_args()
    frames = [int(x) for x in a.frames.split(",")]
    fields = sorted((a.run / "fields").glob("*.h5"))
    parts = sorted((a.run / "particles").glob("*.h5"))
    nx, ny = read_frame(fields[frames[0]])["fields"]["phi"].shape
    ncol = len(frames) + (1 if a.trajectory else 0)
    fig, axes = plt.subplots(1, ncol, figsize=(4.2 * ncol + 1.5 * (ny / nx > 1.5), 4.6), squeeze=False)
    for col, idx in enumerate(frames):
        _snapshot(fig, axes[0, col], read_frame(fields[idx]), read_frame(parts[idx]), a.title if col == 0 else "")
    if a.trajectory:
        _trajectory(axes[0, -1], a.run)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)


def _snapshot(fig, ax, f, p, title):
    """φ (colour), liquid velocity (arrows), crystal (white) and frozen (black) particles."""
    phi = f["fields"]["phi"]
    dx = float(np.atleast_1d(f["spacing"])[0])
    nx, ny = phi.shape
    im = ax.imshow(phi.T, origin="lower", extent=[0, nx * dx, 0, ny * dx], cmap="viridis", vmin=-1, vmax=1)
    fig.colorbar(im, ax=ax, label="φ", shrink=0.8)
    x = p["positions"]
    v = p["attributes"]["velocity"]
    body = p["attributes"].get("body", np.full(x.shape[0], -1))
    frozen = p["attributes"].get("frozen", np.zeros(x.shape[0]))
    inside = (x[:, 0] >= 0) & (x[:, 0] <= nx * dx) & (x[:, 1] >= 0) & (x[:, 1] <= ny * dx)
    liquid = inside & (body < 0) & (frozen == 0)
    sel = np.nonzero(liquid)[0][::3]
    ax.quiver(x[sel, 0], x[sel, 1], v[sel, 0], v[sel, 1], color="w", alpha=0.8, width=0.003)
    ax.plot(x[body >= 0, 0], x[body >= 0, 1], ".", ms=2, color="white")
    ax.plot(x[(frozen > 0) & inside, 0], x[(frozen > 0) & inside, 1], ".", ms=2, color="k")
    ax.set_xlabel("x [W0]")
    ax.set_ylabel("y [W0]")
    ax.set_title(title or f"t = {float(f['time']):.0f} τ0", fontsize=9)


def _trajectory(ax2, run):
    """The heaviest crystal's settling speed and depth against time (bodies.csv)."""
    with open(run / "bodies.csv") as fh:
        rows = list(csv.DictReader(fh))
    s = json.loads((run / "summary.json").read_text())
    t = np.array([float(r["time_s"]) for r in rows])
    y = np.array([float(r["y_m"]) for r in rows])
    vy = np.array([float(r["vy_m_s"]) for r in rows])
    ax2.plot(t, -vy, label="rigid-body speed")
    if "settling_velocity_estimate" in s:
        ax2.axhline(s["settling_velocity_estimate"], color="k", ls="--", label="Stokes (Faxén) estimate")
    ax2.set_xlabel("t [τ0]")
    ax2.set_ylabel("settling speed [W0/τ0]")
    ax3 = ax2.twinx()
    ax3.plot(t, y, color="C1")
    ax3.set_ylabel("centre y [W0]", color="C1")
    ax2.legend(loc="lower right", fontsize=8)

if __name__ == "__main__":
    main()
