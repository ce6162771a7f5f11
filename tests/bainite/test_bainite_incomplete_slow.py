"""The incomplete reaction (slow: the reduced 32^3 case runs ~2e4 steps, minutes)."""
import pytest

from mesosteel.config import load_case
from mesosteel.registry import get_model_class


@pytest.mark.slow
def test_incomplete_reaction_stops_at_T0_prime():
    case = load_case("bainite_incomplete_reaction")
    m = get_model_class("bainite")(case)
    idle = 0
    while m.step < case.run.steps and idle < 3000:
        n0, f0 = m.n_plates, m.bainite_fraction()
        m.advance(500)
        growing = m.active[m.n_grains + 1:m.n_grains + 1 + m.n_plates].sum()
        idle = idle + 500 if (growing == 0 and (m.n_plates, m.bainite_fraction()) == (n0, f0)) else 0
    s = m.summary()
    x_t0p = m.db.t0(m.T, stored_energy=400.0)
    # the residual austenite stops within 10% of x_T0' (the issue's tolerance: the last
    # sub-units overshoot, and carbon trapped in films may exceed T0', thesis App. E)
    assert s["x_austenite_mean"] == pytest.approx(x_t0p, rel=0.10)
    lever = (x_t0p - s["x_mean"]) / (x_t0p - s["x_ferrite_mean"])
    assert s["bainite_fraction"] == pytest.approx(lever, rel=0.10)
    assert abs(s["carbon_rel_change"]) < 1e-10
