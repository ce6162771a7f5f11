"""Maxwell construction of the vdW fluid against independent checks: the equal-area rule
as a quadrature of P(v), the analytic critical point, and the law of corresponding states."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from mesosteel.sph.maxwell import chemical_potential, critical_point, maxwell, pressure, spinodals

A, B, K = 1.018226, 0.3, 1.0  # the thesis' parameters (§4.10.4)


@pytest.mark.parametrize("T", [0.2, 0.3, 0.5, 0.63, 0.8, 0.95])
def test_equal_area_and_equal_pressure(T):
    mx = maxwell(T, A, B, K)
    # both roots lie on the isobar P_sat; P is a difference of two terms of size āρ², so
    # the round-off scale is 1e-15 āρ² (1e-12 of it leaves a wide margin)
    for rho in (mx.rho_vapour, mx.rho_liquid):
        assert abs(float(pressure(rho, T, A, B, K)) - mx.pressure) <= 1e-12 * A * rho**2 + 1e-12 * mx.pressure
    # equal chemical potentials (to round-off of μ ~ O(1))
    dmu = float(chemical_potential(mx.rho_liquid, T, A, B, K) - chemical_potential(mx.rho_vapour, T, A, B, K))
    assert abs(dmu) < 1e-9
    # independent check: Maxwell's equal areas, ∫ (P(v) − P_sat) dv = 0 from v_l to v_v,
    # v = 1/ρ, by adaptive quadrature of the two lobes either side of the middle root v*
    # (in x = ln v: v_v/v_l reaches 1e6 at T = 0.2)
    from scipy.optimize import brentq

    s1, s2 = spinodals(T, A, B, K)
    f = lambda x: (float(pressure(np.exp(-x), T, A, B, K)) - mx.pressure) * np.exp(x)  # noqa: E731
    xm = brentq(lambda x: float(pressure(np.exp(-x), T, A, B, K)) - mx.pressure, np.log(1 / s2), np.log(1 / s1))
    liquid_lobe, _ = quad(f, np.log(1 / mx.rho_liquid), xm, epsabs=0, epsrel=1e-12, limit=200)
    vapour_lobe, _ = quad(f, xm, np.log(1 / mx.rho_vapour), epsabs=0, epsrel=1e-12, limit=200)
    assert liquid_lobe < 0 < vapour_lobe
    assert abs(liquid_lobe + vapour_lobe) < 1e-8 * abs(liquid_lobe)
    assert mx.rho_vapour < s1 < 1 / (3 * B) < s2 < mx.rho_liquid < 1 / B


def test_critical_point_is_the_inflection_point():
    Tc, rc, Pc = critical_point(A, B, K)
    assert Tc == pytest.approx(8 * A / (27 * B * K), rel=1e-15)
    # ∂P/∂ρ = ∂²P/∂ρ² = 0 at (ρ_c, T_c): central differences, step 1e-4 (error O(step²))
    e = 1e-4
    p = lambda r: float(pressure(r, Tc, A, B, K))  # noqa: E731
    assert abs((p(rc + e) - p(rc - e)) / (2 * e)) < 1e-7
    assert abs((p(rc + e) - 2 * p(rc) + p(rc - e)) / e**2) < 1e-5
    assert p(rc) == pytest.approx(Pc, rel=1e-12)
    # just below T_c both branches close on ρ_c: Δρ ∝ sqrt(1 − T/T_c) (mean-field exponent 1/2)
    widths = []
    for eps in (1e-4, 1e-6):
        mx = maxwell(Tc * (1 - eps), A, B, K)
        widths.append(mx.rho_liquid - mx.rho_vapour)
        assert mx.rho_vapour < rc < mx.rho_liquid
    assert widths[0] / widths[1] == pytest.approx(10.0, rel=0.01)  # sqrt(1e-4/1e-6)
    with pytest.raises(ValueError, match="critical"):
        maxwell(1.01 * Tc, A, B, K)


def test_corresponding_states():
    """The reduced coexistence curve ρ/ρ_c(T/T_c) is universal for the vdW fluid."""
    for Tr in (0.3, 0.7, 0.9):
        ref = maxwell(Tr * critical_point(A, B, K)[0], A, B, K)
        other = maxwell(Tr * critical_point(2.0, 0.5, 0.7)[0], 2.0, 0.5, 0.7)
        assert ref.rho_liquid * 3 * B == pytest.approx(other.rho_liquid * 3 * 0.5, rel=1e-10)
        assert ref.rho_vapour * 3 * B == pytest.approx(other.rho_vapour * 3 * 0.5, rel=1e-8)
