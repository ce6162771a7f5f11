"""The pair-once rates (equations.rates with pair_plan's chunks) against a direct sum over
all pairs, for every kind of particle and across a periodic boundary; and the same bits
for any thread count."""
import numpy as np
import pytest

from mesosteel.model import numba_threads
from mesosteel.sph.kernels import KERNELS

from .conftest import build


def mixed_box(threads=0, boundary="periodic"):
    """2D box: fluid lattice with random velocities and a hot spot (conduction), a fixed
    block above it (kind 1, some relabelled rigid: kind 3, with velocities) and a virtual
    wall inside the fluid."""
    dx = 1.0 / 24
    return {
        "model": "sph",
        "sph": {"dimension": 2, "kernel": "cubic_spline", "h_m": 1.3 * dx, "density": "continuity",
                "av_alpha": 1.0, "av_beta": 2.0, "threads": threads},
        "fluids": {"gas": {"eos": "ideal_gas", "gamma": 1.4, "conductivity_W_mK": 0.1}},
        "domain": {"lo_m": [0.0, 0.0], "hi_m": [1.0, 1.0], "boundary": boundary},
        "block": [
            {"fluid": "gas", "lo_m": [0.0, 0.0], "hi_m": [1.0, 0.5], "spacing_m": dx, "density_kg_m3": 1.0,
             "pressure_Pa": 1.0, "hot_spot": {"center_m": [0.5, 0.25], "sigma_m": 0.1, "amplitude_K": 1.0}},
            {"kind": "fixed", "fluid": "gas", "lo_m": [0.3, 0.5], "hi_m": [0.7, 0.7], "spacing_m": dx,
             "density_kg_m3": 1.0, "pressure_Pa": 1.0},
        ],
        "obstacle": [{"start_m": [0.05, 0.25], "end_m": [0.45, 0.25], "boundary": "virtual"}],
        "virtual": {"D_m2_s2": 1.0, "r0_m": 1.3 * dx},
    }


def prepared(threads=0, boundary="periodic"):
    m = build(mixed_box(threads, boundary))
    rng = np.random.default_rng(4)
    moving = m.kind != 2
    m.vel[moving, :2] = 0.1 * rng.standard_normal((moving.sum(), 2))
    fixed = np.where(m.kind == 1)[0]
    m.kind[fixed[::3]] = 3            # rigid particles (velocities kept)
    m.vel[fixed[1::3]] = 0.0          # resting fixed particles (the skipped wall-wall pairs)
    m.vel[m.kind == 1] = 0.0
    with numba_threads(m._threads()):
        m._evaluate(m.pos, m.vel, m.u, m.rho, False)
    return m


def direct(m):
    """acc, dU/dt, dρ/dt and max φ by a sum over all pairs (the rules of rates' docstring)."""
    s = m.case.sph
    K = KERNELS[s.kernel]
    n = m.pos.shape[0]
    acc = np.zeros((n, 3))
    du = np.zeros(n)
    dr = np.zeros(n)
    pm = np.zeros(n)
    cond = m.fluids.conductivity[m.ftype_eos]
    eta2 = 0.01 * m.h**2
    for i in range(n):
        if m.kind[i] == 2:
            continue
        d = m.pos[i] - m.pos
        for a in range(2):
            if m.periodic[a]:
                d[:, a] -= m.length[a] * np.round(d[:, a] / m.length[a])
        r = np.sqrt((d**2).sum(1))
        for j in np.where((r < m.support) & (r > 0))[0]:
            if m.kind[j] == 2:
                if m.kind[i] == 0 and r[j] < m.lj_r0:
                    q6 = (m.lj_r0 / r[j]) ** 6
                    acc[i] += m.lj_d * (q6 * q6 - q6) / r[j] ** 2 * d[j]
                continue
            g = K.dwdr(r[j], m.h, 2) / r[j] * d[j]
            v = m.vel[i] - m.vel[j]
            irb = 2.0 / (m.rho[i] + m.rho[j])
            visc = 0.0
            if v @ d[j] < 0:
                phi = m.h * (v @ d[j]) / (r[j] ** 2 + eta2)
                visc = (-s.av_alpha * 0.5 * (m.c[i] + m.c[j]) * phi + s.av_beta * phi**2) * irb
                pm[i] = max(pm[i], -phi)
            pi2, pj2 = m.p[i] / m.rho[i] ** 2, m.p[j] / m.rho[j] ** 2
            if m.kind[i] == 0 or (m.kind[i] == 3 and m.kind[j] == 0):
                acc[i] -= m.mass[j] * (pi2 + pj2 + visc) * g
            kij = 4 * cond[i] * cond[j] / (cond[i] + cond[j])
            du[i] += m.mass[j] * ((pi2 + 0.5 * visc) * (v @ g)
                                  + kij * (m.T[i] - m.T[j]) * (d[j] @ g) / (m.rho[i] * m.rho[j] * (r[j] ** 2 + eta2)))
            dr[i] += m.rho[i] * m.mass[j] * irb * (v @ g)
        if m.kind[i] == 0:
            acc[i] += m.gravity
        elif m.kind[i] == 1:
            acc[i] = 0.0
    return acc, du, dr, pm


@pytest.mark.parametrize("boundary", ["periodic", "none"])
def test_rates_match_direct_pair_sum(boundary):
    m = prepared(boundary=boundary)
    acc, du, dr, pm = direct(m)
    assert (m.kind == 3).sum() > 10 and (m.kind == 2).sum() > 10
    for got, want in ((m.acc, acc), (m.dudt, du), (m.drhodt, dr), (m.phimax, pm)):
        # only the order of the sums differs: round-off of the largest term
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    assert np.all(m.dvx == 0.0)
    # rigid particles: the fluid's push only (their scale, not the Lennard-Jones one)
    rigid = m.kind == 3
    assert np.abs(acc[rigid]).max() > 1.0
    np.testing.assert_allclose(m.acc[rigid], acc[rigid], rtol=0, atol=1e-12 * np.abs(acc[rigid]).max())


def test_rates_same_bits_for_any_thread_count():
    one, two = prepared(threads=1), prepared(threads=2)
    for k in ("acc", "dudt", "drhodt", "phimax", "p", "c"):
        assert np.array_equal(getattr(one, k), getattr(two, k)), k
