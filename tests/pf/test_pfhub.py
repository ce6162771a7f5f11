"""PFHub benchmarks: BM7 (manufactured solution, convergence order) and BM1 (spinodal
decomposition: monotone free energy, mass conservation, the published F(0))."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from mesosteel.config import load_case
from mesosteel.pf.allen_cahn import AllenCahn
from mesosteel.pf.cahn_hilliard import CahnHilliard
from mesosteel.pf.allen_cahn import bm7_error
from mesosteel.pf.verification import bm7_case, bm7_exact, bm7_source, observed_order


def test_bm7_source_solves_the_equation_symbolically():
    """The closed-form source equals ∂η/∂t + f'(η) − κ∇²η of the exact solution, derived
    here independently with SymPy."""
    sp = pytest.importorskip("sympy")
    x, y, t = sp.symbols("x y t", real=True)
    kappa = sp.Rational(4, 10000)
    A1, B1, A2, B2, C2 = sp.Rational(75, 10000), 8 * sp.pi, sp.Rational(3, 100), 22 * sp.pi, sp.Rational(625, 10000) * sp.pi
    alpha = sp.Rational(1, 4) + A1 * t * sp.sin(B1 * x) + A2 * sp.sin(B2 * x + C2 * t)
    eta = (1 - sp.tanh((y - alpha) / sp.sqrt(2 * kappa))) / 2
    S = sp.diff(eta, t) + 4 * eta * (eta - 1) * (eta - sp.Rational(1, 2)) - kappa * (sp.diff(eta, x, 2) + sp.diff(eta, y, 2))
    f = sp.lambdify((x, y, t), S, "numpy")
    rng = np.random.default_rng(0)
    X, T = rng.random(200), 8 * rng.random(200)
    Y = 0.25 + 0.05 * (rng.random(200) - 0.5)  # near the interface, where S is large
    ours = bm7_source(X, Y, T, 4e-4)
    assert np.allclose(ours, f(X, Y, T), rtol=1e-9, atol=1e-9 * np.abs(ours).max())


def test_bm7_initial_condition_is_exact_solution():
    m = AllenCahn(load_case(bm7_case(64)))
    assert m.exact_error_l2() < 1e-15


def test_bm7_second_order_in_space():
    """Three grids with L2 in PFHub's range [1e-4, 5e-3]; dt at 0.9x the stability limit
    (∝ dx²), whose time error is < 1% of the spatial error here. Observed order within 0.2
    of 2 (the issue's criterion)."""
    sizes = [128, 256, 512]
    errors = []
    for n in sizes:
        m = AllenCahn(load_case(bm7_case(n)))
        steps = math.ceil(8.0 / m.dt)
        errors.append(bm7_error(n, 8.0 / steps))
    assert all(1e-4 <= e <= 5e-3 for e in errors), errors
    p = observed_order(sizes, errors)
    assert abs(p - 2.0) < 0.2, (p, errors)


BM1 = {
    "model": "cahn_hilliard",
    "run": {"steps": 3000, "output_every": 100},
    "grid": {"shape": [200, 200], "spacing": 1.0, "boundary": "periodic"},
    "cahn_hilliard": {"mobility": 5.0, "kappa": 2.0, "well": {"height": 5.0, "a": 0.3, "b": 0.7}},
    "initial": {"type": "pfhub_bm1", "value": 0.5, "epsilon": 0.01},
}


def test_bm1_initial_free_energy_matches_pfhub():
    """PFHub's reference first row is F(0) = 319.0337102 (their discretisation); ours is a
    cell-centred sum with the periodic wrap of the non-periodic IC (pfhub#1410), so agreement
    is to the discretisation error, taken as 0.1 %."""
    m = CahnHilliard(load_case(BM1))
    assert m.free_energy() == pytest.approx(319.0337102, rel=1e-3)


def test_bm1_free_energy_decreases_and_mass_is_conserved():
    case = copy.deepcopy(BM1)
    case["grid"]["shape"] = [64, 64]
    m = CahnHilliard(load_case(case))
    mass0 = m.fields["c"][1:-1, 1:-1, 1:-1].sum()
    energies = [m.free_energy()]
    for _ in range(30):
        m.advance(400)
        energies.append(m.free_energy())
    assert np.all(np.diff(energies) < 0), "free energy must decrease monotonically"
    assert energies[-1] < 0.8 * energies[0]  # the decomposition actually happened
    mass = m.fields["c"][1:-1, 1:-1, 1:-1].sum()
    assert abs(mass - mass0) / mass0 < 1e-12
    c = m.fields["c"][1:-1, 1:-1, 1]
    assert c.max() > 0.6 and c.min() < 0.4  # phases separated toward 0.3 / 0.7
