"""Full-size martensite runs behind docs/validation.md (martensite) and the pictures in
docs/img/martensite-*.png (not collected by pytest; minutes on 2 cores).

    PYTHONPATH=src python3 tests/martensite/full_size.py OUTDIR [part ...]

parts: variants24, single, scale, stencil, stress24, boundary, twograins (default: all).
Writes OUTDIR/<part>.json and PNGs.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from martensite_helpers import THESIS_EULER_1, make_model  # noqa: E402

from mesosteel.config import load_case  # noqa: E402
from mesosteel.registry import get_model_class  # noqa: E402

CASES = Path(__file__).resolve().parents[2] / "cases"


def plate(n, variant, euler, steps=None, **pf):
    m = make_model({"grid": {"shape": [n] * 3}, "material": {"shear_modulus_Pa": 72e9}, "phase_field": pf,
                    "microstructure": {"orientations": [list(euler)]},
                    "nucleation": {"seeds": [{"position": [(n - 1) / 2] * 3, "variant": variant}]}})
    return m


def grow_until(m, frac_of_half=0.8, max_steps=5000, chunk=25):
    """Advance until the plate's largest semi-axis reaches frac_of_half of the half-width."""
    n = m.grid.shape[0]
    while m.step < max_steps:
        m.advance(chunk)
        t = m.plates()
        if t["volume_cells"][0] > 10 and t["semi_axis_3_m"][0] / m.dx > frac_of_half * n / 2:
            break
    return m.plates()


def row(t, i=0):
    return {k: (float(v[i]) if np.ndim(v) else v) for k, v in t.items()}


def part_variants24(out):
    res = {}
    for label, euler in (("identity", (0, 0, 0)), ("thesis_grain_1", THESIS_EULER_1)):
        rows = []
        for k in range(1, 25):
            m = plate(64, k, euler)
            t = grow_until(m)
            r = row(t)
            r["steps"] = m.step
            rows.append(r)
            print(label, k, m.step, r["volume_cells"], round(r["normal_angle_deg"], 3), flush=True)
        res[label] = rows
    return res


def part_single(out):
    case = load_case(CASES / "martensite_single_plate.toml", ["run.steps=1000"])
    m = get_model_class("martensite")(case)
    hist = []
    for _ in range(20):
        m.advance(50)
        if m.step == 500:
            np.save(out / "single_phi_500.npy", m.frame().fields["phi"].astype(np.float32))
        t = m.plates()
        hist.append({"step": m.step, "time_s": m.time, **{k: float(t[k][0]) for k in
                     ("volume_cells", "aspect_ratio", "normal_angle_deg", "semi_axis_1_m", "semi_axis_3_m")}})
    np.save(out / "single_phi.npy", m.frame().fields["phi"].astype(np.float32))
    return {"history": hist, "summary": m.summary(), "dt": m.dt}


def part_scale(out):
    rows = []
    ref = plate(48, 1, THESIS_EULER_1)
    t_end = 300 * ref.dt
    for S in (1, 4, 8, 16, 24, 32, 48, 64):
        m = plate(48, 1, THESIS_EULER_1, driving_force_scale=S)
        steps = int(round(t_end / m.dt))
        m.advance(steps)
        t = m.plates()
        rows.append({"S": S, "dt_s": m.dt, "steps": steps, "time_s": m.time, "volume_cells": int(t["volume_cells"][0]),
                     "normal_angle_deg": float(t["normal_angle_deg"][0]), "aspect_ratio": float(t["aspect_ratio"][0]),
                     "phi_max": float(m.frame().fields["phi"].max())})
        print(rows[-1], flush=True)
    return rows


def part_stencil(out):
    rows = []
    for stencil in ("isotropic", "central"):
        for label, euler in (("identity", (0, 0, 0)), ("thesis_grain_1", THESIS_EULER_1)):
            for k in (1, 6, 14, 23):
                m = plate(64, k, euler, stencil=stencil, driving_force_scale=64)
                t = grow_until(m, max_steps=1500)
                rows.append({"stencil": stencil, "grain": label, "variant": k, "steps": m.step, "S": 64,
                             "volume_cells": int(t["volume_cells"][0]),
                             "normal_angle_deg": float(t["normal_angle_deg"][0])})
                print(rows[-1], flush=True)
    return rows


def part_stress24(out):
    case = load_case(CASES / "martensite_24_variants_stress.toml", ["grid.shape=[128,96,64]", "run.steps=250",
                                                                   "stress.sigma_Pa=[[0,0,0],[0,0,0],[0,0,1e9]]"])
    m = get_model_class("martensite")(case)
    m.advance(case.run.steps)
    t = m.plates()
    U = t["sigma_N_Pa"] + 2 * t["tau_Pa"]
    grown = t["volume_cells"] > 100
    np.save(out / "stress24_ids.npy", m.frame().fields["grain_id"].astype(np.int16))
    np.save(out / "stress24_phi.npy", m.frame().fields["phi"].astype(np.float32))
    return {"variant": t["variant"].tolist(), "volume_cells": t["volume_cells"].tolist(),
            "sigma_N_Pa": t["sigma_N_Pa"].tolist(), "tau_Pa": t["tau_Pa"].tolist(),
            "aspect_ratio_input": t["aspect_ratio_input"].tolist(), "U": U.tolist(),
            "n_grown": int(grown.sum()), "n_favourable": int((U > 0).sum()),
            "n_grown_and_favourable": int((grown & (U > 0)).sum()), "steps": m.step}


def part_variants_blocks(out):
    case = load_case(CASES / "martensite_24_variants.toml", ["grid.shape=[128,96,64]", "run.steps=250"])
    m = get_model_class("martensite")(case)
    m.advance(case.run.steps)
    t = m.plates()
    np.save(out / "blocks_ids.npy", m.frame().fields["grain_id"].astype(np.int16))
    np.save(out / "blocks_phi.npy", m.frame().fields["phi"].astype(np.float32))
    return {"volume_cells": t["volume_cells"].tolist(), "normal_angle_deg": t["normal_angle_deg"].tolist()}


def part_boundary(out):
    case = load_case(CASES / "martensite_boundary_nuclei.toml", ["grid.shape=[80,80,80]", "run.steps=1000"])
    m = get_model_class("martensite")(case)
    m.advance(case.run.steps)
    np.save(out / "boundary_ids.npy", m.frame().fields["grain_id"].astype(np.int16))
    np.save(out / "boundary_phi.npy", m.frame().fields["phi"].astype(np.float32))
    return {"summary": m.summary(), "volume_fraction": {k: list(map(float, v)) for k, v in m.record.table(m._SERIES).items()}}


def part_twograins(out):
    case = load_case(CASES / "martensite_two_grains.toml", ["grid.shape=[100,100,100]", "run.steps=800"])
    m = get_model_class("martensite")(case)
    m.advance(case.run.steps)
    t = m.plates()
    ids = m.grid.interior(m.ids)
    plate = ids > m.n_grains
    crossed = int(np.count_nonzero(m.labels[plate] != m.parent[ids[plate]]))
    np.save(out / "twograins_ids.npy", m.frame().fields["grain_id"].astype(np.int16))
    np.save(out / "twograins_phi.npy", m.frame().fields["phi"].astype(np.float32))
    return {"summary": m.summary(), "cells_outside_parent_grain": crossed,
            "volume_fraction": {k: list(map(float, v)) for k, v in m.record.table(m._SERIES).items()}}


def _id_image(ax, ids, phi, n_grains, title):
    import matplotlib.pyplot as plt

    img = np.where((ids > n_grains) & (phi > 0.5), ids - n_grains, 0).astype(float)
    img[img == 0] = np.nan
    ax.imshow(np.where(ids == 0, 0.0, np.nan).T, origin="lower", cmap="Greys", vmin=-1, vmax=0, interpolation="nearest")
    ax.imshow(img.T, origin="lower", cmap=plt.get_cmap("tab20"), interpolation="nearest")
    ax.set_title(title, fontsize=8)
    ax.set_xticks([])
    ax.set_yticks([])


def part_figures(out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    img = Path(__file__).resolve().parents[2] / "docs" / "img"
    img.mkdir(parents=True, exist_ok=True)
    made = []
    f = out / "single_phi_500.npy"
    if f.exists():
        phi = np.load(f)
        c = phi.shape[0] // 2
        fig, axs = plt.subplots(1, 3, figsize=(7.5, 2.7))
        for ax, sl, name in zip(axs, (phi[:, :, c], phi[:, c, :], phi[c, :, :]), ("z = mid (x-y)", "y = mid (x-z)", "x = mid (y-z)")):
            im = ax.imshow(sl.T, origin="lower", cmap="viridis", vmin=0, vmax=1)
            ax.set_title(name, fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
        fig.colorbar(im, ax=axs, shrink=0.8, label="φ")
        fig.suptitle("martensite_single_plate, 100³, step 500 (variant 1, identity orientation)", fontsize=9)
        fig.savefig(img / "martensite-single-plate.png", dpi=90)
        plt.close(fig)
        made.append("martensite-single-plate.png")
    for stem, title, n_grains in (("blocks", "martensite_24_variants (128×96×64, step 250)", 24),
                                  ("stress24", "martensite_24_variants_stress, σ33 = 1 GPa (step 250)", 24)):
        if not (out / f"{stem}_ids.npy").exists():
            continue
        ids, phi = np.load(out / f"{stem}_ids.npy"), np.load(out / f"{stem}_phi.npy")
        nz = ids.shape[2]
        fig, axs = plt.subplots(1, 2, figsize=(7.5, 3.2))
        for ax, z in zip(axs, (nz // 4, 3 * nz // 4)):
            _id_image(ax, ids[:, :, z], phi[:, :, z], n_grains, f"z = {z}")
        fig.suptitle(title + ": plates (φ > 0.5) coloured by id, boundaries grey", fontsize=8)
        fig.savefig(img / f"martensite-{stem}.png", dpi=90)
        plt.close(fig)
        made.append(f"martensite-{stem}.png")
    for stem, title, n_grains in (("boundary", "martensite_boundary_nuclei (80³, step 1000)", 1),
                                  ("twograins", "martensite_two_grains (100³, step 800)", 2)):
        if not (out / f"{stem}_ids.npy").exists():
            continue
        ids, phi = np.load(out / f"{stem}_ids.npy"), np.load(out / f"{stem}_phi.npy")
        n = ids.shape[0]
        fig, axs = plt.subplots(1, 3, figsize=(7.5, 2.8))
        for ax, c in zip(axs, (n // 4, n // 2, 3 * n // 4)):
            _id_image(ax, ids[:, :, c], phi[:, :, c], n_grains, f"z = {c}")
        fig.suptitle(title + ": plates coloured by id, boundaries grey", fontsize=8)
        fig.savefig(img / f"martensite-{stem}.png", dpi=90)
        plt.close(fig)
        made.append(f"martensite-{stem}.png")
    f = out / "variants24.json"
    if f.exists():
        rows = json.loads(f.read_text())["result"]["thesis_grain_1"]
        fig, ax = plt.subplots(figsize=(4.2, 4.2))

        def stereo(v):
            v = np.asarray(v, dtype=float)
            v = v * np.where(v[:, 2:3] < 0, -1.0, 1.0)  # upper hemisphere (planes: n ~ -n)
            return v[:, 0] / (1 + v[:, 2]), v[:, 1] / (1 + v[:, 2])

        pred = np.array([[r[f"predicted_normal_{a}"] for a in "xyz"] for r in rows])
        meas = np.array([[r[f"measured_normal_{a}"] for a in "xyz"] for r in rows])
        ax.add_patch(plt.Circle((0, 0), 1, fill=False, color="k", lw=0.8))
        px, py = stereo(pred)
        mx, my = stereo(meas)
        ax.scatter(px, py, s=60, facecolors="none", edgecolors="C0", label="predicted (eigenvector of Q)")
        ax.scatter(mx, my, s=14, marker="x", color="C3", label="simulated (thinnest axis)")
        for k, (x, y) in enumerate(zip(px, py), 1):
            ax.annotate(str(k), (x, y), fontsize=6, xytext=(3, 3), textcoords="offset points")
        ax.set_aspect("equal")
        ax.set_xlim(-1.05, 1.05)
        ax.set_ylim(-1.05, 1.05)
        ax.axis("off")
        ax.legend(loc="lower center", fontsize=7, bbox_to_anchor=(0.5, -0.08))
        ax.set_title("habit-plane normals of the 24 variants, grain (0.2989, 0.8115, 0.6463)\n"
                     "stereographic projection, sample frame; 64³, S = 48", fontsize=8)
        fig.tight_layout()
        fig.savefig(img / "martensite-normals.png", dpi=90)
        plt.close(fig)
        made.append("martensite-normals.png")
    fig, ax = plt.subplots(figsize=(4.5, 3))
    for stem in ("boundary", "twograins"):
        f = out / f"{stem}.json"
        if f.exists():
            vf = json.loads(f.read_text())["result"]["volume_fraction"]
            ax.plot(vf["step"], vf["martensite_fraction"], label=stem)
    ax.set_xlabel("step")
    ax.set_ylabel("martensite fraction (φ > 0.5)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(img / "martensite-volume-fraction.png", dpi=90)
    plt.close(fig)
    made.append("martensite-volume-fraction.png")
    return made


PARTS = {"variants24": part_variants24, "single": part_single, "scale": part_scale, "stencil": part_stencil,
         "stress24": part_stress24, "blocks": part_variants_blocks, "boundary": part_boundary,
         "twograins": part_twograins, "figures": part_figures}

if __name__ == "__main__":
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    for name in sys.argv[2:] or [p for p in PARTS if p != "figures"] + ["figures"]:
        t0 = time.time()
        res = PARTS[name](out)
        (out / f"{name}.json").write_text(json.dumps({"wall_s": time.time() - t0, "result": res}, indent=1, default=float))
        print(name, "done", round(time.time() - t0, 1), "s", flush=True)
