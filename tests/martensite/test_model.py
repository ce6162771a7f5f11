"""The martensite model: growth, symmetry, the predicted habit-plane normal, ids."""
import numpy as np
import pytest

from mesosteel.crystal import cube_rotations
from mesosteel.errors import CaseError
from mesosteel.model import GridFrame
from mesosteel.pf.martensite_analysis import analyse_plates

from martensite_helpers import THESIS_EULER_1, make_model, single_plate

# Grid and step count of the fast tests: a 40^3 grid and 150 steps grow the App. D seed
# into a plate of ~3000 cells (semi-axes ~2.5 x 17 x 17 cells), clear of the domain faces.
N, STEPS = 40, 150


def test_registered_and_frame():
    m = single_plate(N)
    assert m.dt <= m.dt_limit
    f = m.frame()
    assert isinstance(f, GridFrame)
    assert set(f.fields) == {"phi", "grain_id", "driving_force"}
    assert f.shape == (N, N, N) and f.length_unit == "m"
    assert f.spacing == pytest.approx((0.5 * 14.3e-9,) * 3)
    # domain faces are id 0, the interior is grain 1, the seed core is plate 2
    gid = f.fields["grain_id"]
    assert np.all(gid[0] == 0) and np.all(gid[:, :, -1] == 0)
    assert gid[N // 2, N // 2, N // 2] == 2
    assert f.fields["phi"].max() == 1.0


def test_dt_above_limit_is_a_case_error():
    with pytest.raises(CaseError, match="run.dt"):
        make_model({"grid": {"shape": [20, 20, 20]}, "run": {"dt": 1e-9}})


def test_bad_keys_are_case_errors():
    with pytest.raises(CaseError, match="variant"):
        make_model({"grid": {"shape": [20, 20, 20]}, "nucleation": {"seeds": [{"position": [10, 10, 10], "variant": 25}]}})
    with pytest.raises(CaseError, match="orientations"):
        make_model({"grid": {"shape": [20, 20, 20]}, "microstructure": {"grains": 2, "orientations": [[0, 0, 0]]}})


def test_plate_grows_thin_along_predicted_normal():
    m = single_plate(N, variant=1)
    m.advance(STEPS)
    t = m.plates()
    assert t["volume_cells"][0] > 1000
    # oblate: thickness/length well below 1. The measured ratio (~0.2) exceeds the input
    # c/a = 0.045 because the plate is only a few interface widths thick (docs/thesis-notes.md §2.10, App. E).
    assert t["aspect_ratio"][0] < 0.3
    # the thinnest principal axis points along the predicted normal (3 deg: Done-when)
    assert t["normal_angle_deg"][0] < 3.0
    # phi stays in range (explicit scheme within its stability limit)
    phi = m.frame().fields["phi"]
    assert phi.min() > -1e-3 and phi.max() < 1 + 1e-3
    d = m.frame().fields["driving_force"]
    assert d.min() < 0 and np.all(d[phi == 0] <= 0)


def _rotate_field(a, R):
    """b(x) = a(R x) on a cube grid with coordinates centred on the grid centre."""
    n = a.shape[0]
    c = (n - 1) / 2
    idx = np.indices(a.shape).reshape(3, -1).astype(float) - c
    src = np.rint(R @ idx + c).astype(int)
    return a[src[0], src[1], src[2]].reshape(a.shape)


@pytest.mark.parametrize("variant", [7, 18])
def test_variants_are_cube_rotations_of_each_other(variant):
    """Symmetry: Q_k = R_k^T Q_1 R_k, so on a cube-symmetric grid with a centred seed and
    cube-symmetric (isotropic) stencils phi_k(x) = phi_1(R_k x) exactly (to round-off)."""
    n, steps = 24, 60
    m1 = single_plate(n, variant=1)
    mk = single_plate(n, variant=variant)
    m1.advance(steps)
    mk.advance(steps)
    p1, pk = m1.frame().fields["phi"], mk.frame().fields["phi"]
    assert p1.max() > 0.5
    R = cube_rotations()[variant - 1]
    np.testing.assert_allclose(pk, _rotate_field(p1, R), atol=1e-9)


# variants of the fast suite; all 24 run in the slow test below
FAST_VARIANTS = [1, 6, 14, 23]


def _rotated_grain_normals(variants, n=N, steps=STEPS, stencil="isotropic"):
    out = []
    for k in variants:
        m = single_plate(n, variant=k, euler=THESIS_EULER_1, stencil=stencil)
        m.advance(steps)
        t = m.plates()
        out.append((t["volume_cells"][0], t["normal_angle_deg"][0],
                    np.array([t[f"measured_normal_{a}"][0] for a in "xyz"]),
                    np.array([t[f"predicted_normal_{a}"][0] for a in "xyz"])))
    return out


def test_normals_in_rotated_grain_fast_subset():
    """In a grain of general orientation (App. D Fig. 6 grain 1) the grid no longer maps
    variants onto each other, so each variant tests the lattice anisotropy afresh."""
    res = _rotated_grain_normals(FAST_VARIANTS)
    for vol, ang, _, _ in res:
        assert vol > 1000
        assert ang < 3.0


@pytest.mark.slow
def test_normals_all_24_variants():
    """Done-when: every one of the 24 variants' plate normal lies within 3 deg of its
    predicted normal, and the 24 measured normals are distinct planes."""
    res = _rotated_grain_normals(range(1, 25))
    ang = np.array([r[1] for r in res])
    assert np.all(ang < 3.0), ang
    n = np.array([r[2] for r in res])
    pred = np.array([r[3] for r in res])
    # The 24 predicted planes are distinct, but pairs related by a mirror of the cube lie
    # close when the normal is near a mirror plane: for Fe-30Ni-0.3C n1 = (-0.011, -0.166,
    # 0.986) is 0.64 deg from the plane x = 0, so two variants' normals are 1.3 deg apart.
    # Distinct measured normals, then, means: each measured normal is closer to its own
    # predicted normal than to any other variant's, and the measured planes differ.
    cos_pred = np.abs(n @ pred.T)
    assert np.all(np.argmax(cos_pred, axis=1) == np.arange(24))
    cos = np.abs(n @ n.T)[np.triu_indices(24, 1)]
    assert cos.max() < np.cos(np.radians(0.5))


def test_analysis_of_a_known_ellipsoid():
    """Second moments of a discretised ellipsoid with semi-axes (3, 12, 16) cells and a
    known normal recover the normal and semi-axes (discretisation: ~1 cell)."""
    m = single_plate(40)
    R = np.linalg.qr(np.array([[1.0, 0.3, 0.2], [0.1, 1.0, -0.4], [0.3, 0.2, 1.0]]))[0]
    axes = np.array([3.0, 12.0, 16.0])
    idx = np.indices((40, 40, 40)).reshape(3, -1).T - 19.5
    local = idx @ R  # components along R's columns
    inside = np.sum((local / axes) ** 2, axis=1) <= 1
    phi = inside.reshape(40, 40, 40).astype(float)
    m.grid.interior(m.phi)[...] = phi
    m.grid.interior(m.ids)[...] = np.where(phi > 0, 2, 1)
    m.plate_normal_pred[0] = R[:, 0]
    t = analyse_plates(m)
    assert t["normal_angle_deg"][0] < 1.0
    semi = np.array([t[f"semi_axis_{i}_m"][0] for i in (1, 2, 3)]) / m.dx
    np.testing.assert_allclose(semi, axes, atol=1.0)
    assert t["volume_cells"][0] == pytest.approx(4 / 3 * np.pi * axes.prod(), rel=0.05)
