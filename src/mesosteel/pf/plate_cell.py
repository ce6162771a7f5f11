"""Per-cell physics of the plate phase-field models (martensite, bainite), written once for
the CPU tile loops and the CUDA kernels.

The CPU kernels (:mod:`.martensite_kernel`, :mod:`.bainite_kernel`) call these functions
inside their tile loops; the CUDA kernels (:mod:`mesosteel.gpu.pf_cuda`,
:mod:`mesosteel.gpu.bainite_cuda`) call the same functions compiled for the device
(:func:`mesosteel.gpu.twin.device_twin`), one thread per cell. Only the loop shapes
differ between the targets; the arithmetic, and so the rounding, is this file's.

Each function is a small ``@njit(inline="always")`` function (inlined into the loop by
Numba, so the grouping costs nothing at run time) whose arguments are the tuples in which
the data travel together:

``fields``
    flat (C order) views of the padded arrays a cell reads: ``(phi, ids)``, for bainite
    ``(phi, ids, c)``; ghosts φ 0, ids −1.
``c``
    the cell's flat index (int64) in those views. A neighbour is ``c + offs[m]``, read
    through an unsigned index so that Numba skips the negative-index wraparound test.
``nbr = (offs, wts, ex, ey, ez, sx, sy)``
    the 27-neighbour table of :func:`neighbour_table` (C order of the offsets di, dj, dk,
    so ``m = 13`` is the cell itself and 22, 4, 16, 10, 14, 12 are its +x, −x, +y, −y, +z,
    −z faces) and the x and y strides of the flat views (z stride 1).
``plates = (claimable, active)``
    per id: the austenite grain of a plate while the plate grows, −1 for every other id
    and for a stopped plate (:func:`growing_parents`), and 1 while the plate grows.
``model = (n_grains, stencil, claim, a_lap, a_well, scale, mobility, dt)``
    ids 1..n_grains are austenite grains; stencil 0 isotropic 27-point, 1 central
    2-point / 7-point; the φ a plate neighbour must exceed for an austenite cell to join
    it; ε²/Δx² and 1/(2ω) [J/m³]; S; M_φ [m³/(J s)]; Δt [s].
``q = (xx, yy, zz, xy, xz, yz)``
    the driving-force matrix [J/m³] of the cell's plate *at this cell*: martensite's
    from its variant (and stress), bainite's from the cell's carbon (Eq. 3.31).

The CPU tile loops build these tuples *inside* their ``prange`` body from arrays passed to
the parallel loop one by one: a tuple of arrays made before the loop and captured by it
made the bainite φ step of the demo case 8–13 % slower (``benchmarks/plate_kernels.py
--demo``). The claim scan computes its 27 offsets from the strides and reads one table
(``claimable``) per plate neighbour: the table-driven scan with a second ``active`` test
was 12–25 % slower on a martensite state where nearly every cell only scans.

Gradients are in grid units (∇φ per grid spacing, ∇²φ·Δx²), as
:mod:`.martensite_kernel` documents.
"""
from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def dwell(p):
    """φ(1 − φ)(1 − 2φ): the derivative of the double well φ²(1 − φ)²/2."""
    return p * (1.0 - p) * (1.0 - 2.0 * p)


@nb.njit(cache=True)
def neighbour_table(w, sx, sy):
    """Flat offsets, weights and unit vectors of the 27 neighbours (C order of di, dj, dk)
    for x and y strides ``sx``, ``sy`` of a padded array (z stride 1), and the strides:
    the ``nbr`` tuple of the module docstring."""
    offs = np.empty(27, dtype=np.int64)
    wts = np.empty(27)
    ex = np.empty(27)
    ey = np.empty(27)
    ez = np.empty(27)
    m = 0
    for di in range(-1, 2):
        for dj in range(-1, 2):
            for dk in range(-1, 2):
                offs[m] = di * sx + dj * sy + dk
                wts[m] = w[di + 1, dj + 1, dk + 1]
                ex[m] = di
                ey[m] = dj
                ez[m] = dk
                m += 1
    return offs, wts, ex, ey, ez, sx, sy


@nb.njit(cache=True, inline="always")
def growing_parent(parent, active, b):
    """Entry ``b`` of ``claimable``: the grain of plate ``b`` while it grows, else −1."""
    return parent[b] if active[b] == 1 else -1


@nb.njit(cache=True)
def growing_parents(parent, active):
    """The ``claimable`` table of ``plates`` (:func:`growing_parent` of every id)."""
    out = np.empty_like(parent)
    for b in range(parent.shape[0]):
        out[b] = growing_parent(parent, active, b)
    return out


@nb.njit(cache=True, inline="always")
def claim_plate(fields, c, nbr, plates, a, n_grains, claim):
    """The plate an austenite cell of grain ``a`` joins: among its neighbours that belong
    to a growing plate of grain ``a`` with φ > ``claim``, the one with the largest φ (the
    first in neighbour order on a tie); −1 if there is none."""
    ph = fields[0]
    idf = fields[1]
    claimable = plates[0]
    sx = nbr[5]
    sy = nbr[6]
    best = -1
    bphi = claim
    for di in range(-1, 2):  # the order of the neighbour table
        for dj in range(-1, 2):
            row = c + di * sx + dj * sy
            for dk in range(-1, 2):
                q = np.uint64(row + dk)
                b = idf[q]
                if b > n_grains:
                    if claimable[b] == a:
                        pb = ph[q]
                        if pb > bphi:
                            bphi = pb
                            best = b
    return best


@nb.njit(cache=True, inline="always")
def _masked(ph, idf, c, a):
    q = np.uint64(c)
    return ph[q] if idf[q] == a else 0.0


# D3Q27 weights by the number of non-zero offsets (|di| + |dj| + |dk|), as in
# :func:`mesosteel.pf.martensite_kernel.isotropic_weights`
_W0, _W1, _W2, _W3 = 8 / 27, 2 / 27, 1 / 54, 1 / 216


@nb.njit(cache=True, inline="always")
def _row_terms(ph, idf, r, a, w_side, w_mid, ex, ey, acc):
    """The three neighbours ``r − 1, r, r + 1`` (dk = −1, 0, 1) of one (di, dj) row of the
    27-point stencil, masked to plate ``a``, added to ``acc = (Σwφ, Σw e_x φ, Σw e_y φ,
    Σw e_z φ)`` in the order of the neighbour table; ``ex``, ``ey`` are the row's di, dj.

    A masked neighbour adds w·0 = +0, which leaves every sum as it was (a sum that starts
    at +0 never becomes −0), and a term with e = 0 is left out rather than added as 0·wφ:
    the sums are those of the table-driven loop bit for bit."""
    sw, gx, gy, gz = acc
    for dk in range(-1, 2):
        q = np.uint64(r + dk)
        v = ph[q]
        v = v if idf[q] == a else 0.0
        wv = (w_mid if dk == 0 else w_side) * v
        sw += wv
        if ex == 1:
            gx += wv
        elif ex == -1:
            gx -= wv
        if ey == 1:
            gy += wv
        elif ey == -1:
            gy -= wv
        if dk == 1:
            gz += wv
        elif dk == -1:
            gz -= wv
    return sw, gx, gy, gz


@nb.njit(cache=True, inline="always")
def masked_stencil(fields, c, nbr, stencil, a, pc):
    """(∂φ/∂x, ∂φ/∂y, ∂φ/∂z per grid spacing, ∇²φ·Δx²) at cell ``c`` of plate ``a``: every
    neighbour of another id reads as φ = 0 (a wall of austenite the plate cannot enter),
    the cell itself as ``pc``.

    ``stencil`` 0: the D3Q27 weights, ∇φ = 3 Σ w e φ, ∇²φ = 6 (Σ w φ − φ_c) (the weights
    sum to 1), written out row by row with the weights as constants (the loop over the
    neighbour table ran at a third of the speed on filled plates); 1: central differences
    and the 7-point Laplacian."""
    ph = fields[0]
    idf = fields[1]
    offs = nbr[0]
    sx, sy = nbr[5], nbr[6]
    if stencil == 0:
        acc = (0.0, 0.0, 0.0, 0.0)
        acc = _row_terms(ph, idf, c - sx - sy, a, _W3, _W2, -1, -1, acc)
        acc = _row_terms(ph, idf, c - sx, a, _W2, _W1, -1, 0, acc)
        acc = _row_terms(ph, idf, c - sx + sy, a, _W3, _W2, -1, 1, acc)
        acc = _row_terms(ph, idf, c - sy, a, _W2, _W1, 0, -1, acc)
        acc = _row_terms(ph, idf, c, a, _W1, _W0, 0, 0, acc)
        acc = _row_terms(ph, idf, c + sy, a, _W2, _W1, 0, 1, acc)
        acc = _row_terms(ph, idf, c + sx - sy, a, _W3, _W2, 1, -1, acc)
        acc = _row_terms(ph, idf, c + sx, a, _W2, _W1, 1, 0, acc)
        acc = _row_terms(ph, idf, c + sx + sy, a, _W3, _W2, 1, 1, acc)
        sw, gx, gy, gz = acc
        return gx * 3.0, gy * 3.0, gz * 3.0, 6.0 * (sw - pc)
    vxp = _masked(ph, idf, c + offs[22], a)
    vxm = _masked(ph, idf, c + offs[4], a)
    vyp = _masked(ph, idf, c + offs[16], a)
    vym = _masked(ph, idf, c + offs[10], a)
    vzp = _masked(ph, idf, c + offs[14], a)
    vzm = _masked(ph, idf, c + offs[12], a)
    lap = vxp + vxm + vyp + vym + vzp + vzm - 6.0 * pc
    return 0.5 * (vxp - vxm), 0.5 * (vyp - vym), 0.5 * (vzp - vzm), lap


@nb.njit(cache=True, inline="always")
def driving_force(q, gx, gy, gz, scale):
    """S·g = S ∇φᵀ Q ∇φ [J/m³] (thesis Eq. 3.31) for the symmetric matrix ``q``."""
    return scale * (q[0] * gx * gx + q[1] * gy * gy + q[2] * gz * gz
                    + 2.0 * (q[3] * gx * gy + q[4] * gx * gz + q[5] * gy * gz))


@nb.njit(cache=True, inline="always")
def phi_rate(pc, lap, g, a_lap, a_well, mobility):
    """∂φ/∂t [1/s] = M_φ [ε²∇²φ − φ(1 − φ)(1 − 2φ)/(2ω) − 30φ²(1 − φ)² S g] (Eq. 3.19 with
    the sign convention of the driving force, h'(φ) = 30φ²(1 − φ)²)."""
    hp = 30.0 * pc * pc * (1.0 - pc) * (1.0 - pc)
    return mobility * (a_lap * lap - a_well * dwell(pc) - hp * g)


@nb.njit(cache=True, inline="always")
def plate_phi(fields, c, nbr, model, a, p0, q):
    """(φ after one explicit Euler step, S·g [J/m³]) of cell ``c`` in plate ``a``, whose φ
    was ``p0`` (read as 0 for a cell joining the plate in this step) and whose driving
    force matrix here is ``q``: the φ update the martensite and bainite models share."""
    return stencil_phi(fields, c, nbr, model, model[1], a, p0, q)


@nb.njit(cache=True, inline="always")
def stencil_phi(fields, c, nbr, model, stencil, a, p0, q):
    """:func:`plate_phi` with the stencil given apart from ``model``: a literal stencil lets
    the compiler drop the other stencil's branch from a row loop (:func:`plate_row_step`)."""
    a_lap, a_well, scale, mobility, dt = model[3], model[4], model[5], model[6], model[7]
    pc = p0 if fields[1][np.uint64(c)] == a else 0.0
    gx, gy, gz, lap = masked_stencil(fields, c, nbr, stencil, a, pc)
    g = driving_force(q, gx, gy, gz, scale)
    return pc + dt * phi_rate(pc, lap, g, a_lap, a_well, mobility), g


@nb.njit(cache=True, inline="always")
def plate_row(Q, a):
    """Row ``a`` of an (n_ids, 6) matrix table as a tuple (the ``q`` of plate ``a``)."""
    return Q[a, 0], Q[a, 1], Q[a, 2], Q[a, 3], Q[a, 4], Q[a, 5]


#: the shortest z-row :func:`plate_row_step` takes: in rows of 8 cells (8³ tiles) the row
#: loop was slower than the cell-by-cell loop, in rows of 16 faster (docs/performance.md)
ROW_MIN = 16


@nb.njit(cache=True, inline="always")
def plate_of_row(idf, base, ka, kb, n_grains):
    """The plate id shared by every cell ``base + ka .. base + kb − 1`` of a z-row, 0 if the
    row holds another id anywhere (austenite, a boundary, a second plate) or is shorter than
    :data:`ROW_MIN` cells (the partial tiles at the far z-face)."""
    if kb - ka < ROW_MIN:
        return 0
    a = idf[np.uint64(base + ka)]
    if a <= n_grains:
        return 0
    for k in range(ka + 1, kb):
        if idf[np.uint64(base + k)] != a:
            return 0
    return a


@nb.njit(cache=True, inline="always")
def _row_phi(fields, base, ka, kb, nbr, model, stencil, a, q, phn, dff):
    """φ and S·g of the cells ``base + ka .. base + kb − 1`` of plate ``a`` with the stencil
    ``stencil`` (a constant at each call site of :func:`plate_row_step`)."""
    ph = fields[0]
    for k in range(ka, kb):
        c = base + k
        pn, g = stencil_phi(fields, c, nbr, model, stencil, a, ph[np.uint64(c)], q)
        phn[np.uint64(c)] = pn
        dff[np.uint64(c)] = g


@nb.njit(cache=True, inline="always")
def plate_row_step(fields, base, ka, kb, nbr, model, a, q, phn, idn, dff):
    """:func:`plate_phi` on every cell of a z-row of plate ``a`` (all its cells hold ``a``;
    the plate's matrix ``q`` is the same along the row), written to ``phn``, ``idn``, ``dff``;
    returns whether any φ changed. The same arithmetic per cell as the cell-by-cell loop; the
    row loop writes only φ and S·g, so that LLVM can vectorise it across the row."""
    if model[1] == 0:  # one loop per stencil, each with its stencil as a constant
        _row_phi(fields, base, ka, kb, nbr, model, 0, a, q, phn, dff)
    else:
        _row_phi(fields, base, ka, kb, nbr, model, 1, a, q, phn, dff)
    ph = fields[0]
    ch = False
    for k in range(ka, kb):
        cu = np.uint64(base + k)
        idn[cu] = a
        if phn[cu] != ph[cu]:
            ch = True
    return ch
