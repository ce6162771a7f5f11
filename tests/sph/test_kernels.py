"""Kernels: unity condition (Eq. 4.32) in 1D/2D/3D, gradients vs finite differences."""
import numpy as np
import pytest
from scipy.integrate import quad

from mesosteel.sph.kernels import KERNELS, kernel_dwdr, kernel_w

NAMES = sorted(KERNELS)
H = 0.37  # an arbitrary smoothing length [m], so that h-scaling errors would show


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_unity_radial(name, dim):
    """∫ W dV = 1 by adaptive quadrature of the radial profile (independent of App. C)."""
    k = KERNELS[name]
    R = k.support * H
    shell = {1: lambda r: 2.0, 2: lambda r: 2 * np.pi * r, 3: lambda r: 4 * np.pi * r * r}[dim]
    val, err = quad(lambda r: shell(r) * k.w(r, H, dim), 0.0, R, points=[H] if H < R else None,
                    epsabs=1e-13, epsrel=1e-12, limit=200)
    # quadrature of a piecewise polynomial: exact to ~1e-12
    assert val == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_unity_lattice_sum(name, dim):
    """Σ_j W(x_j) Δx^d over a fine Cartesian lattice (midpoint rule in d dimensions) → 1."""
    k = KERNELS[name]
    R = k.support * H
    n = {1: 4001, 2: 401, 3: 81}[dim]
    x = np.linspace(-R, R, n)
    dx = x[1] - x[0]
    grids = np.meshgrid(*([x] * dim), indexing="ij")
    r = np.sqrt(sum(g * g for g in grids)).ravel()
    w = np.array([k.w(ri, H, dim) for ri in r]) if dim < 3 else np.vectorize(lambda ri: k.w(ri, H, dim))(r)
    # midpoint-rule error for a C0/C1 kernel at n points across the support: O(dx^2) ~ 1e-3 in 3D
    tol = {1: 1e-5, 2: 1e-3, 3: 5e-3}[dim]
    assert w.sum() * dx**dim == pytest.approx(1.0, abs=tol)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_gradient_matches_finite_difference(name, dim):
    k = KERNELS[name]
    R = k.support * H
    eps = 1e-6 * H
    # avoid r = 0 (the hyperbolic spline's gradient jumps there) and the breakpoints
    rs = np.linspace(0.013 * R, 0.997 * R, 97)
    for r in rs:
        fd = (k.w(r + eps, H, dim) - k.w(r - eps, H, dim)) / (2 * eps)
        an = k.dwdr(r, H, dim)
        # central difference error O(eps^2 W''') plus round-off ~1e-16 W / eps
        assert an == pytest.approx(fd, rel=1e-5, abs=1e-6 * k.w(0.0, H, dim) / H)


@pytest.mark.parametrize("name", NAMES)
def test_compact_positive_monotonic_and_dispatch(name):
    k = KERNELS[name]
    R = k.support * H
    rs = np.linspace(0.0, 1.2 * R, 301)
    for dim in (1, 2, 3):
        w = np.array([k.w(r, H, dim) for r in rs])
        dw = np.array([k.dwdr(r, H, dim) for r in rs])
        assert np.all(w[rs >= R] == 0.0) and np.all(dw[rs >= R] == 0.0)
        assert np.all(w >= 0.0)
        assert np.all(np.diff(w) <= 1e-14)
        assert np.all(dw <= 0.0)
        wd = np.array([kernel_w(k.code, r, H, dim) for r in rs])
        dwd = np.array([kernel_dwdr(k.code, r, H, dim) for r in rs])
        np.testing.assert_array_equal(w, wd)
        np.testing.assert_array_equal(dw, dwd)


@pytest.mark.parametrize("name", NAMES)
def test_continuous_at_breakpoints(name):
    k = KERNELS[name]
    for dim in (1, 2, 3):
        for rb in (H, 2 * H):
            if rb > k.support * H:
                continue
            lo, hi = rb * (1 - 1e-12), rb * (1 + 1e-12)
            assert k.w(lo, H, dim) == pytest.approx(k.w(hi, H, dim), abs=1e-9 / H**dim)
