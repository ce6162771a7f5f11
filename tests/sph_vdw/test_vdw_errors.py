"""Clear one-line errors when the vdW state leaves its range (ρb̄ ≥ 1, T ≤ 0)."""
from __future__ import annotations

import pytest

from mesosteel.errors import CaseError, ModelRangeError

from .conftest import vdw_model


def test_initial_lattice_beyond_the_covolume_is_a_case_error():
    with pytest.raises(CaseError, match="lattice.spacing"):
        vdw_model(**{"lattice.counts": [6, 6], "lattice.spacing": 0.3})


def test_temperature_not_positive_names_particle_and_step():
    m = vdw_model(**{"lattice.counts": [6, 6]})
    m.advance(3)
    m.u[7] = -50.0  # far below −ρ^a: T < 0 at the next evaluation
    with pytest.raises(ModelRangeError) as err:
        m.advance(2)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith("temperature is not positive") and "particle 7" in msg and "step 4" in msg


def test_covolume_limit_names_particle_and_step():
    m = vdw_model(**{"lattice.counts": [6, 6]})
    # pile 15 particles onto particle 0: ρ ≈ 16 m W(0, h) = 3.8 > 1/b̄ = 3.33
    m.pos[1:16] = m.pos[0] + 1e-3 * (m.pos[1:16] - m.pos[0])
    with pytest.raises(ModelRangeError) as err:
        m.advance(1)
    msg = str(err.value)
    assert "\n" not in msg and "co-volume" in msg and "step 1" in msg and "particle" in msg
    assert err.value.index[0] < 16
