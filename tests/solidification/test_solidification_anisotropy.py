"""The anisotropic gradient term of the solidification kernel against independent forms.

J = ∂[½ W(n)²|∇φ|²]/∂(∇φ) is checked against central differences of the energy density
written with the angle θ (2D, Kobayashi's form a = 1 + ε₄ cos 4(θ − θ0)) or with Σ n_i⁴
(3D), and the kernel's discrete ∇·J against the variational derivative of
∫ ½ W(n)²|∇φ|² dV (−δF/δφ = ∇·J) computed symbolically with SymPy on a smooth field.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mesosteel.pf.solidification import anisotropy_range, stiffness_max
from mesosteel.pf.solidification_kernels import aniso_point, div_flux_field, flux_point

EPS4 = 0.05


def energy_2d(g, W0, eps4, theta0):
    """½ W0² a(θ)² |g|², a = 1 + ε₄ cos 4(θ − θ0), θ = atan2(g_y, g_x) (Eq. 2.36)."""
    th = math.atan2(g[1], g[0])
    a = 1.0 + eps4 * math.cos(4.0 * (th - theta0))
    return 0.5 * W0**2 * a * a * (g[0] ** 2 + g[1] ** 2)


def energy_3d(g, W0, eps4):
    s = float(np.dot(g, g))
    a = 1.0 - 3.0 * eps4 + 4.0 * eps4 * float(np.sum(g**4)) / s**2
    return 0.5 * W0**2 * a * a * s


def fd_gradient(f, g, h=1e-6):
    out = np.empty(len(g))
    for c in range(len(g)):
        e = np.zeros(len(g))
        e[c] = h
        out[c] = (f(g + e) - f(g - e)) / (2 * h)
    return out


@pytest.mark.parametrize("theta0_deg", [0.0, 17.0])
def test_flux_2d_is_derivative_of_kobayashi_energy(theta0_deg):
    rng = np.random.default_rng(1)
    th0 = math.radians(theta0_deg)
    W0 = 1.3
    for _ in range(50):
        g = rng.normal(size=2) * rng.uniform(0.1, 3.0)
        J = np.array(flux_point(g[0], g[1], 0.0, W0**2, EPS4, math.cos(th0), math.sin(th0)))
        ref = fd_gradient(lambda v: energy_2d(v, W0, EPS4, th0), g)
        # central differences with h = 1e-6: truncation ~h²|∂³A| ~ 1e-12, round-off ~1e-16|A|/h ~ 1e-10
        assert np.allclose(J[:2], ref, rtol=1e-7, atol=1e-9 * np.abs(g).max())
        assert J[2] == 0.0


def test_flux_3d_is_derivative_of_cubic_energy():
    rng = np.random.default_rng(2)
    for _ in range(50):
        g = rng.normal(size=3) * rng.uniform(0.1, 3.0)
        J = np.array(flux_point(g[0], g[1], g[2], 1.0, EPS4, 1.0, 0.0))
        ref = fd_gradient(lambda v: energy_3d(v, 1.0, EPS4), g)
        assert np.allclose(J, ref, rtol=1e-7, atol=1e-9 * np.abs(g).max())


def test_cubic_form_reduces_to_cos4theta_in_2d():
    # n_x⁴ + n_y⁴ = ¾ + ¼ cos 4θ: the 3D form is the 2D one at n_z = 0 (identity, exact to round-off)
    for th in np.linspace(0, 2 * np.pi, 37):
        a = aniso_point(math.cos(th), math.sin(th), 0.0, EPS4, 1.0, 0.0)
        assert a == pytest.approx(1.0 + EPS4 * math.cos(4 * th), abs=1e-14)
    lo, hi = anisotropy_range(EPS4, 3)
    assert aniso_point(1.0, 1.0, 1.0, EPS4, 1.0, 0.0) == pytest.approx(lo, abs=1e-14)
    assert aniso_point(0.0, 0.0, 2.0, EPS4, 1.0, 0.0) == pytest.approx(hi, abs=1e-14)


def test_stiffness_bound():
    # isotropic: Hessian of ½W0²|g|² is W0² I
    assert stiffness_max(1.5, 0.0, 2) == pytest.approx(2.25, rel=1e-8)
    # 2D Kobayashi: tangential stiffness a² + a'² + a a'' is largest at θ = π/4 where
    # a = 1 − ε, a' = 0, a'' = 16ε: (1 − ε)² + 16ε(1 − ε)
    e = EPS4
    assert stiffness_max(1.0, e, 2) == pytest.approx((1 - e) ** 2 + 16 * e * (1 - e), rel=1e-6)


def _sympy_divergence(W0, eps4, theta0):
    sp = pytest.importorskip("sympy")
    x, y, p, q = sp.symbols("x y p q", real=True)
    r = sp.sqrt(x**2 + y**2)
    phi = sp.tanh((r - 6) / 2) + sp.Rational(1, 10) * sp.sin(x / 3) * sp.cos(y / 4)
    a = 1 + eps4 * sp.cos(4 * (sp.atan2(q, p) - theta0))
    A = W0**2 * a**2 * (p**2 + q**2) / 2
    gx, gy = sp.diff(phi, x), sp.diff(phi, y)
    Jx = sp.diff(A, p).subs({p: gx, q: gy}, simultaneous=True)
    Jy = sp.diff(A, q).subs({p: gx, q: gy}, simultaneous=True)
    div = sp.diff(Jx, x) + sp.diff(Jy, y)
    return sp.lambdify((x, y), phi, "numpy"), sp.lambdify((x, y), div, "numpy", cse=True)


def test_discrete_divergence_converges_to_variational_derivative():
    """The kernel's ∇·(W²∇φ) + anisotropic terms equal −δF/δφ of F = ∫½W(n)²|∇φ|², second order."""
    W0, th0 = 1.0, 0.3
    f_phi, f_div = _sympy_divergence(W0, EPS4, th0)
    errs = []
    for n in (64, 128):
        L = 20.0
        dx = L / n
        # padded grid: ghosts carry the exact field (no boundary condition involved)
        c = (np.arange(n + 2) - 0.5) * dx - L / 2
        X, Y = np.meshgrid(c, c, indexing="ij")
        p = np.ascontiguousarray(f_phi(X, Y)[:, :, None] * np.ones((1, 1, 3)))
        out = np.zeros_like(p)
        div_flux_field(p, out, 1.0 / dx, W0**2, EPS4, math.cos(th0), math.sin(th0), False)
        ref = f_div(X[1:-1, 1:-1], Y[1:-1, 1:-1])
        R = np.hypot(X[1:-1, 1:-1], Y[1:-1, 1:-1])
        band = np.abs(R - 6) < 2.5  # the interface, where |∇φ| ≥ 0.1 (n well defined)
        errs.append(np.abs(out[1:-1, 1:-1, 1] - ref)[band].max() / np.abs(ref[band]).max())
    # second-order stencil: halving Δx divides the error by 4 (3.4..4.6 allows the O(Δx⁴) rest)
    assert 3.4 < errs[0] / errs[1] < 4.6, errs
    assert errs[1] < 5e-3, errs
