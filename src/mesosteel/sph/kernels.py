"""Smoothing kernels W(r, h) and their radial derivatives dW/dr (Eqs 4.26–4.31, App. C).

Every kernel is a pair of Numba functions ``w(r, h, dim)`` and ``dwdr(r, h, dim)`` of the
distance ``r`` [m], the smoothing length ``h`` [m] and the dimension ``dim`` (1, 2, 3),
returning W [1/m^dim] and dW/dr [1/m^(dim+1)]. The gradient is
``grad_i W_ij = dW/dr * r_ij / r`` (Eq. 4.29, first line).

Registered kernels (``KERNELS``, name → :class:`Kernel`):

``lucy``
    Lucy (1977), Eq. 4.26, support ``h``; α = 5/(4h), 5/(πh²), 105/(16πh³) (App. C).
``cubic_spline``
    Monaghan & Lattanzio (1985), Eq. 4.27, support ``2h``; α = 1/(6h), 5/(14πh²), 1/(4πh³).
``hyperbolic_spline``
    Eq. 4.28, support ``2h``; α = 1/(7h), 1/(3πh²), 15/(62πh³). Its gradient does not
    vanish as r → 0 (no pairing instability); W itself is continuous.
``wendland_c2``
    Wendland C2, support ``2h``, q = r/h: 1D (5/8h)(1−q/2)³(1.5q+1); 2D/3D
    σ(1−q/2)⁴(2q+1) with σ = 7/(4πh²), 21/(16πh³).

Notes
-----
Eq. 4.29 prints the Lucy gradient with 1/h³; differentiating Eq. 4.26 gives
``dW/dr = −12 α r (1 − r/h)² / h²`` (α already carries 1/h^dim), which is what is coded
(the finite-difference test checks it). Eq. 4.30's last case reads r ≥ 2h (docs/thesis-notes.md §4.1).

The hot loops call :func:`kernel_w` / :func:`kernel_dwdr`, which branch on the integer
``Kernel.code`` so that one compiled pair loop serves every kernel. The kernels multiply by
1/h rather than divide by h, so that inside a pair loop the only per-pair work is
multiplications (the reciprocal of the loop-invariant h is hoisted).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numba as nb
import numpy as np

PI = np.pi

# --------------------------------------------------------------------------------------
# Lucy, Eq. 4.26 (support h)


@nb.njit(cache=True, inline="always")
def _lucy_alpha(h, dim):
    if dim == 1:
        return 5.0 / (4.0 * h)
    if dim == 2:
        return 5.0 / (PI * h * h)
    return 105.0 / (16.0 * PI * h * h * h)


@nb.njit(cache=True, inline="always")
def lucy_w(r, h, dim):
    """Lucy kernel W_L(r, h), Eq. 4.26 [1/m^dim]."""
    q = r * (1.0 / h)
    if q >= 1.0:
        return 0.0
    a = 1.0 - q
    return _lucy_alpha(h, dim) * (1.0 + 3.0 * q) * a * a * a


@nb.njit(cache=True, inline="always")
def lucy_dwdr(r, h, dim):
    """dW_L/dr = −12 α r (1 − r/h)² / h² (Eq. 4.29, see module notes) [1/m^(dim+1)]."""
    q = r * (1.0 / h)
    if q >= 1.0:
        return 0.0
    a = 1.0 - q
    return (-12.0 * _lucy_alpha(h, dim) / h) * q * a * a


# --------------------------------------------------------------------------------------
# cubic spline, Eq. 4.27 (support 2h)


@nb.njit(cache=True, inline="always")
def _cubic_alpha(h, dim):
    if dim == 1:
        return 1.0 / (6.0 * h)
    if dim == 2:
        return 5.0 / (14.0 * PI * h * h)
    return 1.0 / (4.0 * PI * h * h * h)


@nb.njit(cache=True, inline="always")
def cubic_w(r, h, dim):
    """Cubic spline W_cs(r, h), Eq. 4.27 [1/m^dim]."""
    q = r * (1.0 / h)
    if q >= 2.0:
        return 0.0
    b = 2.0 - q
    if q < 1.0:
        a = 1.0 - q
        return _cubic_alpha(h, dim) * (b * b * b - 4.0 * a * a * a)
    return _cubic_alpha(h, dim) * b * b * b


@nb.njit(cache=True, inline="always")
def cubic_dwdr(r, h, dim):
    """dW_cs/dr, Eq. 4.30 (last case r ≥ 2h) [1/m^(dim+1)]."""
    q = r * (1.0 / h)
    if q >= 2.0:
        return 0.0
    b = 2.0 - q
    if q < 1.0:
        a = 1.0 - q
        return -3.0 * _cubic_alpha(h, dim) / h * (b * b - 4.0 * a * a)
    return -3.0 * _cubic_alpha(h, dim) / h * b * b


# --------------------------------------------------------------------------------------
# hyperbolic spline, Eq. 4.28 (support 2h)


@nb.njit(cache=True, inline="always")
def _hyper_alpha(h, dim):
    if dim == 1:
        return 1.0 / (7.0 * h)
    if dim == 2:
        return 1.0 / (3.0 * PI * h * h)
    return 15.0 / (62.0 * PI * h * h * h)


@nb.njit(cache=True, inline="always")
def hyperbolic_w(r, h, dim):
    """Hyperbolic-shaped spline W_hs(r, h), Eq. 4.28 [1/m^dim]."""
    q = r * (1.0 / h)
    if q >= 2.0:
        return 0.0
    if q < 1.0:
        return _hyper_alpha(h, dim) * (q * q * q - 6.0 * q + 6.0)
    b = 2.0 - q
    return _hyper_alpha(h, dim) * b * b * b


@nb.njit(cache=True, inline="always")
def hyperbolic_dwdr(r, h, dim):
    """dW_hs/dr, Eq. 4.31 [1/m^(dim+1)]."""
    q = r * (1.0 / h)
    if q >= 2.0:
        return 0.0
    if q < 1.0:
        return -_hyper_alpha(h, dim) / h * (6.0 - 3.0 * q * q)
    b = 2.0 - q
    return -3.0 * _hyper_alpha(h, dim) / h * b * b


# --------------------------------------------------------------------------------------
# Wendland C2 (support 2h)


@nb.njit(cache=True, inline="always")
def _wendland_alpha(h, dim):
    if dim == 1:
        return 5.0 / (8.0 * h)
    if dim == 2:
        return 7.0 / (4.0 * PI * h * h)
    return 21.0 / (16.0 * PI * h * h * h)


@nb.njit(cache=True, inline="always")
def wendland_w(r, h, dim):
    """Wendland C2 kernel [1/m^dim] (1D form (1−s)³(3s+1), 2D/3D (1−s)⁴(4s+1), s = r/2h)."""
    s = r * (0.5 / h)
    if s >= 1.0:
        return 0.0
    a = 1.0 - s
    if dim == 1:
        return _wendland_alpha(h, dim) * a * a * a * (3.0 * s + 1.0)
    return _wendland_alpha(h, dim) * a * a * a * a * (4.0 * s + 1.0)


@nb.njit(cache=True, inline="always")
def wendland_dwdr(r, h, dim):
    """dW/dr of the Wendland C2 kernel [1/m^(dim+1)]."""
    s = r * (0.5 / h)
    if s >= 1.0:
        return 0.0
    a = 1.0 - s
    if dim == 1:
        return (_wendland_alpha(h, dim) / h) * (-6.0 * s * a * a)
    return (_wendland_alpha(h, dim) / h) * (-10.0 * s * a * a * a)


# --------------------------------------------------------------------------------------
# dispatch by code (used inside the pair loops)

LUCY, CUBIC, HYPERBOLIC, WENDLAND = 0, 1, 2, 3


@nb.njit(cache=True, inline="always")
def kernel_w(code, r, h, dim):
    """W(r, h) of the kernel with integer ``code`` (see :data:`KERNELS`)."""
    if code == 0:
        return lucy_w(r, h, dim)
    if code == 1:
        return cubic_w(r, h, dim)
    if code == 2:
        return hyperbolic_w(r, h, dim)
    return wendland_w(r, h, dim)


@nb.njit(cache=True, inline="always")
def kernel_dwdr(code, r, h, dim):
    """dW/dr of the kernel with integer ``code``."""
    if code == 0:
        return lucy_dwdr(r, h, dim)
    if code == 1:
        return cubic_dwdr(r, h, dim)
    if code == 2:
        return hyperbolic_dwdr(r, h, dim)
    return wendland_dwdr(r, h, dim)


@nb.njit(cache=True, inline="always")
def kernel_dwdr_over_r(code, r, h, dim):
    """(dW/dr)/r [1/m^(dim+2)], the factor of the gradient ∇W = (dW/dr/r) r_ij, for r > 0.
    Lucy and Wendland C2 have dW/dr ∝ r: their quotient is a polynomial (no division per
    pair); the other kernels divide."""
    if code == 0:
        q = r * (1.0 / h)
        if q >= 1.0:
            return 0.0
        a = 1.0 - q
        return (-12.0 * _lucy_alpha(h, dim) / (h * h)) * a * a
    if code == 3:
        s = r * (0.5 / h)
        if s >= 1.0:
            return 0.0
        a = 1.0 - s
        if dim == 1:
            return (_wendland_alpha(h, dim) / (h * h)) * (-3.0 * a * a)
        return (_wendland_alpha(h, dim) / (h * h)) * (-5.0 * a * a * a)
    return kernel_dwdr(code, r, h, dim) / r


@dataclass(frozen=True)
class Kernel:
    """A registered kernel: Numba ``w(r, h, dim)``, ``dwdr(r, h, dim)``, its integer
    ``code`` for the pair loops and its support radius in units of h."""

    name: str
    code: int
    w: Callable
    dwdr: Callable
    support: float
    equation: str

    def support_radius(self, h: float) -> float:
        """Radius beyond which W = 0 [m] for smoothing length ``h`` [m]."""
        return self.support * h


KERNELS: dict[str, Kernel] = {
    "lucy": Kernel("lucy", LUCY, lucy_w, lucy_dwdr, 1.0, "Eq. 4.26"),
    "cubic_spline": Kernel("cubic_spline", CUBIC, cubic_w, cubic_dwdr, 2.0, "Eq. 4.27"),
    "hyperbolic_spline": Kernel("hyperbolic_spline", HYPERBOLIC, hyperbolic_w, hyperbolic_dwdr, 2.0, "Eq. 4.28"),
    "wendland_c2": Kernel("wendland_c2", WENDLAND, wendland_w, wendland_dwdr, 2.0, "Wendland (1995) C2"),
}


def get_kernel(name: str) -> Kernel:
    """The registered kernel called ``name`` (KeyError lists the choices)."""
    try:
        return KERNELS[name]
    except KeyError:
        raise KeyError(f"unknown kernel {name!r}; expected one of {sorted(KERNELS)}") from None
