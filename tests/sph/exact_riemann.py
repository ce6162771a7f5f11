"""Exact solution of the Riemann problem for the 1D Euler equations of an ideal gas
(Toro, *Riemann Solvers and Numerical Methods for Fluid Dynamics*, ch. 4), written for the
tests: independent of the SPH code. Handles rarefactions and shocks on either side
(no vacuum generation)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq


@dataclass
class RiemannSolution:
    p_star: float
    u_star: float
    rho_star_left: float
    rho_star_right: float
    left_wave: str
    right_wave: str
    speeds: dict
    gamma: float
    left: tuple
    right: tuple

    def sample(self, x: np.ndarray, t: float, x0: float = 0.0):
        """Density, velocity, pressure at positions ``x`` and time ``t`` > 0."""
        g = self.gamma
        rl, ul, pl = self.left
        rr, ur, pr = self.right
        cl, cr = np.sqrt(g * pl / rl), np.sqrt(g * pr / rr)
        xi = (np.asarray(x, float) - x0) / t
        rho = np.empty_like(xi)
        u = np.empty_like(xi)
        p = np.empty_like(xi)
        ps, us = self.p_star, self.u_star
        for k, s in enumerate(xi):
            if s <= us:  # left of contact
                if self.left_wave == "shock":
                    sl = self.speeds["left_shock"]
                    state = (rl, ul, pl) if s <= sl else (self.rho_star_left, us, ps)
                else:
                    head, tail = ul - cl, us - np.sqrt(g * ps / self.rho_star_left)
                    if s <= head:
                        state = (rl, ul, pl)
                    elif s >= tail:
                        state = (self.rho_star_left, us, ps)
                    else:
                        f = 2 / (g + 1) + (g - 1) / ((g + 1) * cl) * (ul - s)
                        state = (rl * f ** (2 / (g - 1)), 2 / (g + 1) * (cl + (g - 1) / 2 * ul + s),
                                 pl * f ** (2 * g / (g - 1)))
            else:
                if self.right_wave == "shock":
                    sr = self.speeds["right_shock"]
                    state = (rr, ur, pr) if s >= sr else (self.rho_star_right, us, ps)
                else:
                    head, tail = ur + cr, us + np.sqrt(g * ps / self.rho_star_right)
                    if s >= head:
                        state = (rr, ur, pr)
                    elif s <= tail:
                        state = (self.rho_star_right, us, ps)
                    else:
                        f = 2 / (g + 1) - (g - 1) / ((g + 1) * cr) * (ur - s)
                        state = (rr * f ** (2 / (g - 1)), 2 / (g + 1) * (-cr + (g - 1) / 2 * ur + s),
                                 pr * f ** (2 * g / (g - 1)))
            rho[k], u[k], p[k] = state
        return rho, u, p


def solve(left, right, gamma=1.4) -> RiemannSolution:
    """``left``, ``right`` = (density, velocity, pressure)."""
    g = gamma
    rl, ul, pl = left
    rr, ur, pr = right
    cl, cr = np.sqrt(g * pl / rl), np.sqrt(g * pr / rr)

    def f_side(p, rk, pk, ck):
        if p > pk:  # shock
            A, B = 2 / ((g + 1) * rk), (g - 1) / (g + 1) * pk
            return (p - pk) * np.sqrt(A / (p + B))
        return 2 * ck / (g - 1) * ((p / pk) ** ((g - 1) / (2 * g)) - 1)

    def f(p):
        return f_side(p, rl, pl, cl) + f_side(p, rr, pr, cr) + (ur - ul)

    ps = brentq(f, 1e-12, 100 * max(pl, pr), xtol=1e-15, rtol=1e-15, maxiter=500)
    us = 0.5 * (ul + ur) + 0.5 * (f_side(ps, rr, pr, cr) - f_side(ps, rl, pl, cl))
    mu = (g - 1) / (g + 1)
    speeds = {}
    if ps > pl:
        lw = "shock"
        rsl = rl * (ps / pl + mu) / (mu * ps / pl + 1)
        speeds["left_shock"] = ul - cl * np.sqrt((g + 1) / (2 * g) * ps / pl + (g - 1) / (2 * g))
    else:
        lw = "rarefaction"
        rsl = rl * (ps / pl) ** (1 / g)
        speeds["left_head"] = ul - cl
        speeds["left_tail"] = us - np.sqrt(g * ps / rsl)
    if ps > pr:
        rw = "shock"
        rsr = rr * (ps / pr + mu) / (mu * ps / pr + 1)
        speeds["right_shock"] = ur + cr * np.sqrt((g + 1) / (2 * g) * ps / pr + (g - 1) / (2 * g))
    else:
        rw = "rarefaction"
        rsr = rr * (ps / pr) ** (1 / g)
        speeds["right_head"] = ur + cr
        speeds["right_tail"] = us + np.sqrt(g * ps / rsr)
    return RiemannSolution(ps, us, rsl, rsr, lw, rw, speeds, g, tuple(left), tuple(right))
