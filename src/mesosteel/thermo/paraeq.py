"""Para-equilibrium Gibbs energies of multicomponent interstitial phases from a TDB, as Numba kernels.

A phase (M₁,M₂,…)_a(C,Va)_b of a CALPHAD database (BCC_A2, FCC_A1, cementite) at a fixed
ratio of its substitutional elements M_i — para-equilibrium: only carbon moves — has a
formula-unit Gibbs energy G_f(y, T) of the carbon site fraction y alone:

    G_f = P(y, T) + RT·[a·Σ y_i ln y_i + b·(y ln y + (1−y) ln(1−y))] + RT·ln(1+β(y))·g(T/T_C(y))

P (end members and excess terms), T_C and β are polynomials in y whose coefficients are
sums of the SGTE temperature basis (1, T, T ln T, T², …, 1/T⁹, ln T), piecewise in T.

:func:`build_template` reduces pycalphad's own symbolic model of a phase (``Model.models
['ref'] + ['xsmix']``, and the Curie temperature and magnetic moment sums of its
Inden–Hillert–Jarl term) to that form once per database and phase, keeping the
substitutional site fractions symbolic: a template is a list of monomials
y_M1^e1·…·y^k·B_j(T) per temperature interval. :func:`pack` evaluates a template at a
substitutional composition into a flat float64 vector (milliseconds); the ``@njit``
kernels here read it:

* :func:`g_mu_d2` — (G_m, μ_M, μ_C, d²G_m/dx_C²), G_m per mole of atoms, μ_C per mole of
  carbon, μ_M = (G_f − y·∂G_f/∂y)/a per mole of substitutional atoms (the "metal"
  potential of para-equilibrium), x_C the carbon mole fraction; the same bases as the
  Fe–C kernels of :mod:`mesosteel.thermo.kernels`.

Templates are cached in the user cache (:func:`mesosteel.thermo.tdb.cache_dir`), keyed by
the database's content, the phase and the element set.
"""
from __future__ import annotations

import math
import pickle

import numpy as np
from numba import njit

from .kernels import _JIT, _convert, _hj_g_c, _xlogx
from .tdb import TDBError, cache_dir, file_digest, load_database, write_pickle

#: Version of the template layout (bumped when the derivation changes: invalidates caches).
TEMPLATE_VERSION = 1

#: The temperature basis: (power of T, power of ln T) of each function, in kernel order.
BASIS = ((0, 0), (1, 0), (1, 1), (2, 0), (3, 0), (4, 0), (5, 0), (6, 0), (7, 0),
         (-1, 0), (-2, 0), (-3, 0), (-9, 0), (0, 1))
NB = len(BASIS)
ROW = NB + 1      # a coefficient row: its kind, then the NB basis coefficients
_BASIS_INDEX = {mn: j for j, mn in enumerate(BASIS)}
FIELDS = ("G", "TC", "BM")  # energy polynomial, Curie/Néel temperature, magnetic moment

# header of a packed vector
H_A, H_B, H_R, H_SSUB, H_AFM, H_IA, H_C1, H_C2, H_NBP, H_MAG = range(10)
H_K = 10          # K (polynomial order + 1) of the three fields: 10, 11, 12
H_OFF = 13        # offsets of the three coefficient blocks: 13, 14, 15
H_OBP = 16        # offset of the breakpoints
H_LAB = 17        # ln(a/b)
H_SIMPLE = 18     # 1: T_C and β are T-independent cubics in y, stored at H_TCQ and H_BMQ
H_TCQ = 19        # T_C = Σ_k q_k y^k, k = 0..3: 19..22
H_BMQ = 23        # β likewise: 23..26
HEADER = 27
R_GAS = 8.3145    # J/(mol K), pycalphad's value


# ------------------------------------------------------------------ template (symbolic, once)
def _piecewise_choice(expr, T, Tval, se):
    """expr with every Piecewise replaced by its branch at T = Tval (nested ones too)."""
    for _ in range(8):
        pw = expr.atoms(se.Piecewise)
        if not pw:
            return expr
        rep = {}
        for p in pw:
            a = p.args
            for e, c in zip(a[0::2], a[1::2]):
                if bool(c.subs({T: Tval})):
                    rep[p] = e
                    break
            else:
                rep[p] = se.Integer(0)
        expr = expr.xreplace(rep)
    raise TDBError("nested piecewise functions deeper than 8 levels in the TDB")


def _breakpoints(exprs, T, se) -> list[float]:
    bps: set[float] = set()

    def walk(c):
        if isinstance(c, (se.And, se.Or)):
            for q in c.args:
                walk(q)
            return
        for q in getattr(c, "args", ()):
            if q.is_Number:
                bps.add(float(q))

    for e in exprs:
        for p in e.atoms(se.Piecewise):
            for c in p.args[1::2]:
                if c.free_symbols <= {T}:
                    walk(c)
    return sorted(bps)


def _terms(expr, subs, y, T, se, what):
    """Expanded polynomial → list of (exponents of subs, k, basis j, coefficient)."""
    expr = se.expand(expr)
    args = expr.args if isinstance(expr, se.Add) else (expr,)
    lnT = se.log(T)
    index = {s: i for i, s in enumerate(subs)}
    out = []
    for term in args:
        coef = 1.0
        e = [0] * len(subs)
        k = 0
        m = 0
        n = 0
        for base, ex in term.as_powers_dict().items():
            if base.is_Number:
                coef *= float(base) ** float(ex)
                continue
            ie = float(ex)
            if ie != round(ie):
                raise TDBError(f"{what}: non-integer power {base}**{ex} in the TDB expression")
            ie = int(round(ie))
            if base == y:
                k += ie
            elif base == T:
                m += ie
            elif base == lnT:
                n += ie
            elif base in index:
                e[index[base]] += ie
            elif not base.free_symbols:
                coef *= float(base) ** ie
            else:
                raise TDBError(f"{what}: term {base} is outside the SGTE polynomial form")
        if (m, n) not in _BASIS_INDEX:
            raise TDBError(f"{what}: temperature function T**{m}*ln(T)**{n} is not supported")
        if k < 0 or min(e, default=0) < 0:
            raise TDBError(f"{what}: negative power of a site fraction")
        if coef != 0.0:
            out.append((tuple(e), k, _BASIS_INDEX[(m, n)], coef))
    return out


def build_template(dbf, phase: str, elements) -> dict:
    """Reduce pycalphad's model of ``phase`` for ``elements`` (+ C, VA) to a template.

    Requires two sublattices, substitutional (no vacancy) then (C, Va).
    """
    import symengine as se
    from pycalphad import Model, variables as v
    from tinydb import where

    if phase not in dbf.phases:
        raise TDBError(f"phase {phase} is not in the TDB (it has {', '.join(sorted(dbf.phases))})")
    ph = dbf.phases[phase]
    names = [sorted(str(s.name) for s in sub) for sub in ph.constituents]
    if len(names) != 2 or "C" not in names[1] or "VA" not in names[1] or "VA" in names[0]:
        raise TDBError(f"phase {phase}: not of the form (M,...)_a(C,Va)_b (constituents {names})")
    subs_el = [e for e in sorted({e.upper() for e in elements}) if e in names[0]]
    if not subs_el:
        raise TDBError(f"phase {phase}: none of {sorted(elements)} on its first sublattice")
    model = Model(dbf, subs_el + ["C", "VA"], phase)
    for name in ("2st", "ein", "vol", "ord"):
        if model.models.get(name, 0) != 0:
            raise TDBError(f"phase {phase}: model contribution {name!r} is not supported")
    a, b = (float(r) for r in model.site_ratios)
    T = v.T
    y = se.Symbol("y_C")
    # plain symbols for the substitutional site fractions (pycalphad's compare slowly);
    # pressure fixed at 1 atm (the default of pycalphad's calculate)
    ysub = [se.Symbol(f"y_{e}") for e in subs_el]
    rep = {v.Y(phase, 1, "C"): y, v.Y(phase, 1, "VA"): 1 - y, v.P: se.Float(101325.0)}
    rep.update({v.Y(phase, 0, e): s for e, s in zip(subs_el, ysub)})
    fields = {"G": (model.models["ref"] + model.models["xsmix"]).xreplace(rep)}
    afm = ph.model_hints.get("ihj_magnetic_afm_factor", 0.0)
    p = ph.model_hints.get("ihj_magnetic_structure_factor", 0.0)
    magnetic = bool(p) and model.models["mag"] != 0
    if magnetic and afm == 0:
        raise TDBError(f"phase {phase}: the Xiong magnetic model is not supported")
    for f, typ in (("TC", "TC"), ("BM", "BMAGN")):
        if magnetic:
            q = ((where("phase_name") == ph.name) & (where("parameter_type") == typ)
                 & (where("constituent_array").test(model._array_validity)))
            expr = model.symbol_replace(model.redlich_kister_sum(ph, dbf.search, q), model._symbols)
            fields[f] = se.sympify(expr).xreplace(rep)
        else:
            fields[f] = se.Integer(0)
    bps = _breakpoints(fields.values(), T, se)
    edges = [-math.inf] + bps + [math.inf]
    terms = {f: [] for f in FIELDS}
    for r in range(len(edges) - 1):
        lo, hi = edges[r], edges[r + 1]
        Tm = (lo + hi) / 2 if math.isfinite(lo) and math.isfinite(hi) else (hi - 1.0 if math.isfinite(hi) else lo + 1.0)
        for f in FIELDS:
            er = _piecewise_choice(fields[f], T, Tm, se)
            terms[f] += [(r,) + t for t in _terms(er, ysub, y, T, se, f"{phase} {f}")]
    arrays = {}
    for f in FIELDS:
        t = terms[f]
        arrays[f] = {
            "r": np.array([q[0] for q in t], np.int64),
            "e": np.array([q[1] for q in t], np.int64).reshape(len(t), len(subs_el)),
            "k": np.array([q[2] for q in t], np.int64),
            "j": np.array([q[3] for q in t], np.int64),
            "c": np.array([q[4] for q in t], float),
        }
    return {"version": TEMPLATE_VERSION, "phase": phase, "elements": subs_el, "a": a, "b": b,
            "afm": float(afm), "p": float(p), "magnetic": magnetic, "breakpoints": np.array(bps),
            "fields": arrays}


def template(tdb_path, phase: str, elements) -> dict:
    """:func:`build_template` of a TDB file, cached on disk per (TDB content, phase, element
    set); pycalphad is imported only when the cache lacks it."""
    els = sorted({e.upper() for e in elements} - {"C", "VA"})
    key = f"{file_digest(tdb_path)}-{phase}-{'_'.join(els)}-v{TEMPLATE_VERSION}"
    path = cache_dir() / "templates" / f"{key}.pkl"
    t = _TEMPLATES.get(str(path))
    if t is None and path.exists():
        try:
            with open(path, "rb") as fh:
                t = pickle.load(fh)
        except Exception:  # a truncated cache file: rebuild it
            t = None
    if t is None:
        try:
            t = build_template(load_database(tdb_path), phase, els)
        except TDBError as err:  # remembered too: a phase the kernels cannot take stays so
            t = {"error": str(err)}
        write_pickle(path, t)
    _TEMPLATES[str(path)] = t
    if "error" in t:
        raise TDBError(t["error"])
    return t


_TEMPLATES: dict[str, dict] = {}


# ------------------------------------------------------------------ packing (per composition)
def substitutional_site_fractions(tpl: dict, composition: dict) -> np.ndarray:
    """Site fractions of the template's substitutional elements: u-fractions normalised to 1.

    ``composition`` maps element → mole fraction (carbon ignored); elements the template's
    phase lacks raise :class:`TDBError`.
    """
    comp = {k.upper(): float(v) for k, v in composition.items() if k.upper() not in ("C", "VA")}
    unknown = [e for e, val in comp.items() if val > 0 and e not in tpl["elements"]]
    if unknown:
        raise TDBError(f"phase {tpl['phase']} has no {', '.join(unknown)} in the TDB")
    ys = np.array([comp.get(e, 0.0) for e in tpl["elements"]])
    if ys.sum() <= 0:
        raise TDBError("no substitutional element (Fe, Mn, ...) in the composition")
    return ys / ys.sum()


def _block(C: np.ndarray) -> np.ndarray:
    """Coefficient array C[range, k, basis] → kernel rows [kind, c_0 … c_13] (see _poly)."""
    kind = np.where(np.any(C[:, :, 2:] != 0, axis=2), 3.0,
                    np.where(C[:, :, 1] != 0, 2.0, np.where(C[:, :, 0] != 0, 1.0, 0.0)))
    return np.concatenate([kind[:, :, None], C], axis=2)


def _assemble(H: np.ndarray, bps: np.ndarray, Cs: list[np.ndarray]) -> np.ndarray:
    """Header + breakpoints + the three field blocks, offsets and the T_C/β shortcut set."""
    H = H.copy()
    nr = bps.size + 1
    H[H_NBP] = bps.size
    H[H_OBP] = HEADER
    simple = True
    for i, C in enumerate(Cs[1:]):
        K = C.shape[1]
        if K > 4 or np.any(C[:, :, 1:]) or np.any(C[:, :, 0] != C[:1, :, 0]):
            simple = False
        else:
            H[(H_TCQ, H_BMQ)[i]:(H_TCQ, H_BMQ)[i] + 4] = np.pad(C[0, :, 0], (0, 4 - K))
    H[H_SIMPLE] = float(simple)
    off = HEADER + bps.size
    blocks = []
    for i, C in enumerate(Cs):
        assert C.shape[0] == nr
        H[H_K + i] = C.shape[1]
        H[H_OFF + i] = off
        blocks.append(_block(C).ravel())
        off += blocks[-1].size
    return np.ascontiguousarray(np.concatenate([H, bps] + blocks))


def pack(tpl: dict, composition: dict) -> np.ndarray:
    """The kernel vector of a template's phase at a substitutional composition.

    Layout: header (``H_*``), breakpoints, then per field f ∈ (G, T_C, β) a block of rows
    [kind, C_f[range, k, 0…13]], the coefficient of y^k·B_j(T).
    """
    ys = substitutional_site_fractions(tpl, composition)
    bps = tpl["breakpoints"]
    nr = bps.size + 1
    Cs = []
    for f in FIELDS:
        A = tpl["fields"][f]
        K = int(A["k"].max()) + 1 if A["k"].size else 1
        C = np.zeros((nr, K, NB))
        if A["c"].size:
            mono = A["c"] * np.prod(ys[None, :] ** A["e"], axis=1)
            np.add.at(C, (A["r"], A["k"], A["j"]), mono)
        Cs.append(C)
    a, b, p, afm = tpl["a"], tpl["b"], tpl["p"], tpl["afm"]
    H = np.zeros(HEADER)
    H[H_A], H[H_B], H[H_R] = a, b, R_GAS
    nz = ys[ys > 0]
    H[H_SSUB] = a * float(np.sum(nz * np.log(nz)))
    H[H_AFM] = afm if afm else 1.0
    if tpl["magnetic"]:
        H[H_IA] = 1.0 / (518.0 / 1125.0 + (11692.0 / 15975.0) * (1.0 / p - 1.0))
        H[H_C1] = 79.0 / (140.0 * p)
        H[H_C2] = (474.0 / 497.0) * (1.0 / p - 1.0)
        H[H_MAG] = 1.0
    H[H_LAB] = math.log(a / b)
    return _assemble(H, bps, Cs)


def at_temperature(P: np.ndarray, T: float) -> np.ndarray:
    """The kernel vector of P with its temperature polynomials evaluated at T [K]: the same
    kernels then cost a Horner sum per coefficient. Exact at T only (the kernels still take
    T, for RT and T/T_C): pass the same T."""
    B = np.array(_tbasis(float(T)))
    r = _range(P, float(T))
    H = P[:HEADER]
    Cs = []
    for f in range(3):
        K = int(H[H_K + f])
        o = int(H[H_OFF + f]) + r * K * ROW
        rows = P[o:o + K * ROW].reshape(K, ROW)[:, 1:]
        C = np.zeros((1, K, NB))
        C[0, :, 0] = rows @ B
        Cs.append(C)
    return _assemble(H, np.zeros(0), Cs)


# ------------------------------------------------------------------ kernels
@njit(inline="always", **_JIT)
def _range(P, T):
    o = int(P[H_OBP])
    n = int(P[H_NBP])
    r = 0
    while r < n and T >= P[o + r]:
        r += 1
    return r


@njit(inline="always", **_JIT)
def _tbasis(T):
    """The basis of :data:`BASIS` at T."""
    lnT = math.log(T)
    T2 = T * T
    T3 = T2 * T
    iT = 1.0 / T
    iT2 = iT * iT
    iT3 = iT2 * iT
    return (1.0, T, T * lnT, T2, T3, T2 * T2, T2 * T3, T3 * T3, T3 * T3 * T, iT, iT2, iT3,
            iT3 * iT3 * iT3, lnT)


@njit(inline="always", **_JIT)
def _dot(P, q, B):
    return (P[q] + P[q + 1] * B[1] + P[q + 2] * B[2] + P[q + 3] * B[3] + P[q + 4] * B[4]
            + P[q + 5] * B[5] + P[q + 6] * B[6] + P[q + 7] * B[7] + P[q + 8] * B[8]
            + P[q + 9] * B[9] + P[q + 10] * B[10] + P[q + 11] * B[11] + P[q + 12] * B[12]
            + P[q + 13] * B[13])


@njit(inline="always", **_JIT)
def _poly(P, field, r, Bv, y):
    """Field polynomial Σ_k c_k(T) y^k and its first two y-derivatives.

    Each row (one k) is [kind, c_0 … c_13]: kind 0 zero, 1 constant, 2 c_0 + c_1·T,
    3 the whole basis (most excess terms are a + b·T; the end members use all of it).
    """
    K = int(P[H_K + field])
    o = int(P[H_OFF + field]) + r * K * ROW
    v = 0.0
    d1 = 0.0
    d2 = 0.0
    for k in range(K - 1, -1, -1):
        q = o + k * ROW
        kind = P[q]
        if kind == 0.0:
            ck = 0.0
        elif kind == 1.0:
            ck = P[q + 1]
        elif kind == 2.0:
            ck = P[q + 1] + P[q + 2] * Bv[1]
        else:
            ck = _dot(P, q + 1, Bv)
        d2 = d2 * y + 2.0 * d1
        d1 = d1 * y + v
        v = v * y + ck
    return v, d1, d2


@njit(inline="always", **_JIT)
def _cubic(P, o, y):
    """q_0 + q_1 y + q_2 y² + q_3 y³ (coefficients at P[o:o+4]) and two y-derivatives."""
    q0, q1, q2, q3 = P[o], P[o + 1], P[o + 2], P[o + 3]
    return (q0 + y * (q1 + y * (q2 + y * q3)), q1 + y * (2.0 * q2 + 3.0 * y * q3),
            2.0 * q2 + 6.0 * y * q3)


@njit(inline="always", **_JIT)
def _magnetic(P, r, Bv, y, T):
    """R T ln(1+β) g(τ), τ = T/T_C, and its y-derivatives (pycalphad's IHJ branches)."""
    if P[H_MAG] == 0.0:
        return 0.0, 0.0, 0.0
    afm = P[H_AFM]
    if P[H_SIMPLE] != 0.0:
        tc, dtc, d2tc = _cubic(P, H_TCQ, y)
        bm, dbm, d2bm = _cubic(P, H_BMQ, y)
    else:
        tc, dtc, d2tc = _poly(P, 1, r, Bv, y)
        bm, dbm, d2bm = _poly(P, 2, r, Bv, y)
    if tc == 0.0:
        return 0.0, 0.0, 0.0
    if tc < 0.0:
        tc /= afm
        dtc /= afm
        d2tc /= afm
    if bm <= 0.0:
        bm /= afm
        dbm /= afm
        d2bm /= afm
    if tc == T:
        return 0.0, 0.0, 0.0
    iden = 1.0 / (tc + 1e-9)
    tau = T * iden
    g, dg, d2g = _hj_g_c(tau, P[H_IA], P[H_C1], P[H_C2])
    q = dtc * iden
    dtau = -tau * q
    d2tau = tau * (2.0 * q * q - d2tc * iden)
    lb = math.log1p(bm)
    ib = 1.0 / (1.0 + bm)
    dlb = dbm * ib
    d2lb = d2bm * ib - dlb * dlb
    RT = P[H_R] * T
    m = RT * lb * g
    dm = RT * (dlb * g + lb * dg * dtau)
    d2m = RT * (d2lb * g + 2.0 * dlb * dg * dtau + lb * (d2g * dtau * dtau + dg * d2tau))
    return m, dm, d2m


@njit(inline="always", **_JIT)
def _gf_b(P, y, ly, T, Bv):
    """(G_f, ∂G_f/∂y, ∂²G_f/∂y²) per formula unit, basis Bv = _tbasis(T), ly = ln y."""
    r = _range(P, T)
    g, d1, d2 = _poly(P, 0, r, Bv, y)
    m, dm, d2m = _magnetic(P, r, Bv, y, T)
    RT = P[H_R] * T
    bRT = P[H_B] * RT
    # y ln y -> 0 and 1/y -> inf at y = 0 (ly = ln y is shared with the other phase)
    e2, lyv, iyv = _xlogx(1.0 - y)
    ent = (y * ly if y > 0.0 else 0.0) + e2
    iy = 1.0 / y if y > 0.0 else math.inf
    gf = g + m + RT * P[H_SSUB] + bRT * ent
    dgf = d1 + dm + bRT * (ly - lyv)
    d2gf = d2 + d2m + bRT * (iy + iyv)
    return gf, dgf, d2gf


@njit(**_JIT)
def gf_y(P, y, T):
    """(G_f, ∂G_f/∂y, ∂²G_f/∂y²) per formula unit [J/mol] at carbon site fraction y."""
    return _gf_b(P, y, math.log(y) if y > 0.0 else -math.inf, T, _tbasis(T))


@njit(inline="always", **_JIT)
def _g_mu_d2_b(P, x, T, Bv, lu):
    a = P[H_A]
    b = P[H_B]
    y = a * x / (b * (1.0 - x))
    gf, dgf, d2gf = _gf_b(P, y, lu + P[H_LAB], T, Bv)
    return _convert(0, a, b, x, gf, dgf, d2gf)


@njit(inline="always", **_JIT)
def _lu(x):
    return math.log(x / (1.0 - x)) if x > 0.0 else -math.inf


@njit(**_JIT)
def g_mu_d2(P, x, T):
    """(G_m [J/mol atoms], μ_M [J/mol substitutional atoms], μ_C [J/mol C], d²G_m/dx_C²).

    x is the carbon mole fraction, 0 ≤ x < b/(a+b); T in K. Substitutional ratios are
    those packed in P.
    """
    return _g_mu_d2_b(P, x, T, _tbasis(T), _lu(x))


@njit(**_JIT)
def g_mu_d2_pair(Pa, Pg, x, T):
    """:func:`g_mu_d2` of two phases at one (x, T), sharing the temperature basis and ln u."""
    Bv = _tbasis(T)
    lu = _lu(x)
    ga, ma, ca, da = _g_mu_d2_b(Pa, x, T, Bv, lu)
    gg, mg, cg, dg = _g_mu_d2_b(Pg, x, T, Bv, lu)
    return ga, ma, ca, da, gg, mg, cg, dg


@njit(**_JIT)
def eval_arrays(P, x, T, out):
    """out[k, i] = (G_m, μ_M, μ_C, d²G_m/dx²)[k] at (x[i], T[i]). Serial: it serves the
    Python API's small arrays (thread start-up would dominate); fields call the scalar
    kernels from their own parallel loops."""
    for i in range(x.shape[0]):
        r = g_mu_d2(P, x[i], T[i])
        for k in range(4):
            out[k, i] = r[k]


# ------------------------------------------------------------------ solvers
@njit(**_JIT)
def x_at(P, target, T, mode):
    """Carbon mole fraction where μ_C (mode 0) or dG_m/dx = μ_C − μ_M (mode 1) equals
    ``target`` [J/mol] at T; both rise monotonically with x in a convex phase. Bisection in
    z = ln y over y ∈ [e^-575, 1 − 1e-6] to float64 resolution; NaN if not bracketed."""
    a = P[H_A]
    b = P[H_B]
    lo = -575.0
    hi = math.log(1.0 - 1e-6)

    def resid(z):
        y = math.exp(z)
        g, mm, mc, d2 = g_mu_d2(P, b * y / (a + b * y), T)
        return (mc - target) if mode == 0 else (mc - mm - target)

    if not (resid(lo) < 0.0 < resid(hi)):
        return math.nan
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if resid(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    y = math.exp(0.5 * (lo + hi))
    return b * y / (a + b * y)


@njit(**_JIT)
def nucleation_driving_force(Pa, Pg, x, T):
    """Parallel tangent (ΔG_m [J/mol of atoms], x_n) of ferrite Pa nucleating in austenite Pg
    of carbon x: dG_α/dx(x_n) = dG_γ/dx(x), ΔG_m = μ_M^α(x_n) − μ_M^γ(x); at x = 0 the
    nucleus is carbon-free too and ΔG_m = G_α − G_γ."""
    g, mm, mc, d2 = g_mu_d2(Pg, x, T)
    if x <= 0.0:
        return g_mu_d2(Pa, 0.0, T)[0] - g, 0.0
    xn = x_at(Pa, mc - mm, T, 1)
    if math.isnan(xn):
        return math.nan, math.nan
    return g_mu_d2(Pa, xn, T)[1] - mm, xn
