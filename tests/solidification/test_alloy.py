"""The isothermal dilute-alloy model (``solidification.model = "alloy"``, Karma 2001 /
Echebarria et al. 2004) against the one-sided planar diffusion solution (Zener): a flat
front from a wall into a melt of supersaturation Ω advances as s = 2λ√(D t) with
Ω = √π λ e^{λ²} erfc(λ); the solid left behind has the equilibrium composition k c_l⁰
(the anti-trapping current removes solute trapping); total solute is conserved."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import erfc

from mesosteel.config import load_case
from mesosteel.registry import get_model_class

OMEGA, K, D = 0.5, 0.15, 2.0


def zener_lambda(omega):
    return brentq(lambda l: math.sqrt(math.pi) * l * math.exp(l * l) * erfc(l) - omega, 1e-9, 5.0)


@pytest.fixture(scope="module")
def planar():
    case = load_case({
        "model": "solidification", "run": {"steps": 1},
        "grid": {"shape": [220, 4], "spacing": 0.8, "boundary": {"x": "noflux", "y": "periodic"}},
        "solidification": {"model": "alloy", "partition": K, "diffusivity": D, "eps4": 0.0, "undercooling": -OMEGA},
        "seed": {"shape": "slab", "radius": 4.0}})
    m = get_model_class(case.model)(case)
    g = m.grid
    lam = zener_lambda(OMEGA)
    phi = g.interior(m.fields["phi"])
    s0 = 0.5 * (phi[:, 0] + 1.0).sum() * g.spacing
    t0 = (s0 / (2 * lam)) ** 2 / D
    # the similarity solution at t0 as the initial melt (the solid at U = 0, c_s = k c_l⁰)
    x = (np.arange(g.shape[0]) + 0.5) * g.spacing
    Ul = np.where(x > s0, -OMEGA + OMEGA * erfc(x / (2 * math.sqrt(D * t0))) / erfc(lam), 0.0)
    g.interior(m.fields["U"])[:] = (Ul * 0.5 * (1.0 - phi[:, 0]))[:, None]
    g.fill(m.fields["U"])
    c0 = m.solute()
    m.advance(int(round(160.0 / m.dt)))
    return m, lam, t0, c0


def test_front_follows_zener(planar):
    m, lam, t0, _ = planar
    g = m.grid
    s = 0.5 * (g.interior(m.fields["phi"])[:, 0] + 1.0).sum() * g.spacing
    # measured −0.9 % (s = 15.8 against 16.0 at t = 160): the thin-interface limit at
    # W0/s ≈ 0.06; 2 % leaves room for the tanh profile's start-up
    assert s == pytest.approx(2 * lam * math.sqrt(D * (m.time + t0)), rel=0.02)


def test_solid_has_the_equilibrium_composition(planar):
    m, *_ = planar
    g = m.grid
    phi = g.interior(m.fields["phi"])[:, 0]
    U = g.interior(m.fields["U"])[:, 0]
    c = 0.5 * (1 + K - (1 - K) * phi) * (1 + (1 - K) * U)
    grown = (np.arange(phi.size) + 0.5) * g.spacing
    sel = (grown > 6.0) & (grown < 10.0)          # solid grown during the run, away from the front
    # without anti-trapping the solid would be enriched well above k (solute trapping at
    # W0 v/D ~ 0.02 is a few %); measured 0.149
    assert np.all(np.abs(c[sel] / K - 1.0) < 0.02)


def test_solute_is_conserved(planar):
    m, _, _, c0 = planar
    # flux form with no-flux walls; the φ/U splitting of the explicit step costs ~1e-5
    assert abs(m.solute() / c0 - 1.0) < 1e-4
