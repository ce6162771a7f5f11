"""The thesis' analytic figures drawn with mesosteel's own functions, as the thesis drew them.

    python docs/img/thesis_analytic.py [OUT.png]

Figs 3.1-3.4 (Landau polynomials, `mesosteel.pf.landau`), 4.1-4.3 (Lucy, cubic-spline and
hyperbolic-spline kernels and their derivatives in 1D, `mesosteel.sph.kernels`), 4.5
(Monaghan's viscosity, `mesosteel.sph.equations.monaghan_viscosity`), 4.8 (the
Lennard-Jones wall force, `mesosteel.sph.equations.lennard_jones_over_r`), App. G Fig. 3
(P/rho^2 of the van der Waals fluid, `mesosteel.sph.maxwell.pressure`) and App. G Fig. 5
(the second derivative of Lucy's kernel, from `mesosteel.sph.kernels.lucy_dwdr`), each with
the thesis' parameters.
"""
from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mesosteel.pf import landau  # noqa: E402
from mesosteel.sph import kernels as K  # noqa: E402
from mesosteel.sph.equations import lennard_jones_over_r, monaghan_viscosity  # noqa: E402
from mesosteel.sph.maxwell import pressure  # noqa: E402


def _vec(f, r, *args):
    return np.array([f(float(x), *args) for x in r])


def main(out: Path) -> None:
    fig, axes = plt.subplots(3, 4, figsize=(17, 11.5))
    ax = axes.flat
    eta = np.linspace(-1.6, 1.6, 400)

    a = next(ax)  # Fig. 3.1: Landau, a2 = 0.05, a4 = 0.5, T1 = 10
    for T in (4, 8, 10, 12, 16):
        a.plot(eta, landau.landau(eta, T, 0.05, 0.5, 10.0), label=f"T = {T}")
    a.set_title("Fig. 3.1: Landau, Eq. 3.2\n$a_2$ = 0.05, $a_4$ = 0.5, $T_1$ = 10", fontsize=9)

    e2 = np.linspace(-2.0, 2.0, 400)
    T2, T3 = landau.devonshire_temperatures(1.0, 5.0, 1.0, 10.0)
    a = next(ax)  # Fig. 3.2: Devonshire, a = C = 1, B = 5, T1 = 10
    for T, lab in ((8.0, "T = 8 < T₁"), (10.0, "T = T₁"), (T3, f"T₃ = {T3:.2f}"), (T2, f"T₂ = {T2:.2f}"),
                   (20.0, "T = 20")):
        a.plot(e2, landau.devonshire(e2, T, 1.0, 5.0, 1.0, 10.0), label=lab)
    a.set_ylim(-30, 40)
    a.set_title("Fig. 3.2: Devonshire 2-4-6, Eq. 3.7\na = C = 1, B = 5, $T_1$ = 10", fontsize=9)

    a = next(ax)  # Fig. 3.3: with a field sigma = 10
    for T in (8.0, T3, 20.0):
        a.plot(e2, landau.devonshire(e2, T, 1.0, 5.0, 1.0, 10.0, sigma=10.0), label=f"T = {T:.2f}")
    a.set_ylim(-40, 40)
    a.set_title("Fig. 3.3: with an applied field, Eq. 3.11\nσ = 10", fontsize=9)

    a = next(ax)  # Fig. 3.4: 2-3-4, a1 = 0.05, a2 = 0.5, a3 = 1, T1 = 10
    e3 = np.linspace(-0.6, 0.9, 400)
    for T in (6, 10, 12, 14, 18):
        a.plot(e3, landau.landau_234(e3, T, 0.05, 0.5, 1.0, 10.0), label=f"T = {T}")
    a.set_title("Fig. 3.4: 2-3-4 polynomial, Eq. 3.15\n$a_1$ = 0.05, $a_2$ = 0.5, $a_3$ = 1, $T_1$ = 10", fontsize=9)
    for a in axes.flat[:4]:
        a.set_xlabel("η")
        a.set_ylabel("f(η, T)")
        a.legend(fontsize=7)

    for (name, w, dw, h, fig_no) in (("Lucy", K.lucy_w, K.lucy_dwdr, 1.0, "4.1"),
                                     ("cubic spline", K.cubic_w, K.cubic_dwdr, 0.5, "4.2"),
                                     ("hyperbolic spline", K.hyperbolic_w, K.hyperbolic_dwdr, 0.5, "4.3")):
        a = next(ax)
        support = h if name == "Lucy" else 2 * h
        r = np.linspace(-1.2 * support, 1.2 * support, 801)
        a.plot(r, _vec(w, np.abs(r), h, 1), label="W")
        a.plot(r, np.sign(r) * _vec(dw, np.abs(r), h, 1), label="dW/dr · sign(r)")
        a.axhline(0, color="0.7", lw=0.5)
        a.set_xlabel("r (1D)")
        a.set_title(f"Fig. {fig_no}: {name} kernel, h = {h:g}, 1D", fontsize=9)
        a.legend(fontsize=7)

    a = next(ax)  # Fig. 4.5: Monaghan viscosity, alpha = beta = h = c = rho = 1
    vr = np.linspace(-1.0, -1e-3, 120)
    rr = np.linspace(0.1, 1.0, 120)
    VR, RR = np.meshgrid(vr, rr)
    PI = np.vectorize(lambda v, r: monaghan_viscosity(v, r * r, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0)[0])(VR, RR)
    cs = a.contourf(VR, RR, PI, levels=30, cmap="viridis")
    fig.colorbar(cs, ax=a, label="Π_ij")
    a.set_xlabel("v_ij · r_ij")
    a.set_ylabel("|r_ij|")
    a.set_title("Fig. 4.5: Monaghan viscosity, Eq. 4.51 (η² = 0.01h²)\nα = β = h = c̄ = ρ̄ = 1", fontsize=9)

    a = next(ax)  # Fig. 4.8: Lennard-Jones, D = 1, r0 = 1
    r = np.linspace(0.85, 1.6, 300)
    a.plot(r, _vec(lambda x: lennard_jones_over_r(x * x, 1.0, 1.0) * x, r), label="D((r₀/r)¹² − (r₀/r)⁶)/r")
    a.axvline(1.0, color="0.5", ls="--", lw=0.8, label="r₀: applied for r < r₀ only")
    a.axhline(0, color="0.7", lw=0.5)
    a.set_ylim(-0.5, 5)
    a.set_xlabel("r")
    a.set_ylabel("force per unit mass")
    a.set_title("Fig. 4.8: Lennard-Jones wall force, Eq. 4.58\n$D_L$ = 1, $r_0$ = 1", fontsize=9)
    a.legend(fontsize=7)

    a = next(ax)  # App. G Fig. 3: P/rho^2 of the vdW fluid, a = 2, b = 0.5, k = 1
    rho = np.linspace(0.02, 1.95, 400)
    for T in (0.2, 0.8):
        a.plot(rho, pressure(rho, T, 2.0, 0.5, 1.0) / rho**2, label=f"T = {T}")
    a.set_ylim(-15, 40)
    a.axhline(0, color="0.7", lw=0.5)
    a.set_xlabel("ρ")
    a.set_ylabel("P/ρ² (∝ the acceleration of Eq. G-23)")
    a.set_title("App. G Fig. 3: van der Waals P/ρ²\nā = 2, b̄ = 0.5, k̄ = 1", fontsize=9)
    a.legend(fontsize=7)

    a = next(ax)  # App. G Fig. 5: Lucy's second derivative for h = 2 and h = 3
    for h in (2.0, 3.0):
        r = np.linspace(0.0, h, 400)
        d = 1e-6
        d2 = (_vec(K.lucy_dwdr, r + d, h, 2) - _vec(K.lucy_dwdr, np.abs(r - d), h, 2) * np.sign(r - d)) / (2 * d)
        a.plot(r, d2, label=f"h = {h:g}")
    a.axvline(0.75, color="0.5", ls="--", lw=0.8, label="initial spacing 0.75")
    a.axhline(0, color="0.7", lw=0.5)
    a.set_xlabel("r")
    a.set_ylabel("d²W/dr² (2D)")
    a.set_title("App. G Fig. 5: Lucy's kernel, second derivative", fontsize=9)
    a.legend(fontsize=7)
    next(ax).set_visible(False)

    fig.tight_layout()
    fig.savefig(out, dpi=90)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("thesis-analytic.png"))
