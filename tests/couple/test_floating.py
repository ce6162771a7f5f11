"""Floating crystals (``coupling.solids = "floating"``): the grid-side region labelling and
rigid moves of φ, and a small settling crystal whose φ follows its body on the grid, with
the momentum bookkeeping of joining/leaving particles and a bit-for-bit restart."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from mesosteel import run
from mesosteel.config import load_case, read_toml, resolve_case_path
from mesosteel.couple import floating
from mesosteel.io.frames import read_frame
from mesosteel.registry import get_model_class
from mesosteel.sph.bodies import RIGID


def _disc(shape, c, r, dx=1.0):
    X, Y = np.meshgrid((np.arange(shape[0]) + 0.5) * dx, (np.arange(shape[1]) + 0.5) * dx, indexing="ij")
    return -np.tanh((np.hypot(X - c[0], Y - c[1]) - r) / np.sqrt(2.0))


def test_regions_attached_and_periodic_join():
    phi = -np.ones((40, 30))
    phi[10:15, 10:15] = 1.0          # floating
    phi[0:3, 20:25] = 1.0            # touches x = 0 (closed): attached
    phi[20:25, 0:3] = 1.0            # touches y = 0 and y = top: one region across the periodic y edge
    phi[20:25, 28:30] = 1.0
    labels, n, attached = floating.solid_regions(phi, 0.0, (False, True))
    assert n == 3
    assert attached[labels[1, 22]] and not attached[labels[12, 12]]
    assert labels[22, 1] == labels[22, 29] and not attached[labels[22, 1]]


def test_whole_cell_move_is_exact():
    shape = (60, 50)
    phi = _disc(shape, (20.0, 20.0), 6.0)
    labels, n, _ = floating.solid_regions(phi, 0.0, (False, False))
    mask = floating.support(labels, 1, 12)
    moved = floating.move_region(phi, mask, 1.0, (False, False), cells=(7, -3))
    # exact but for the tanh tail beyond the 12-cell reach, which stays behind:
    # 1 + φ = 2/(1 + e^{√2 d}) ≈ 1e-7 there
    np.testing.assert_allclose(moved, _disc(shape, (27.0, 17.0), 6.0), rtol=0, atol=5e-7)
    # U on the support travels with the body (the solid's composition/temperature), exactly
    U = np.random.default_rng(1).standard_normal(shape)
    _, U2 = floating.move_region(phi, mask, 1.0, (False, False), cells=(7, 2), U=U)   # support stays inside
    on = np.roll(np.roll(mask, 7, axis=0), 2, axis=1)
    assert np.array_equal(U2[on], np.roll(np.roll(U, 7, axis=0), 2, axis=1)[on])
    assert np.array_equal(U2[~on], U[~on])


def test_rotation_about_centre_keeps_a_disc():
    """A disc rotated about its centre is the same disc (to the bilinear interpolation
    error of a tanh profile, ~1 % of its range on a 1-cell interface)."""
    shape = (50, 50)
    phi = _disc(shape, (25.0, 25.0), 8.0)
    labels, _, _ = floating.solid_regions(phi, 0.0, (False, False))
    mask = floating.support(labels, 1, 12)
    th = 0.3
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    out = floating.move_region(phi, mask, 1.0, (False, False), rotation=R, old_centre=(25.0, 25.0),
                               new_centre=(25.0, 25.0))
    assert np.abs(out - phi).max() < 0.06
    assert abs((out > 0).sum() - (phi > 0).sum()) <= 8


def small_settling(steps=300):
    d = copy.deepcopy(read_toml(resolve_case_path("crystal_settling")))
    d["run"].update(steps=steps, output_every=steps // 2, previews="none")
    d["pf"]["grid"]["shape"] = [50, 80]          # 40 x 64
    d["pf"]["seed"].update(radius=6.0, centre=[20.0, 44.0])
    fl = d["flow"]
    fl["domain"]["hi_m"] = [40.0, 64.0]
    fl["gravity"]["g_m_s2"] = [0.0, -0.2]
    melt, left, right, bottom, top = fl["block"]
    melt["hi_m"] = [40.0, 64.0]
    left["hi_m"] = [0.0, 70.0]
    right["lo_m"], right["hi_m"] = [40.0, -6.0], [46.0, 70.0]
    bottom["hi_m"] = [40.0, 0.0]
    top["lo_m"], top["hi_m"] = [0.0, 64.0], [40.0, 70.0]
    return d


def _model(d):
    case = load_case(d)
    return get_model_class(case.model)(case)


def test_membership_changes_keep_momentum():
    m = _model(small_settling())
    m.advance(40)
    sph = m.sph
    assert sph.bodies.n == 1 and (sph.kind == RIGID).sum() > 20
    # grow the crystal by hand (φ raised in a ring) and melt a patch: particles join and leave
    g = m.pf.grid
    phi = g.interior(m.pf.fields["phi"])
    X = sph.bodies.X[0]
    ii, jj = np.meshgrid((np.arange(phi.shape[0]) + 0.5) * g.spacing, (np.arange(phi.shape[1]) + 0.5) * g.spacing,
                         indexing="ij")
    r = np.hypot(ii - X[0], jj - X[1])
    phi[(r < 9.0)] = 1.0
    phi[(r < 9.0) & (ii > X[0] + 4.0)] = -1.0
    g.fill(m.pf.fields["phi"])
    p0 = sph.momentum()
    n0 = int((sph.kind == RIGID).sum())
    m._update_solids()
    n1 = int((sph.kind == RIGID).sum())
    assert n1 != n0
    scale = float(np.abs(sph.mass[:, None] * sph.vel).sum() + sph.bodies.M.sum() * np.abs(sph.bodies.V).sum())
    assert np.all(np.abs(sph.momentum() - p0) <= 1e-12 * scale)


def test_crystal_settles_and_its_phi_follows():
    m = _model(small_settling())
    m.advance(300)
    s = m.summary()
    assert s["floating_crystals"] == 1 and s["grid_moves"] >= 1
    assert s["settling_velocity"] > 0                     # it sinks
    b = m.sph.bodies
    g = m.pf.grid
    phi = g.interior(m.pf.fields["phi"])
    ii, jj = np.meshgrid((np.arange(phi.shape[0]) + 0.5) * g.spacing, (np.arange(phi.shape[1]) + 0.5) * g.spacing,
                         indexing="ij")
    w = phi > 0
    cy = float(jj[w].mean())
    assert b.X[0, 1] < 44.0 - 1.0                          # moved down more than a cell
    assert abs(cy - b.X[0, 1]) <= 1.2 * g.spacing          # φ lags the body by under a cell (+ growth asymmetry)


def test_restart_bit_for_bit_floating(tmp_path):
    full = tmp_path / "full"
    run(small_settling(steps=80), out=full, progress=False)
    half = tmp_path / "half"
    run(small_settling(steps=80), out=half, overrides={"run.steps": 40, "run.output_every": 40}, progress=False)
    run(restart=half, steps=80, progress=False)
    a = read_frame(sorted((full / "fields").glob("*.h5"))[-1])
    b = read_frame(sorted((half / "fields").glob("*.h5"))[-1])
    assert a["step"] == b["step"] == 80
    assert np.array_equal(a["fields"]["phi"], b["fields"]["phi"])
    pa = read_frame(sorted((full / "particles").glob("*.h5"))[-1])
    pb = read_frame(sorted((half / "particles").glob("*.h5"))[-1])
    assert np.array_equal(pa["positions"], pb["positions"])
    assert np.array_equal(pa["attributes"]["body"], pb["attributes"]["body"])


def test_floating_needs_solid_density():
    d = small_settling()
    del d["coupling"]["solid_density"]
    with pytest.raises(Exception, match="solid_density"):
        load_case(d)
