"""App. G Fig. 1 with mesosteel: the vacuum drop with the two heat-conduction forms.

    python docs/img/vdw_heat_conduction.py [RUNS_DIR] [OUT.png] [--counts N]

Runs `vdw_drop_vacuum` (Lucy, support 2, H = 4, T0 = 0.2, dt = 0.005, to ΔS < 1e-4) on an
N x N lattice (default 20; the thesis uses 30) once with `vdw.heat_conduction =
"two_step"` (Eq. 4.75, the flux then its divergence, the form of Eq. G 24) and once with
the default "single_step" (Eq. G 29), unless RUNS_DIR/<form>/summary.json exists, and
draws them side by side as the thesis does: the final particles and the radial density,
temperature and pressure profiles (raw particles and kernel-interpolated), and the entropy
produced per step against time (default OUT: docs/img/sph-vdw-heat-conduction.png).
"""
from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import mesosteel  # noqa: E402
from mesosteel.io.frames import list_outputs, load_frame  # noqa: E402

FORMS = {"two_step": "Eq. 4.75 (two steps, the form of Eq. G 24)", "single_step": "Eq. G 29 (single step)"}


def _table(path):
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def run_forms(runs: Path, counts: int) -> None:
    for form in FORMS:
        out = runs / form
        if not (out / "summary.json").exists():
            mesosteel.run("vdw_drop_vacuum", out=out, progress=False,
                          overrides={"lattice.counts": [counts, counts], "vdw.heat_conduction": form,
                                     "run.previews": "none", "run.output_every": 2000})


def plot(runs: Path, out: Path) -> Path:
    fig, axs = plt.subplots(5, 2, figsize=(8.5, 15), dpi=80)
    for col, (form, title) in enumerate(FORMS.items()):
        d = runs / form
        s = json.loads((d / "summary.json").read_text())
        raw, grid, ser = _table(d / "profile_particles.csv"), _table(d / "profile_grid.csv"), _table(d / "series.csv")
        frame, step, t = load_frame(list_outputs(d)[-1])
        ax = axs[0, col]
        p = np.asarray(frame.positions)
        ax.scatter(p[:, 0], p[:, 1], s=5, c=frame.attributes["density"], cmap="viridis")
        ax.set_aspect("equal")
        ax.set_title(f"{title}\nstep {step}, T = {s['mean_temperature']:.3f}, ΔS = {s['total_entropy_change']:.1f}",
                     fontsize=9)
        for row, key in ((1, "density"), (2, "temperature"), (3, "pressure")):
            ax = axs[row, col]
            ax.plot(raw["r"], raw[key], ".", ms=3, alpha=0.5, label="particles")
            ax.plot(grid["r"], grid[key], "-", lw=1.5, label="interpolated (Eq. G 13)")
            ax.set_ylabel(key)
            ax.set_xlabel("r")
        axs[1, col].legend(fontsize=7)
        ax = axs[4, col]
        ok = np.isfinite(ser["delta_S_per_step"])
        ax.semilogy(ser["time"][ok], np.abs(ser["delta_S_per_step"][ok]), lw=1)
        ax.axhline(1e-4, ls="--", c="k", lw=0.8)
        ax.set_xlabel("time")
        ax.set_ylabel("|ΔS| per step (200-step mean)")
    for row in range(1, 5):   # same scales in both columns
        lo = min(axs[row, c].get_ylim()[0] for c in range(2))
        hi = max(axs[row, c].get_ylim()[1] for c in range(2))
        for c in range(2):
            axs[row, c].set_ylim(lo, hi)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    n = int(sys.argv[sys.argv.index("--counts") + 1]) if "--counts" in sys.argv else 20
    if "--counts" in sys.argv:
        args.remove(str(n))
    runs = Path(args[0]) if args else Path("outputs/vdw_heat_conduction")
    out = Path(args[1]) if len(args) > 1 else Path(__file__).with_name("sph-vdw-heat-conduction.png")
    run_forms(runs, n)
    print(plot(runs, out))
