"""The Landau polynomials of thesis §3.2 against their defining properties, found
numerically (not from the closed forms they are tested against)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from mesosteel.pf import landau

A, B, C, T1 = 1.0, 5.0, 1.0, 10.0


def _sign_changes_of_derivative(T):
    eta = np.linspace(-3, 3, 600001)
    s = np.sign(np.gradient(landau.devonshire(eta, T, A, B, C, T1), eta))
    s = s[s != 0]  # a grid point exactly at a stationary point is not a second crossing
    return int(np.count_nonzero(np.diff(s) != 0))


@pytest.mark.parametrize("T, n", [(8.0, 3), (12.0, 5), (17.0, 5), (19.0, 1)])
def test_number_of_stationary_points(T, n):
    """Eq. 3.8 and the text: three below T1, five between T1 and T2 (= 18.33), one above."""
    assert _sign_changes_of_derivative(T) == n
    assert len(landau.devonshire_extrema(T, A, B, C, T1)) == n


def test_extrema_are_stationary():
    for T in (8.0, 12.0, 17.0):
        for e in landau.devonshire_extrema(T, A, B, C, T1):
            h = 1e-6
            d = (landau.devonshire(e + h, T, A, B, C, T1) - landau.devonshire(e - h, T, A, B, C, T1)) / (2 * h)
            assert abs(d) < 1e-6


def test_t3_makes_the_wells_equally_deep_and_t2_ends_them():
    T2, T3 = landau.devonshire_temperatures(A, B, C, T1)
    well = minimize_scalar(lambda e: float(landau.devonshire(e, T3, A, B, C, T1)), bounds=(0.5, 3.0),
                           method="bounded", options={"xatol": 1e-12})
    assert well.fun == pytest.approx(0.0, abs=1e-9)  # f(η*, T3) = f(0, T3) = f0 = 0
    assert _sign_changes_of_derivative(T2 - 1e-3) == 5 and _sign_changes_of_derivative(T2 + 1e-3) == 1


def test_landau_minimum_moves_off_zero_below_t1():
    """Eq. 3.2: minimum at 0 above T1, at ±sqrt(a2 (T1 − T)/(2 a4)) below."""
    for T in (12.0, 6.0):
        res = minimize_scalar(lambda e: float(landau.landau(e, T, 0.05, 0.5, 10.0)), bounds=(0.0, 2.0),
                              method="bounded", options={"xatol": 1e-10})
        expected = np.sqrt(0.05 * (10.0 - T) / (2 * 0.5)) if T < 10 else 0.0
        assert res.x == pytest.approx(expected, abs=1e-5)


def test_234_is_not_symmetric():
    eta = np.linspace(0.1, 0.8, 8)
    assert not np.allclose(landau.landau_234(eta, 9.0, 0.05, 0.5, 1.0, T1), landau.landau_234(-eta, 9.0, 0.05, 0.5, 1.0, T1))
