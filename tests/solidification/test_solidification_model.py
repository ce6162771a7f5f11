"""The solidification model: equilibrium and direction of a flat front, the anisotropic
equilibrium width, enthalpy conservation, 4-fold and cubic symmetry, stability limit."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mesosteel.config import load_case
from mesosteel.errors import CaseError
from mesosteel.pf.solidification import Solidification


def make(shape, spacing, boundary="noflux", steps=10, dt=None, seed=None, **params):
    case = {"model": "solidification", "name": "t", "description": "test",
            "run": {"steps": steps, **({"dt": dt} if dt else {})},
            "grid": {"shape": list(shape), "spacing": spacing, "boundary": boundary},
            "solidification": params, "seed": seed or {}}
    return Solidification(load_case(case))


def crossing_x(m) -> float:
    """φ = 0 crossing along x of the first row (φ decreasing), linear interpolation."""
    row = m.grid.interior(m.fields["phi"])[:, 0]
    i = int(np.nonzero((row[:-1] >= 0) & (row[1:] < 0))[0][-1])
    return (i + 0.5 + row[i] / (row[i] - row[i + 1])) * m.grid.spacing


FLAT = dict(shape=(64, 2), spacing=0.8, boundary={"x": "noflux", "y": "periodic"},
            seed={"shape": "slab", "radius": 25.6, "centre": [0.0, 0.0]})


def test_flat_front_at_melting_point_does_not_move():
    # U = 0: the equations are odd under φ → −φ, U → −U, x → L − x; with the front at the
    # domain centre it stays there (round-off only)
    m = make(**FLAT, undercooling=0.0)
    x0 = crossing_x(m)
    assert x0 == pytest.approx(25.6, abs=1e-12)
    m.advance(2000)
    assert abs(crossing_x(m) - x0) < 1e-9


@pytest.mark.parametrize("delta, sign", [(-0.3, 1), (0.3, -1)])
def test_flat_front_moves_into_the_liquid_when_undercooled(delta, sign):
    m = make(**FLAT, undercooling=delta)
    x0 = crossing_x(m)
    m.advance(2000)  # t ≈ 29
    assert sign * (crossing_x(m) - x0) > 1.0  # solid (left) grows if undercooled, melts if superheated


def test_equilibrium_profile_has_the_anisotropic_width():
    # with λ → 0 the φ equation alone relaxes to tanh(x/(√2 W(n))), W(x̂) = W0 (1 + ε₄):
    # the 1D equilibrium of τ ∂φ/∂t = φ − φ³ + W² φ''
    eps4, dx = 0.05, 0.1
    m = make(shape=(400, 2), spacing=dx, boundary={"x": "noflux", "y": "periodic"}, eps4=eps4,
             coupling=1e-12, undercooling=0.0, diffusivity=1.0, seed={"shape": "slab", "radius": 20.0})
    m.advance(int(12 / m.dt))  # the width mode relaxes at a rate ~ 1/τ0: t = 12 is ample
    x = m.grid.centres()[0]
    phi = m.grid.interior(m.fields["phi"])[:, 0]
    err = np.abs(phi + np.tanh((x - 20.0) / (math.sqrt(2) * (1 + eps4)))).max()
    err_iso = np.abs(phi + np.tanh((x - 20.0) / math.sqrt(2))).max()
    assert err < 1e-3  # discretisation error O(Δx²/12 · φ''') ≈ 1e-4
    assert err_iso > 5e-3  # and the isotropic width is clearly excluded


@pytest.mark.parametrize("boundary", ["noflux", "periodic"])
def test_enthalpy_is_conserved(boundary):
    # Σ(U − φ/2): the φ increment enters both equations, Σ∇²U telescopes to 0 (no-flux or periodic)
    m = make((48, 40), 0.8, boundary=boundary, seed={"radius": 6.0, "centre": [19.2, 16.0]})
    H0 = m.enthalpy()
    m.advance(400)
    assert m.diagnostics()["solid_volume"] > 2 * math.pi * 36  # the seed grew (a real update)
    assert abs(m.enthalpy() - H0) / abs(H0) < 1e-12  # round-off of 400 steps × 2000 cells ~1e-14


def test_centred_seed_keeps_4fold_symmetry():
    n, dx = 64, 0.8
    m = make((n, n), dx, seed={"radius": 5.0, "centre": [n * dx / 2, n * dx / 2]})
    m.advance(600)  # t ≈ 8.6: the seed has grown and developed its 4-fold shape
    phi = m.grid.interior(m.fields["phi"])
    assert phi.max() > 0.99 and (phi > 0).sum() > math.pi * (5.0 / dx) ** 2
    assert np.abs(phi - np.rot90(phi)).max() < 1e-12
    assert np.abs(phi - phi.T).max() < 1e-12  # mirror symmetry about the diagonal (θ0 = 0)
    # anisotropy: the front along x (⟨10⟩) leads the diagonal (⟨11⟩)
    c = n // 2
    r_axis = (phi[c:, c] > 0).sum()
    r_diag = (np.diagonal(phi)[c:] > 0).sum() * math.sqrt(2)
    assert r_axis > r_diag


def test_3d_seed_keeps_cubic_symmetry():
    n, dx = 20, 0.8
    m = make((n, n, n), dx, seed={"radius": 4.0, "centre": [n * dx / 2] * 3})
    m.advance(60)
    phi = m.grid.interior(m.fields["phi"])
    for axes in [(1, 0, 2), (2, 1, 0), (0, 2, 1)]:
        assert np.abs(phi - phi.transpose(axes)).max() < 1e-12
    assert np.abs(phi - phi[::-1]).max() < 1e-12


def test_initial_tip_is_the_seed_radius():
    m = make((40, 40), 0.8, seed={"radius": 8.0})
    # φ = 0 exactly at r = 8 = 10 Δx, midway between two centres: linear interpolation across
    # the inflexion of tanh is then exact up to O(Δx³) terms (≈ 1e-4 here)
    assert m.tip_position() == pytest.approx(8.0, abs=2e-3)


def test_dt_above_the_stability_limit_is_a_case_error():
    m = make((16, 16), 0.8)
    assert m.dt_limit == pytest.approx(0.8**2 / 40)  # the U limit Δx²/(4D) binds for D = 10
    with pytest.raises(CaseError, match="run.dt"):
        make((16, 16), 0.8, dt=0.02)
