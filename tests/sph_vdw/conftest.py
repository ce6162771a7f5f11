import pytest

from mesosteel.config import load_case
from mesosteel.sph.vdw import VdwSPH

#: a small drop in vacuum: 14 x 14 particles of the thesis' lattice (Δx = 0.75, m = 0.6,
#: T0 = 0.2, ā = 1.018226, b̄ = 0.3), Lucy kernel with support 1.5 (H = 3) so that the drop
#: (R ≈ 3.5) has a core deeper than a support; dt = 0.008 (the viscous limit at t = 0 is 0.0081)
SMALL_DROP = {"lattice.counts": [14, 14], "sph.h": 1.5, "run.dt": 0.008,
              "equilibrium.min_steps": 500, "equilibrium.window_steps": 100}


def vdw_model(case="vdw_drop_vacuum", **overrides):
    return VdwSPH(load_case(case, overrides=overrides))


@pytest.fixture(scope="module")
def relaxed_drop():
    """The small drop run to the equilibrium criterion (about 5000 steps, a few seconds),
    with the total entropy recorded after every chunk of 100 steps."""
    m = vdw_model(**SMALL_DROP)
    entropy = [m.sprod.sum()]
    energy = [m.energies()["total_energy"]]
    while not m.finished and m.step < 20000:
        m.advance(100)
        entropy.append(m.sprod.sum())
        energy.append(m.energies()["total_energy"])
    return m, entropy, energy
