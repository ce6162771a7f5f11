"""Manufactured solutions used to verify the engine: PFHub benchmark 7 (Allen–Cahn MMS).

PFHub BM7 (Jokisaari et al., Comput. Mater. Sci. 126 (2017) 139; pfhub benchmark7):
∂η/∂t = −[4η(η−1)(η−½) − κ∇²η] + S on [0,1]×[0,0.5], periodic in x, η = 1 at y = 0 and
η = 0 at y = 0.5, with the exact solution η = ½[1 − tanh((y − α(x,t))/√(2κ))],
α = ¼ + A₁ t sin(B₁x) + A₂ sin(B₂x + C₂t).
"""
from __future__ import annotations

import numpy as np

BM7 = dict(A1=0.0075, B1=8.0 * np.pi, A2=0.03, B2=22.0 * np.pi, C2=0.0625 * np.pi)


def _alpha(x, t, A1, B1, A2, B2, C2):
    a = 0.25 + A1 * t * np.sin(B1 * x) + A2 * np.sin(B2 * x + C2 * t)
    ax = A1 * t * B1 * np.cos(B1 * x) + A2 * B2 * np.cos(B2 * x + C2 * t)
    at = A1 * np.sin(B1 * x) + A2 * C2 * np.cos(B2 * x + C2 * t)
    axx = -A1 * t * B1**2 * np.sin(B1 * x) - A2 * B2**2 * np.sin(B2 * x + C2 * t)
    return a, ax, at, axx


def bm7_exact(x, y, t, kappa, C2=BM7["C2"]):
    """The manufactured solution η(x, y, t)."""
    p = dict(BM7, C2=C2)
    a = _alpha(x, t, **p)[0]
    return 0.5 * (1.0 - np.tanh((y - a) / np.sqrt(2.0 * kappa)))


def bm7_source(x, y, t, kappa, C2=BM7["C2"]):
    """The source S(x, y, t) that makes :func:`bm7_exact` solve the BM7 equation."""
    p = dict(BM7, C2=C2)
    a, ax, at, axx = _alpha(x, t, **p)
    xi = (y - a) / np.sqrt(2.0 * kappa)
    sech2 = 1.0 / np.cosh(xi) ** 2
    sk = np.sqrt(kappa)
    return sech2 / (4.0 * sk) * (-2.0 * sk * np.tanh(xi) * ax**2 + np.sqrt(2.0) * (at - kappa * axx))


def bm7_case(nx: int, dt: float | None = None, kappa: float = 4e-4, t_end: float = 8.0) -> dict:
    """The BM7a case dict on an nx × nx/2 grid over [0,1]×[0,0.5], run to ``t_end``."""
    steps = None
    run = {"output_every": 10**9}
    if dt is not None:
        steps = int(round(t_end / dt))
        run.update(dt=t_end / steps, steps=steps)
    return {
        "model": "allen_cahn", "name": f"pfhub_bm7a_{nx}",
        "description": "PFHub BM7a, Allen-Cahn manufactured solution",
        "run": run,
        "grid": {"shape": [nx, nx // 2], "spacing": 1.0 / nx, "boundary": {"x": "periodic", "y": "fixed"},
                 "fixed_values": {"y": [1.0, 0.0]}},
        "allen_cahn": {"mobility": 1.0, "kappa": kappa, "well": {"height": 1.0, "a": 0.0, "b": 1.0},
                       "source": "pfhub_bm7"},
        "initial": {"type": "pfhub_bm7"},
    }


def observed_order(sizes, errors) -> float:
    """Least-squares slope p of log E = −p log N + b (N cells per side)."""
    p = np.polyfit(np.log(np.asarray(sizes, float)), np.log(np.asarray(errors, float)), 1)[0]
    return float(-p)
