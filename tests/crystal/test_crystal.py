"""The cube rotation group, Euler angles and random orientations (mesosteel.crystal)."""
import numpy as np
import pytest

from mesosteel.crystal import (
    correspondence_matrix,
    cube_rotations,
    euler_to_matrix,
    matrix_to_euler,
    random_orientations,
    rotation_angle,
    sample_frame_operator,
    variant_matrices,
)


def _index(mats, m):
    hits = [i for i, r in enumerate(mats) if np.allclose(r, m)]
    assert len(hits) == 1
    return hits[0]


def test_cube_rotations_are_a_group():
    R = cube_rotations()
    assert R.shape == (24, 3, 3)
    np.testing.assert_array_equal(R[0], np.eye(3))
    # proper rotations: orthogonal, det +1 (exact for signed permutation matrices)
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=0)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    # distinct
    assert len({tuple(m.ravel()) for m in R}) == 24
    # closure and inverses
    for a in R:
        for b in R:
            _index(R, a @ b)
        _index(R, a.T)
    # each maps the cube's axes onto axes: rotation angles are those of O (0, 90, 120, 180 deg)
    ang = np.sort(np.degrees(rotation_angle(R)))
    counts = {a: int(np.sum(np.isclose(ang, a))) for a in (0, 90, 120, 180)}
    assert counts == {0: 1, 90: 6, 120: 8, 180: 9}  # class sizes of the octahedral group


def test_euler_round_trip():
    rng = np.random.default_rng(1)
    e = np.column_stack([rng.uniform(0, 2 * np.pi, 200), rng.uniform(0.01, np.pi - 0.01, 200),
                         rng.uniform(0, 2 * np.pi, 200)])
    G = euler_to_matrix(e)
    np.testing.assert_allclose(G @ np.swapaxes(G, 1, 2), np.broadcast_to(np.eye(3), G.shape), atol=1e-12)
    np.testing.assert_allclose(matrix_to_euler(G), e, atol=1e-9)
    # matrix -> euler -> matrix also for random matrices (incl. any Phi)
    R = random_orientations(rng, 100)
    np.testing.assert_allclose(euler_to_matrix(matrix_to_euler(R)), R, atol=1e-9)
    # degenerate Phi = 0: only phi1 + phi2 is defined, the matrix still round-trips
    G0 = euler_to_matrix([0.3, 0.0, 0.4])
    np.testing.assert_allclose(euler_to_matrix(matrix_to_euler(G0)), G0, atol=1e-12)


def test_euler_single_axis():
    # Rz(phi1) alone: a rotation about z by phi1 (active, counter-clockwise)
    G = euler_to_matrix([np.pi / 2, 0, 0])
    np.testing.assert_allclose(G @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    G = euler_to_matrix([0, np.pi / 2, 0])
    np.testing.assert_allclose(G @ [0, 1, 0], [0, 0, 1], atol=1e-15)


def test_random_orientations_uniform():
    """Haar-uniform rotations: E[R_ij] = 0, E[R_ij^2] = 1/3 and the rotation angle has
    density (1 - cos w)/pi. With N samples the mean of each entry has standard deviation
    sqrt(1/(3N)); we allow 5 sigma (false-failure probability ~1e-6 per entry)."""
    rng = np.random.default_rng(12345)
    N = 20000
    R = random_orientations(rng, N)
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    sd = np.sqrt(1 / (3 * N))
    assert np.all(np.abs(R.mean(axis=0)) < 5 * sd)
    # second moments E[R_ij^2] = 1/3; Var(R_ij^2) = E[R^4] - 1/9 = 1/5 - 1/9
    sd2 = np.sqrt((1 / 5 - 1 / 9) / N)
    assert np.all(np.abs((R ** 2).mean(axis=0) - 1 / 3) < 5 * sd2)
    # rotation angle: E[w] = pi/2 + 2/pi for density (1 - cos w)/pi on [0, pi]
    w = rotation_angle(R)
    mean_w = np.pi / 2 + 2 / np.pi
    # E[w^2] = int w^2 (1 - cos w)/pi dw = pi^2/3 + 2 (from int w^2 cos w = -2 pi)
    var_w = np.pi ** 2 / 3 + 2 - mean_w ** 2
    assert abs(w.mean() - mean_w) < 5 * np.sqrt(var_w / N)


def test_correspondence_matrices_as_printed():
    # Three Table 1 matrices are a scale (0.796-0.801) x a proper rotation, Fe-30Ni is a
    # scaled improper one (det < 0, two columns swapped) and Fe-8Cr-1C is not orthogonal
    # (singular values 0.824, 0.790, 0.790): a property of the printed table, kept as is.
    for name in ("Fe-1.8C", "Fe-30Ni-0.3C", "Fe-18Cr-8Ni", "Fe-30Ni"):
        s = np.linalg.svd(correspondence_matrix(name))[1]
        assert s.max() - s.min() < 2e-6 * s.max()  # printed to 6 digits
    assert np.linalg.det(correspondence_matrix("Fe-30Ni")) < 0
    s = np.linalg.svd(correspondence_matrix("Fe-30Ni-0.3C"))[1]
    np.testing.assert_allclose(s, 0.7965, atol=1e-4)
    with pytest.raises(KeyError):
        correspondence_matrix("Fe-99X")


def test_variants_and_sample_frame():
    H = correspondence_matrix("Fe-30Ni-0.3C")
    V = variant_matrices(H)
    assert V.shape == (24, 3, 3)
    np.testing.assert_allclose(V[0], H)
    assert len({tuple(np.round(v.ravel(), 9)) for v in V}) == 24
    # rotating the grain by G rotates the quadratic form: (H G^T)^T C (H G^T) = G (H^T C H) G^T
    G = euler_to_matrix([0.298854, 0.811461, 0.646287])
    C = np.diag([-1.0, -1.0, -0.05])
    A = sample_frame_operator(G, H)
    np.testing.assert_allclose(A.T @ C @ A, G @ (H.T @ C @ H) @ G.T, atol=1e-12)
