"""Polycrystals, ids, nucleation schedule, stress, the thermodynamic K path and restarts."""
import sys
import types

import numpy as np
import pytest

from mesosteel.errors import CaseError
from mesosteel.pf.microstructure import boundary_mask, grain_ids, voronoi_labels
from mesosteel.pf.nucleation import seed_profile

from martensite_helpers import THESIS_EULER_1, THESIS_EULER_2, make_model


def test_seed_profile_app_d():
    r = np.array([0.0, 1.0, 1.5, 2.0, 3.0, 3.99, 4.0, 6.0])
    expect = [1.0, 1.0, 2 / (1 + np.exp(0.5)), 2 / (1 + np.e), 2 / (1 + np.exp(2)), 2 / (1 + np.exp(2.99)), 0, 0]
    np.testing.assert_allclose(seed_profile(r), expect, rtol=1e-15)


def test_voronoi_and_boundaries():
    lab = voronoi_labels((10, 10, 10), [[2, 2, 2], [7, 7, 7]])
    # the bisector of the two seeds is the plane x + y + z = 13.5
    i, j, k = np.indices((10, 10, 10))
    np.testing.assert_array_equal(lab, np.where(i + j + k < 13.5, 1, 2))
    ids = grain_ids(lab)
    assert np.all(ids[0] == 0) and np.all(ids[-1] == 0) and np.all(ids[:, :, 0] == 0)
    bm = boundary_mask(lab)
    # every interior cell with a differently labelled +face neighbour is a boundary cell
    assert bm[3, 3, 7] and lab[3, 3, 7] == 1 and lab[3, 3, 8] == 2
    assert not bm[3, 3, 3]


def _two_grains(n=32, **nuc):
    return make_model({
        "grid": {"shape": [n, n, n]},
        "microstructure": {"grains": 2, "grain_seeds": [[8, 8, 8], [24, 24, 24]],
                           "orientations": [THESIS_EULER_1, THESIS_EULER_2]},
        "nucleation": nuc,
        "run": {"seed": 3},
    })


def test_plates_stay_in_their_grain_and_never_take_each_others_cells():
    m = _two_grains(boundary_every=6, boundary_max=8)
    ids_mid = None
    for chunk in range(4):
        m.advance(40)
        ids = m.grid.interior(m.ids).copy()
        plate = ids > m.n_grains
        # a plate never crosses a grain boundary: all its cells lie in its parent's grain
        assert np.all(m.labels[plate] == m.parent[ids[plate]])
        if ids_mid is not None:
            # ids only ever change austenite -> plate: a plate never enters another plate
            was_plate = ids_mid > m.n_grains
            np.testing.assert_array_equal(ids[was_plate], ids_mid[was_plate])
            # boundary cells stay boundary cells once the nuclei are placed
            assert np.all(ids[ids_mid == 0] == 0)
        if chunk >= 1:
            ids_mid = ids
    assert m.n_plates == 8
    assert (m.grid.interior(m.phi) > 0.5).sum() > 500  # something grew
    # plates next to each other: where two different plates touch, phi of neither is
    # forced into the other (each cell has one id)
    t = m.plates()
    assert set(t["parent_grain"]) <= {1, 2}


def test_boundary_nucleation_schedule():
    m = make_model({"grid": {"shape": [24, 24, 24]},
                    "nucleation": {"boundary_every": 20, "boundary_max": 3, "boundary_start": 10}})
    assert m.n_plates == 0
    m.advance(100)
    t = m.plates()
    np.testing.assert_array_equal(t["nucleation_step"], [10, 30, 50])
    # each nucleus sits on a boundary cell (here: a domain face)
    for x, y, z in zip(t["nucleus_x"], t["nucleus_y"], t["nucleus_z"]):
        assert 0 in (x, y, z) or 23 in (x, y, z)


def test_restart_is_bit_for_bit():
    kw = dict(boundary_every=7, boundary_max=5)
    a = _two_grains(24, **kw)
    a.advance(30)
    state = {k: np.array(v, copy=True) for k, v in a.checkpoint_arrays().items()}
    rng = a.rng_state()
    a.advance(30)
    b = _two_grains(24, **kw)
    b.restore_arrays(state)
    b.set_rng_state(rng)
    b.step, b.time = 30, 30 * b.dt
    b.advance(30)
    np.testing.assert_array_equal(a.phi, b.phi)
    np.testing.assert_array_equal(a.ids, b.ids)
    assert a.n_plates == b.n_plates == 5


def test_best_variant_and_stress_coefficients():
    sig = [[0, 0, 0], [0, 0, 0], [0, 0, 1e9]]
    m = make_model({"grid": {"shape": [20, 20, 20]}, "material": {"shear_modulus_Pa": 72e9},
                    "microstructure": {"orientations": [THESIS_EULER_1]},
                    "stress": {"sigma_Pa": sig},
                    "nucleation": {"seeds": [{"position": [10, 10, 10], "variant": "best"}]}})
    A = m.variant_operators(1)
    U = [m._coefficients(a)[2] + 2 * m._coefficients(a)[3] for a in A]
    assert m.plate_variant[0] == int(np.argmax(U)) + 1
    # sigma_N of a uniaxial stress s e_z e_z is s (n.e_z)^2, n the habit-plane normal
    # (the predicted normal: H is a scaled rotation to 1e-6)
    n = m.plate_normal_pred[0]
    assert m.plate_sigma_N[0] == pytest.approx(1e9 * n[2] ** 2, rel=1e-5)
    c, r, sN2, t = m._coefficients(A[m.plate_variant[0] - 1])
    # Eq. D-28 root and the plate coefficients agree: C3/C1 = c/a
    assert c[2] / c[0] == pytest.approx(r, rel=1e-9)
    # a stress makes the time step smaller (larger coefficients), never larger
    m0 = make_model({"grid": {"shape": [20, 20, 20]}, "material": {"shear_modulus_Pa": 72e9}})
    assert m.dt_limit <= m0.dt_limit


def test_K_from_thermodynamics_is_used(monkeypatch):
    """The optional path: K = mesosteel.thermo.FeC().driving_force(x, T, molar_volume=...)."""
    calls = {}

    class FakeFeC:
        def driving_force(self, x, T, molar_volume):
            calls["args"] = (x, T, molar_volume)
            return -3.6e9

    fake = types.ModuleType("mesosteel.thermo")
    fake.FeC = FakeFeC
    monkeypatch.setitem(sys.modules, "mesosteel.thermo", fake)
    m = make_model({"grid": {"shape": [12, 12, 12]},
                    "material": {"K_J_m3": None, "carbon_mole_fraction": 0.0111, "temperature_K": 673.15,
                                 "molar_volume_m3": 1.0e-6}})
    assert calls["args"] == (0.0111, 673.15, 1.0e-6)
    assert m.K == -3.6e9
    FakeFeC.driving_force = lambda self, x, T, molar_volume: 100.0
    with pytest.raises(CaseError, match="carbon_mole_fraction"):
        make_model({"grid": {"shape": [12, 12, 12]},
                    "material": {"K_J_m3": None, "carbon_mole_fraction": 0.0111}})


def test_range_check_names_the_cell():
    from mesosteel.errors import ModelRangeError

    m = make_model({"grid": {"shape": [12, 12, 12]}})
    m.check()
    m.phi[3, 4, 5] = 1.5
    with pytest.raises(ModelRangeError, match=r"phi left \[-0.1, 1.1\].*cell \(2, 3, 4\)"):
        m.check()


def test_voronoi_kernel_matches_kdtree():
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(0)
    seeds = rng.random((20, 3)) * [13, 11, 9]
    lab = voronoi_labels((13, 11, 9), seeds)
    pts = np.indices((13, 11, 9)).reshape(3, -1).T.astype(float)
    d, idx = cKDTree(seeds).query(pts, k=2)
    clear = d[:, 1] - d[:, 0] > 1e-9  # away from exact ties
    assert np.array_equal(lab.ravel()[clear], idx[clear, 0] + 1)
    many = rng.random((80, 3)) * [13, 11, 9]  # k-d tree path
    lab2 = voronoi_labels((13, 11, 9), many)
    assert lab2.min() >= 1 and lab2.max() <= 80


def test_K_from_the_thermo_module():
    """With mesosteel.thermo (Gustafson 1985) and 1.0e-6 m3/mol, K at 673.15 K is docs/thesis-notes.md §1.4's
    -1780 and -1336 J/mol Fe x 1e6 for x = 0.0111 and 0.0211 (quoted to 4 digits: 1 J/mol)."""
    pytest.importorskip("mesosteel.thermo")
    for x, K_ref in ((0.0111, -1780e6), (0.0211, -1336e6)):
        m = make_model({"grid": {"shape": [12, 12, 12]},
                        "material": {"K_J_m3": None, "carbon_mole_fraction": x, "temperature_K": 673.15,
                                     "molar_volume_m3": 1.0e-6, "shear_modulus_Pa": 67e9}})
        assert abs(m.K - K_ref) < 1e6
        assert 0 < m.aspect0 < 0.0455


def test_best_variant_needs_a_stress():
    with pytest.raises(CaseError, match="best"):
        make_model({"grid": {"shape": [12, 12, 12]},
                    "nucleation": {"seeds": [{"position": [6, 6, 6], "variant": "best"}]}})
