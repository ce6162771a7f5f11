"""App. D Figs 8-10 from the model's closed form (`mesosteel.pf.martensite_theory`): the
plate aspect ratio c/a (Eq. D-28) and the transformation-energy coefficients normal to the
habit plane and along it (Eq. D-27) against the normal and shear stress on the habit plane.

    python docs/img/martensite_stress_closed_form.py [OUT.png]

Parameters of App. D: K = -3.6e9 J/m3, mu = 72 GPa, Poisson 0.285, f1 = 0.85. Prints the
numbers quoted in docs/validation.md.
"""
from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mesosteel.pf import martensite_theory as th  # noqa: E402

K, MU = -3.6e9, 72e9


def surfaces(n: int = 41, smax_Pa: float = 1e9):
    s = np.linspace(0.0, smax_Pa, n)
    SN, TAU = np.meshgrid(s, s, indexing="ij")
    ca, normal, habit = (np.full(SN.shape, np.nan) for _ in range(3))
    for i in range(n):
        for j in range(n):
            r = th.aspect_ratio(K, MU, sigma_N_Pa=SN[i, j], tau_Pa=TAU[i, j])
            c = th.plate_coefficients(K, MU, r, sigma_N_Pa=SN[i, j], tau_Pa=TAU[i, j])
            ca[i, j], habit[i, j], normal[i, j] = r, c[0], c[2]
    return SN, TAU, ca, normal, habit


def main(out: Path) -> None:
    r0 = th.aspect_ratio(K, MU)
    for sN, tau in [(200e6, 0.0), (0.0, 200e6), (1e9, 0.0), (0.0, 1e9), (1e9, 1e9)]:
        r = th.aspect_ratio(K, MU, sigma_N_Pa=sN, tau_Pa=tau)
        print(f"sigma_N = {sN / 1e6:6.0f} MPa, tau = {tau / 1e6:6.0f} MPa: c/a = {r:.6f} ({100 * (r / r0 - 1):+.1f} %)")
    SN, TAU, ca, normal, habit = surfaces()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    panels = [(ca, "c/a (Eq. D-28)", "App. D Fig. 8: c/a"),
              (normal / 1e9, "[GJ/m³]", "App. D Fig. 9: coefficient normal to the habit plane"),
              (habit / 1e9, "[GJ/m³]", "App. D Fig. 10: coefficient along the habit plane")]
    for ax, (Z, label, title) in zip(axes, panels):
        cs = ax.contourf(SN / 1e9, TAU / 1e9, Z, levels=20, cmap="viridis")
        ax.contour(SN / 1e9, TAU / 1e9, Z, levels=[0.0] if Z.min() < 0 < Z.max() else [], colors="w")
        fig.colorbar(cs, ax=ax, label=label)
        ax.set_xlabel("σ_N, normal stress on the habit plane [GPa]")
        ax.set_ylabel("τ, shear stress on the habit plane [GPa]")
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("appd-stress-closed-form.png"))
