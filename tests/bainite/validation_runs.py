"""Reduced-size runs of the shipped bainite cases: the pictures of docs/bainite.md and the
numbers of docs/validation.md (bainite). Not collected by pytest (minutes of run time).

Usage::

    PYTHONPATH=src python3 tests/bainite/validation_runs.py [single|sheaf|grains|incomplete|superbainite|all] [--n N]

Writes docs/img/bainite-*.png and prints the figures as JSON lines.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))
IMG = ROOT / "docs" / "img"

from mesosteel.config import load_case  # noqa: E402
from mesosteel.registry import get_model_class  # noqa: E402


def advance_checked(m, steps, chunk=250):
    """Advance with the model's range check every ``chunk`` steps."""
    while steps > 0:
        k = min(chunk, steps)
        m.advance(k)
        m.check()
        steps -= k


def run_case(name, overrides):
    case = load_case(ROOT / "cases" / f"{name}.toml", overrides)
    return get_model_class("bainite")(case)


def _slice_axis(m, p=0):
    """Axis most nearly along the middle principal direction of sub-unit p: the slice
    normal to it shows the thickness and the length."""
    _, nrm, lng, _, _ = m.subunit_axes(p)
    mid = np.cross(nrm, lng)
    return int(np.argmax(np.abs(mid)))


def _take(a, axis, idx):
    return np.take(a, idx, axis=axis)


def single(n=64, steps=1500):
    m = run_case("bainite_single_subunit", [f"grid.shape=[{n},{n},{n}]", f"run.steps={steps}"])
    t0 = time.time()
    snaps = []
    for target in sorted({250, 500, 1000, steps // 2, steps}):
        advance_checked(m, target - m.step)
        pr = m.line_profiles(0, n // 2 - 1)
        snaps.append((m.step, m.time, pr))
    wall = time.time() - t0
    fr = m.frame().fields
    centre, nrm, lng, ht, hl = m.subunit_axes(0)
    ax = _slice_axis(m)
    idx = int(round(centre[ax]))
    fig, axs = plt.subplots(1, 4, figsize=(15, 3.6))
    for a, (key, cmap, lab) in zip(axs[:3], (("phi", "viridis", "φ"), ("c", "magma", "c (mole fraction)"),
                                           ("driving_force", "coolwarm", "K(c, T) [J/m³]"))):
        im = a.imshow(_take(fr[key], ax, idx).T, origin="lower", cmap=cmap)
        a.set_title(f"{lab}, slice {'xyz'[ax]} = {idx}")
        fig.colorbar(im, ax=a, shrink=0.8)
    s = snaps[-1][2]["distance_cells"]
    axs[3].plot(s, snaps[-1][2]["c_normal"], label="across (normal)")
    axs[3].plot(s, snaps[-1][2]["c_length"], label="along (to the tips)")
    axs[3].axhline(m.x_mean, color="k", lw=0.5, ls="--", label="mean")
    axs[3].set_xlabel("distance from the centre [cells]")
    axs[3].set_ylabel("c")
    axs[3].legend(fontsize=8)
    axs[3].set_title(f"step {m.step}")
    fig.tight_layout()
    fig.savefig(IMG / "bainite-single-subunit.png", dpi=80)
    plt.close(fig)
    fig, a = plt.subplots(figsize=(5.5, 3.6))
    for step, t, pr in snaps:
        a.plot(pr["distance_cells"], pr["c_normal"], label=f"step {step} ({t * 1e9:.3f} ns)")
    a.set_xlim(-15, 15)
    a.set_xlabel("distance across the sub-unit [cells]")
    a.set_ylabel("c (mole fraction)")
    a.legend(fontsize=8)
    a.set_title("carbon across a sub-unit vs time (Fig. E-3)")
    fig.tight_layout()
    fig.savefig(IMG / "bainite-carbon-vs-time.png", dpi=80)
    plt.close(fig)
    pr = snaps[-1][2]
    out = {"case": "single", "n": n, "steps": m.step, "wall_s": wall, "half_thickness_cells": ht,
           "half_length_cells": hl, "c_ferrite_core": float(np.nanmin(pr["c_normal"])),
           # the peaks of c (and of K, least negative) on the two lines lie in the austenite
           # next to the broad faces and beyond the tips (ferrite holds ~1e-5)
           "c_face_max": float(np.nanmax(pr["c_normal"])),
           "c_tip_max": float(np.nanmax(pr["c_length"])),
           "K_face_max": float(np.nanmax(pr["driving_force_normal_J_m3"])),
           "K_tip_max": float(np.nanmax(pr["driving_force_length_J_m3"])),
           "K_core": float(np.nanmin(pr["driving_force_normal_J_m3"])),
           "K_mean": m.K, "carbon_rel_change": m.total_carbon() / m.carbon0 - 1, **_short(m.summary())}
    return out


def _short(s):
    keep = ("temperature_K", "x_mean", "bainite_fraction", "x_austenite_mean", "x_ferrite_mean", "x_T0prime",
            "dt_s", "dt_limit_phi_s", "dt_limit_carbon_s", "n_subunits", "n_sheaves", "autocatalytic_nuclei",
            "boundary_nuclei", "n_growing")
    return {k: s[k] for k in keep if k in s}


def _sheaf_picture(m, fname, title):
    fr = m.frame().fields
    ids = fr["grain_id"]
    phi = fr["phi"]
    # slice through the cell of the largest sub-unit
    ax = _slice_axis(m, 0) if m.n_plates else 2
    centre = m.subunit_axes(0)[0] if m.n_plates else np.array(phi.shape) / 2
    idx = int(round(centre[ax]))
    lab = np.where(_take(phi, ax, idx) > 0.5, _take(ids, ax, idx) - m.n_grains, 0)
    sheaf = np.full(lab.shape, -1.0)
    for p in range(m.n_plates):
        sheaf[lab == p + 1] = m.plate_sheaf[p]
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.8))
    im = axs[0].imshow(np.ma.masked_less(sheaf, 0).T, origin="lower", cmap="tab10", interpolation="nearest")
    axs[0].contour(_take(ids, ax, idx).T == 0, levels=[0.5], colors="k", linewidths=0.5)
    axs[0].set_title(f"sub-units by sheaf, slice {'xyz'[ax]} = {idx}")
    im = axs[1].imshow(_take(fr["c"], ax, idx).T, origin="lower", cmap="magma")
    fig.colorbar(im, ax=axs[1], shrink=0.8)
    axs[1].set_title("carbon c")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(IMG / fname, dpi=80)
    plt.close(fig)


def sheaf(n=40, steps=6000):
    m = run_case("bainite_appendix_e", [f"grid.shape=[{n},{n},{n}]", f"run.steps={steps}",
                                        "subunits.lifetime_steps=2000", "autocatalysis.every=200"])
    t0 = time.time()
    advance_checked(m, steps)
    _sheaf_picture(m, "bainite-sheaf.png", f"App. E case, {n}³, 500 °C, 0.241 wt% C, step {m.step}")
    return {"case": "appendix_e", "n": n, "steps": m.step, "wall_s": time.time() - t0,
            "sheaf_counts": m.sheaves()["n_subunits"].tolist(), **_short(m.summary())}


def grains(n=40, steps=6000):
    m = run_case("bainite_two_grains", [f"grid.shape=[{n},{n},{n}]", f"run.steps={steps}",
                                        "nucleation.boundary_every=200", "subunits.lifetime_steps=1500",
                                        "autocatalysis.every=200"])
    t0 = time.time()
    advance_checked(m, steps)
    _sheaf_picture(m, "bainite-two-grains.png", f"two grains, {n}³, six boundary nuclei + autocatalysis, step {m.step}")
    return {"case": "two_grains", "n": n, "steps": m.step, "wall_s": time.time() - t0,
            "sheaf_counts": m.sheaves()["n_subunits"].tolist(), **_short(m.summary())}


def incomplete(n=32, steps=None, extra=(), case="bainite_incomplete_reaction", what="incomplete",
               img="bainite-incomplete-reaction.png"):
    ov = [f"grid.shape=[{n},{n},{n}]"] + list(extra)
    if steps:
        ov.append(f"run.steps={steps}")
    m = run_case(case, ov)
    t0 = time.time()
    last_change = 0
    while m.step < m.case.run.steps:
        before = (m.n_plates, m.bainite_fraction())
        advance_checked(m, 500)
        if (m.n_plates, m.bainite_fraction()) != before:
            last_change = m.step
        n_growing = int(m.active[m.n_grains + 1:m.n_grains + 1 + m.n_plates].sum())
        if n_growing == 0 and m.step - last_change >= 3000:
            break
    s = m.summary()
    x_t0p = s["x_T0prime"]
    lever = (x_t0p - s["x_mean"]) / (x_t0p - s["x_ferrite_mean"])
    h = m.record.table(m._SERIES)
    fig, axs = plt.subplots(1, 2, figsize=(10, 3.6))
    t = np.asarray(h["time_s"]) * 1e9
    axs[0].plot(t, h["x_austenite_mean"], label="austenite (φ ≤ 0.5)")
    axs[0].plot(t, h["x_ferrite_mean"], label="ferrite (φ > 0.5)")
    axs[0].axhline(x_t0p, color="k", ls="--", lw=0.8, label="x_T0′")
    axs[0].axhline(s["x_mean"], color="gray", ls=":", lw=0.8, label="mean")
    axs[0].set_xlabel("time [ns]")
    axs[0].set_ylabel("mean carbon (mole fraction)")
    axs[0].legend(fontsize=8)
    axs[1].plot(t, h["bainite_fraction"], label="bainite fraction")
    axs[1].axhline(lever, color="k", ls="--", lw=0.8, label="lever rule to x_T0′")
    axs[1].set_xlabel("time [ns]")
    axs[1].legend(fontsize=8)
    fig.suptitle(f"{m.case.name}: incomplete reaction, {n}³, {m.T - 273.15:.0f} °C, x = {s['x_mean']:.4g}",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(IMG / img, dpi=80)
    plt.close(fig)
    return {"case": what, "n": n, "steps": m.step, "last_change_step": last_change,
            "wall_s": time.time() - t0, "lever_fraction": lever,
            "x_austenite_over_T0p": s["x_austenite_mean"] / x_t0p,
            "fraction_over_lever": s["bainite_fraction"] / lever, **_short(s)}


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    kw = {}
    if "--n" in sys.argv:
        kw["n"] = int(sys.argv[sys.argv.index("--n") + 1])
    if "--steps" in sys.argv:
        kw["steps"] = int(sys.argv[sys.argv.index("--steps") + 1])
    extra = [a for a in sys.argv[2:] if "=" in a]
    def superbainite(**kw):
        return incomplete(**{"n": 32, **kw}, case="bainite_superbainite", what="superbainite",
                          img="bainite-superbainite.png")

    funcs = {"single": single, "sheaf": sheaf, "grains": grains, "incomplete": incomplete,
             "superbainite": superbainite}
    for name, f in funcs.items():
        if what in (name, "all"):
            res = f(**kw, extra=extra) if name in ("incomplete", "superbainite") else f(**kw)
            print(json.dumps(res), flush=True)
