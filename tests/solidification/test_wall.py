"""A flat front growing from a cooled wall ([wall] Dirichlet U) against the two-phase
Neumann solution of the Stefan problem: Karma–Rappel with λ = D τ0/(a₂ W0²) has no
kinetic undercooling and a flat front no capillary undercooling, so the thin-interface
limit is the classical Stefan problem."""
import math

import pytest

from mesosteel.config import load_case
from mesosteel.pf.solidification import neumann_front
from mesosteel.registry import get_model_class


def test_neumann_root_satisfies_the_stefan_condition():
    from scipy.special import erf, erfc

    Uw, Um = -1.0, 0.1
    k = neumann_front(Uw, Um, 1.0, 1.0) / 2.0
    # front speed k sqrt(D/t) = D (U'_solid − U'_liquid) at the front, here with D = t = 1
    lhs = k
    rhs = (-Uw * math.exp(-k * k) / (math.sqrt(math.pi) * erf(k))
           - Um * math.exp(-k * k) / (math.sqrt(math.pi) * erfc(k)))
    assert lhs == pytest.approx(rhs, rel=1e-10)


@pytest.mark.parametrize("U_melt", [-0.1, 0.1])
def test_shell_grows_as_neumann(U_melt):
    D = 2.0
    case = load_case({
        "model": "solidification", "run": {"steps": 1},
        "grid": {"shape": [200, 4], "spacing": 0.8, "boundary": {"x": "noflux", "y": "periodic"}},
        "solidification": {"diffusivity": D, "eps4": 0.0, "undercooling": U_melt},
        "seed": {"shape": "slab", "radius": 4.0}, "wall": {"axis": "x", "U": [-1.0, U_melt]}})
    m = get_model_class(case.model)(case)
    m.advance(int(round(120.0 / m.dt)))
    s, est = m.shell_thickness(), m.shell_estimate()
    # measured −0.6 % (undercooled) and similar for the superheated melt: the residual is the
    # start-up transient of the tanh seed; 2 % bounds it with room for the W0/s ~ 5 % interface width
    assert s == pytest.approx(est, rel=0.02)
    assert s > 2.5 * 4.0                     # it really grew (from 4 W0)
