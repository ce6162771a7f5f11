"""The per-cell physics of the plate models (mesosteel.pf.plate_cell and the cell functions of
the martensite and bainite kernels), called directly on the CPU.

These are the functions the CPU tile loops and the CUDA kernels both run, so checking them
here checks the physics of both targets; the CUDA tests (tests/gpu) only check the device
loop around them. References: exact moments of the stencils (a linear field has the
gradient of its slope and no Laplacian, x²/2 has Laplacian 1: both stencils are exact for
polynomials of degree 2, so only rounding, ~1e-15, separates them), the masking rule
written out as a zeroed field, the quadratic form of Eq. 3.31 evaluated with numpy, the
fixed points of the φ equation, and conservation of Σc by the flux-form carbon update.
"""
from __future__ import annotations

import numpy as np
import pytest

from mesosteel.pf import bainite_kernel as BK
from mesosteel.pf import plate_cell as PC
from mesosteel.pf.martensite_kernel import JOINED, KEPT, STEPPED, isotropic_weights, martensite_cell

N = 5  # interior cells per axis; padded 7^3
SHAPE = (N + 2,) * 3
SX, SY = SHAPE[1] * SHAPE[2], SHAPE[2]


def _nbr():
    return PC.neighbour_table(isotropic_weights(), SX, SY)


def _flat(i, j, k):
    return (i * SHAPE[1] + j) * SHAPE[2] + k


def _coords():
    return np.meshgrid(*(np.arange(n, dtype=float) for n in SHAPE), indexing="ij")


@pytest.mark.parametrize("stencil", [0, 1])
def test_stencils_are_exact_for_quadratic_fields(stencil):
    x, y, z = _coords()
    ids = np.full(SHAPE, 7, np.int64)
    c = _flat(3, 2, 4)
    lin = 0.3 * x - 0.2 * y + 0.1 * z
    gx, gy, gz, lap = PC.masked_stencil((lin.reshape(-1), ids.reshape(-1)), c, _nbr(), stencil, 7, lin[3, 2, 4])
    assert (gx, gy, gz) == pytest.approx((0.3, -0.2, 0.1), abs=1e-14)
    assert lap == pytest.approx(0.0, abs=1e-14)
    for axis in (x, y, z):
        q = 0.5 * axis**2
        *_, lap = PC.masked_stencil((q.reshape(-1), ids.reshape(-1)), c, _nbr(), stencil, 7, q[3, 2, 4])
        assert lap == pytest.approx(1.0, abs=1e-13)


@pytest.mark.parametrize("stencil", [0, 1])
def test_other_ids_read_as_zero(stencil):
    """A plate cell sees the cells of other ids as φ = 0: the same as a field in which those
    cells are zero and belong to the plate."""
    rng = np.random.default_rng(4)
    phi = rng.random(SHAPE)
    ids = np.where(rng.random(SHAPE) < 0.4, 9, 7).astype(np.int64)
    c = _flat(2, 3, 3)
    ids[2, 3, 3] = 7
    masked = PC.masked_stencil((phi.reshape(-1), ids.reshape(-1)), c, _nbr(), stencil, 7, phi[2, 3, 3])
    zeroed = np.where(ids == 7, phi, 0.0)
    same = PC.masked_stencil((zeroed.reshape(-1), np.full(SHAPE, 7, np.int64).reshape(-1)), c, _nbr(), stencil, 7,
                             phi[2, 3, 3])
    assert masked == same
    assert masked != PC.masked_stencil((phi.reshape(-1), np.full(SHAPE, 7, np.int64).reshape(-1)), c, _nbr(),
                                       stencil, 7, phi[2, 3, 3])


def test_isotropic_stencil_is_the_weighted_sum_in_table_order():
    """The 27-point stencil, written out with its weights as constants, gives the bits of
    its definition: Σ_m w_m e_m φ_m and 6(Σ_m w_m φ_m − φ_c) over the neighbour table in
    table order, each product added in plain Python floats (IEEE double, the same
    operations in the same order), on a field with signs, masked neighbours and zeros."""
    rng = np.random.default_rng(11)
    phi = rng.normal(0.5, 0.4, SHAPE)
    phi[rng.random(SHAPE) < 0.2] = 0.0
    ids = np.where(rng.random(SHAPE) < 0.3, 9, 7).astype(np.int64)
    offs, wts, ex, ey, ez, _, _ = _nbr()
    fp, fi = phi.reshape(-1), ids.reshape(-1)
    for (i, j, k) in [(1, 1, 1), (2, 3, 3), (3, 2, 4), (5, 5, 5)]:
        c = _flat(i, j, k)
        pc = float(fp[c])
        sw = gx = gy = gz = 0.0
        for m in range(27):
            q = c + int(offs[m])
            if fi[q] == 7:
                wv = float(wts[m]) * float(fp[q])
                sw += wv
                gx += float(ex[m]) * wv
                gy += float(ey[m]) * wv
                gz += float(ez[m]) * wv
        want = (gx * 3.0, gy * 3.0, gz * 3.0, 6.0 * (sw - pc))
        assert PC.masked_stencil((fp, fi), c, _nbr(), 0, 7, pc) == want


def test_claim_rule():
    """An austenite cell of grain 1 joins the growing plate of its own grain whose neighbour
    has the largest φ above the threshold; plates of another grain, stopped plates and φ at
    or below the threshold do not count."""
    n_grains = 2
    parent = np.array([-1, -1, -1, 1, 1, 2, 1], np.int64)  # ids 3, 4, 6 of grain 1; 5 of grain 2
    active = np.array([0, 0, 0, 1, 1, 1, 0], np.int64)  # plate 6 stopped
    phi, ids = np.zeros(SHAPE), np.ones(SHAPE, np.int64)
    c = _flat(3, 3, 3)
    offs = _nbr()[0]

    def put(m, pid, p):
        q = c + offs[m]
        ids.reshape(-1)[q], phi.reshape(-1)[q] = pid, p

    def claim(threshold=1e-3):
        return PC.claim_plate((phi.reshape(-1), ids.reshape(-1)), c, _nbr(), (PC.growing_parents(parent, active), active),
                              1, n_grains, threshold)

    assert claim() == -1
    put(0, 3, 0.2)
    put(5, 4, 0.3)
    put(26, 5, 0.9)  # other grain
    put(20, 6, 0.8)  # stopped
    assert claim() == 4
    assert claim(threshold=0.3) == -1  # φ must exceed the threshold
    put(2, 3, 0.3)  # a tie with plate 4 (m = 5): the first neighbour in table order wins
    assert claim() == 3


def test_driving_force_is_the_quadratic_form():
    q = (1.0e8, -2.0e8, 3.0e7, 5.0e7, -4.0e7, 2.5e7)  # xx yy zz xy xz yz [J/m^3]
    Q = np.array([[q[0], q[3], q[4]], [q[3], q[1], q[5]], [q[4], q[5], q[2]]])
    g = np.array([0.11, -0.07, 0.05])
    assert PC.driving_force(q, *g, 0.7) == pytest.approx(0.7 * g @ Q @ g, rel=1e-14)


def test_phi_rate_fixed_points_and_sign():
    """φ = 0 and φ = 1 are fixed points without curvature or driving force; a favourable
    (negative) driving force grows φ, a positive one shrinks it; the well alone drives φ
    to the nearer minimum."""
    for p in (0.0, 1.0):
        assert PC.phi_rate(p, 0.0, 0.0, 2.0, 3.0, 1.5) == 0.0
    assert PC.phi_rate(0.5, 0.0, -1.0, 2.0, 0.0, 1.5) == pytest.approx(1.5 * 30 * 0.0625)
    assert PC.phi_rate(0.5, 0.0, 1.0, 2.0, 0.0, 1.5) < 0.0
    assert PC.phi_rate(0.3, 0.0, 0.0, 2.0, 3.0, 1.0) < 0.0 < PC.phi_rate(0.7, 0.0, 0.0, 2.0, 3.0, 1.0)


def test_martensite_cell_rules():
    """Grain-boundary cells never change; an austenite cell that joins a plate starts from
    φ = 0 and takes the plate's id; a plate cell steps φ with the rate of its stencil."""
    rng = np.random.default_rng(2)
    phi = np.zeros(SHAPE)
    ids = np.ones(SHAPE, np.int64)
    ids[3:, :, :] = 3  # plate 3 of grain 1 fills x >= 3
    phi[3:, :, :] = 0.2 + 0.6 * rng.random((SHAPE[0] - 3,) + SHAPE[1:])
    ids[1, 1, 1] = 0
    parent = np.array([-1, -1, -1, 1], np.int64)
    Q = np.zeros((4, 6))
    Q[3] = (-1e8, -2e8, 5e7, 1e7, 0.0, -3e7)
    model = (1, 0, 1e-3, 2.0, 3.0, 0.9, 1.0, 1e-3)
    nbr = _nbr()
    fields = (phi.reshape(-1), ids.reshape(-1))
    plates = (parent, np.ones(4, np.int64))
    out = (np.full(phi.size, np.nan), np.full(phi.size, -7, np.int64), np.full(phi.size, np.nan))

    def step(cell):
        c = _flat(*cell)
        r = martensite_cell(fields, c, nbr, plates, Q, model, *out)
        return r, out[0][c], out[1][c], out[2][c]

    assert step((1, 1, 1)) == (KEPT, 0.0, 0, 0.0)
    assert step((1, 3, 3)) == (KEPT, 0.0, 1, 0.0)  # austenite with no plate around it
    r, pn, a, g = step((2, 3, 3))
    assert (r, a) == (JOINED, 3)
    gx, gy, gz, lap = PC.masked_stencil(fields, _flat(2, 3, 3), nbr, 0, 3, 0.0)
    assert g == PC.driving_force(Q[3], gx, gy, gz, 0.9) and g != 0.0
    assert pn == 1e-3 * PC.phi_rate(0.0, lap, g, 2.0, 3.0, 1.0) and pn > 0.0
    r, pn, a, g = step((4, 2, 2))
    assert (r, a) == (STEPPED, 3)
    gx, gy, gz, lap = PC.masked_stencil(fields, _flat(4, 2, 2), nbr, 0, 3, phi[4, 2, 2])
    assert pn == phi[4, 2, 2] + 1e-3 * PC.phi_rate(phi[4, 2, 2], lap, g, 2.0, 3.0, 1.0)


def test_bainite_boundary_contact():
    """A sub-unit cell next to a grain boundary (id 0) flags its sub-unit only when it lies
    farther than the clearance from the nucleation site (squared distance in cells)."""
    ids = np.full(SHAPE, 4, np.int64)
    ids[3, 3, 4] = 0  # the +z face neighbour of (3, 3, 3)
    centre = np.zeros((5, 3))
    centre[4] = (0.0, 0.0, 0.0)  # interior coordinates of the site
    c = _flat(3, 3, 3)  # interior (2, 2, 2): squared distance 12
    for r2, flagged in ((11.9, 1), (12.0, 0)):
        hit = np.zeros(5, np.int64)
        BK.boundary_contact(ids.reshape(-1), c, _nbr()[0], 4, hit, (centre, r2), (2, 2, 2))
        assert hit.tolist() == [0, 0, 0, 0, flagged]
    hit = np.zeros(5, np.int64)
    BK.boundary_contact(ids.reshape(-1), _flat(3, 3, 2), _nbr()[0], 4, hit, (centre, 0.0), (2, 2, 1))
    assert not hit.any()  # (3, 3, 2) touches no boundary cell through a face


def test_carbon_flux_conserves_carbon():
    """Σc is unchanged (to round-off) by the flux-form update with periodic ghosts, and a
    uniform potential moves no carbon."""
    from mesosteel.pf.grid import Grid

    g = Grid((N, N, N), 1.0, "periodic")
    rng = np.random.default_rng(7)
    c = g.zeros()
    c[1:-1, 1:-1, 1:-1] = 0.01 + 0.005 * rng.random((N,) * 3)
    mu, mob = g.zeros(), g.zeros()
    mu[1:-1, 1:-1, 1:-1] = 1e4 * rng.random((N,) * 3)
    mob[1:-1, 1:-1, 1:-1] = 1e-17 * (1 + rng.random((N,) * 3))
    g.fill(mu)
    g.fill(mob)
    c2 = g.zeros()
    BK.carbon_update(c, mu, mob, c2, 1e12)
    inner = (slice(1, -1),) * 3
    assert not np.array_equal(c2[inner], c[inner])
    assert c2[inner].sum() == pytest.approx(c[inner].sum(), rel=1e-14)
    mu[...] = 3e4
    BK.carbon_update(c, mu, mob, c2, 1e12)
    assert np.array_equal(c2[inner], c[inner])
