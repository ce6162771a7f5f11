"""Solidification in a prescribed melt flow (``[flow]``): the advection term (1 − φ)/2 v·∇U.

Checks: the upwind kernel against the exact rate −v·∇U of a linear field (upwind
differences are exact for it) and zero advection in the solid; the mirror symmetry of a
dendrite without flow (equal arms); and the known effect of a flow (Tong et al., Phys.
Rev. E 63 (2001) 061601; Beckermann et al., J. Comput. Phys. 154 (1999) 468): the arm
facing the flow grows faster than the one behind, and the difference grows with the speed.
"""
from __future__ import annotations

import numpy as np
import pytest

from mesosteel import run
from mesosteel.errors import CaseError
from mesosteel.pf.solidification_kernels import advect_liquid


def test_upwind_advection_is_exact_for_a_linear_field():
    nx, ny = 8, 6
    dx, dt = 0.5, 0.01
    x = (np.arange(nx + 2) - 0.5) * dx
    y = (np.arange(ny + 2) - 0.5) * dx
    X, Y = np.meshgrid(x, y, indexing="ij")
    U = np.ascontiguousarray(np.repeat((0.3 * X - 0.2 * Y)[:, :, None], 3, axis=2))  # padded: nz + 2 = 3
    phi = -np.ones_like(U)
    phi[2, 2, 1] = 1.0  # one solid cell: no advection there
    phi[3, 2, 1] = 0.0  # half liquid: half the rate
    for v in ((1.5, -0.7), (-2.0, 0.4)):
        vel = np.zeros((3, *U.shape))
        vel[0], vel[1] = v
        out = np.zeros_like(U)
        advect_liquid(phi, U, vel, out, 1.0 / dx, dt, False, 1, nx + 1)
        rate = -(v[0] * 0.3 - v[1] * 0.2) * dt
        lf = 0.5 * (1 - phi[1:-1, 1:-1, 1])
        assert np.allclose(out[1:-1, 1:-1, 1], lf * rate, rtol=1e-12, atol=1e-15)
        assert out[2, 2, 1] == 0.0


def _dendrite(tmp_path, v):
    over = {"grid.shape": [110, 40], "seed.centre": [44.0, 0.0], "run.steps": 1500,
            "run.output_every": 1500, "run.previews": "none", "flow.velocity": [v, 0.0]}
    return run("dendrite_in_flow_prescribed", out=tmp_path / f"v{v}", overrides=over, progress=False)


def test_flow_makes_the_upstream_arm_grow_faster(tmp_path):
    s0, s1, s2 = (_dendrite(tmp_path, v) for v in (0.0, 1.0, 2.0))
    # no flow: the two arms are mirror images (the model is symmetric under x → −x)
    assert s0["tip_upstream"] == pytest.approx(s0["tip_downstream"], rel=1e-9)
    # with flow: upstream longer than downstream, more so at the higher speed (a
    # difference of several cells, well above the sub-cell interpolation error)
    d1 = s1["tip_upstream"] - s1["tip_downstream"]
    d2 = s2["tip_upstream"] - s2["tip_downstream"]
    assert d1 > 2 * 0.8 and d2 > d1 + 0.8
    assert s1["tip_upstream"] > s0["tip_upstream"] > s1["tip_downstream"]


def test_flow_velocity_must_match_the_grid(tmp_path):
    with pytest.raises(CaseError, match="flow.velocity"):
        run("dendrite_in_flow_prescribed", out=tmp_path / "x", overrides={"flow.velocity": [1.0, 0.0, 0.0]}, progress=False)
