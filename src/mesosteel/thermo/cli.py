"""``mesosteel thermo``: the Fe–C diagram, point properties, the common tangent; a steel's
T0/T0′/PE/Bs/Ms (``steel``) and Ms of a table of steels (``ms``).

The lead's :mod:`mesosteel.cli` calls :func:`register` with its sub-parsers; each command
sets ``func`` to a handler ``handler(args) -> int`` (the exit code). :func:`main` builds a
stand-alone parser (used by the tests and by ``python -m mesosteel.thermo.cli``).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Sequence

from .constants import BAINITE_STORED_ENERGY, MOLAR_VOLUME_M3


def _db():
    from .fec import FeC

    return FeC()


def _cmd_diagram(args: argparse.Namespace) -> int:
    from . import diagram

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    data = diagram.lines(_db(), n=args.points, T_min=args.t_min, stored_energy=args.stored_energy)
    diagram.plot_diagram(data, out)
    csv_path = diagram.write_csv(out.with_suffix(".csv"), data)
    print(f"wrote {out} and {csv_path}")
    return 0


def _point(db, x: float, T: float, molar_volume: float, stored_energy: float) -> dict:
    res: dict = {"T_K": T, "x_C": x, "basis": "J per mole of atoms unless stated"}
    for phase in ("BCC_A2", "FCC_A1"):
        mu_fe, mu_c = db.chemical_potentials(phase, x, T)
        res[phase] = {
            "G_J_per_mol": db.gibbs(phase, x, T),
            "G_J_per_mol_Fe": db.gibbs(phase, x, T, per="Fe"),
            "mu_Fe_J_per_mol": mu_fe,
            "mu_C_J_per_mol": mu_c,
            "d2G_dx2_J_per_mol": db.d2gibbs(phase, x, T),
        }
    res["dG_alpha_minus_gamma_J_per_mol_Fe"] = db.delta_g(x, T, per="Fe")
    res["K_J_per_m3"] = db.driving_force(x, T, molar_volume=molar_volume)
    res["molar_volume_m3_per_mol_Fe"] = molar_volume
    res["T0_K"] = db.t0_temperature(x)
    res["T0prime_K"] = db.t0_temperature(x, stored_energy=stored_energy)
    res["stored_energy_J_per_mol"] = stored_energy
    return res


def _cmd_point(args: argparse.Namespace) -> int:
    db = _db()
    for phase in ("BCC_A2", "FCC_A1"):
        if not 0.0 < args.x < db.x_max(phase):
            print(f"error: --x must lie in (0, {db.x_max('FCC_A1')}) [C mole fraction]", file=sys.stderr)
            return 2
    if not args.T > 0.0:
        print("error: --T must be > 0 [K]", file=sys.stderr)
        return 2
    res = _point(db, args.x, args.T, args.molar_volume, args.stored_energy)
    if args.json:
        print(json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v)
                          for k, v in res.items()}, indent=2))
        return 0
    print(f"T = {args.T:g} K, x_C = {args.x:g}  (G, mu, d2G/dx2 per mole of atoms)")
    print(f"{'':22s}{'ferrite BCC_A2':>18s}{'austenite FCC_A1':>18s}")
    rows = [("G [J/mol]", "G_J_per_mol"), ("G [J/mol Fe]", "G_J_per_mol_Fe"),
            ("mu_Fe [J/mol]", "mu_Fe_J_per_mol"), ("mu_C [J/mol]", "mu_C_J_per_mol"),
            ("d2G/dx2 [J/mol]", "d2G_dx2_J_per_mol")]
    for label, key in rows:
        print(f"{label:22s}{res['BCC_A2'][key]:18.6g}{res['FCC_A1'][key]:18.6g}")
    print(f"G_a - G_g = {res['dG_alpha_minus_gamma_J_per_mol_Fe']:.6g} J/mol Fe;"
          f" K = {res['K_J_per_m3']:.6g} J/m^3 (V_m = {args.molar_volume:g} m^3/mol Fe)")
    print(f"T0 = {res['T0_K']:.6g} K, T0' = {res['T0prime_K']:.6g} K"
          f" (stored energy {args.stored_energy:g} J/mol) at x_C = {args.x:g}")
    return 0


def _cmd_tangent(args: argparse.Namespace) -> int:
    from . import diagram

    db = _db()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        xa, xg = diagram.plot_tangent(db, args.T, out)
    except ValueError as err:
        print(f"error: --T: {err}", file=sys.stderr)
        return 2
    print(f"T = {args.T:g} K: x_alpha = {xa:.6e}, x_gamma = {xg:.6e}; wrote {out}")
    return 0


def _steel_report(steel, stored_energy: float) -> dict:
    """The numbers ``thermo steel`` prints (K, mole fractions, J/mol)."""
    x = steel.x_c
    bs = steel.bainite_start(stored_energy)
    ms, mtype = steel.martensite_start()
    T_dgm = bs if math.isfinite(bs) else 673.15
    dgm, xn = steel.nucleation_driving_force(x, T_dgm)
    Tpe = [873.15, 973.15, 1073.15]
    xa, xg = steel.pe_boundaries(Tpe)
    return {
        "mole_fractions": steel.x, "x_C": x,
        "T0_K": steel.t0_temperature(x), "T0prime_K": steel.t0_temperature(x, stored_energy=stored_energy),
        "stored_energy_J_per_mol": stored_energy,
        "PE_boundaries": [{"T_K": t, "x_alpha": a, "x_gamma": g} for t, a, g in zip(Tpe, xa, xg)],
        "Bs_K": bs, "dG_m_J_per_mol": dgm, "dG_m_at_K": T_dgm, "x_nucleus": xn,
        "Ms_K": ms, "Ms_type": mtype,
    }


def _finite(v):
    """NaN → None, recursively (JSON has no NaN)."""
    if isinstance(v, dict):
        return {k: _finite(u) for k, u in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(u) for u in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _cmd_steel(args: argparse.Namespace) -> int:
    from . import diagram
    from .steel import Steel
    from .tdb import TDBError

    try:
        steel = Steel(args.composition, unit=args.unit, tdb=args.tdb)
    except TDBError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    res = _steel_report(steel, args.stored_energy)
    if args.json:
        print(json.dumps(_finite(res), indent=2))
    else:
        comp = ", ".join(f"{k}={v:.5f}" for k, v in sorted(steel.x.items()))
        print(f"steel (mole fractions): {comp}")
        print(f"x_C = {res['x_C']:.6f}: T0 = {res['T0_K']:.1f} K, T0' = {res['T0prime_K']:.1f} K "
              f"(stored energy {args.stored_energy:g} J/mol)")
        for r in res["PE_boundaries"]:
            print(f"para-equilibrium at {r['T_K']:.2f} K: x_alpha = {r['x_alpha']:.5g}, x_gamma = {r['x_gamma']:.5g}")
        print(f"Bs = {res['Bs_K']:.1f} K (dG_m < G_N and dG(gamma->alpha) < -{args.stored_energy:g} J/mol); "
              f"dG_m({res['dG_m_at_K']:.1f} K) = {res['dG_m_J_per_mol']:.1f} J/mol")
        print(f"Ms = {res['Ms_K']:.1f} K ({res['Ms_type']} martensite, dG(gamma->alpha)(Ms) = -W_crit)")
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        data = diagram.steel_lines(steel, stored_energy=args.stored_energy)
        diagram.plot_steel(data, out, title=args.composition + f" ({args.unit})", x_steel=steel.x_c,
                           marks={"T0": res["T0_K"], "T0'": res["T0prime_K"], "Bs": res["Bs_K"], "Ms": res["Ms_K"]})
        diagram.write_csv(out.with_suffix(".csv"), data)
        print(f"wrote {out} and {out.with_suffix('.csv')}")
    return 0


def _cmd_ms(args: argparse.Namespace) -> int:
    import csv

    from . import ms
    from .steel import Steel
    from .tdb import TDBError

    try:
        rows = ms.read_rows(args.input)
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        print(f"error: --input {args.input}: cannot read ({err})", file=sys.stderr)
        return 2
    if rows and not any(k and k.upper().startswith("X_") for k in rows[0]):
        print(f"error: --input {args.input}: no X_<ELEMENT> mole-fraction columns", file=sys.stderr)
        return 2
    ignore = {e.strip().upper() for e in args.ignore.split(",") if e.strip()}
    try:
        Steel({"C": 0.01}, unit="mole", tdb=args.tdb)  # the database itself must be usable
    except TDBError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    new = ["Ms_K", "Ms_type", "Ms_lath_K", "Ms_plate_K", "Bs_K", "reason"]
    fields = list(rows[0].keys()) if rows else []
    fields += [c for c in new if c not in fields]
    model = ms.load_model()
    n_ok = 0
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        for r in rows:
            res = dict(r)
            res.update({c: "" for c in new})
            try:
                comp, dropped = ms.row_composition(r, ignore)
                steel = Steel(comp, unit="mole", tdb=args.tdb)
                dg = ms.delta_g_curve(steel)
                for t in ms.TYPES:
                    res[f"Ms_{t}_K"] = _fmt(ms.ms_of(steel, model, t, dg)[0])
                m, t = ms.ms_of(steel, model, None, dg)
                res["Ms_K"], res["Ms_type"] = _fmt(m), t if math.isfinite(m) else ""
                res["Bs_K"] = _fmt(steel.bainite_start())
                notes = [f"ignored {'+'.join(dropped)}"] if dropped else []
                if not math.isfinite(m):
                    notes.append("no Ms above 20 K")
                res["reason"] = "; ".join(notes)
                n_ok += math.isfinite(m)
            except (TDBError, ValueError) as err:
                res["reason"] = str(err)
            w.writerow(res)
    print(f"{n_ok} of {len(rows)} rows with Ms; wrote {out}")
    return 0


def _fmt(v: float) -> str:
    return f"{v:.2f}" if math.isfinite(v) else ""


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``thermo`` command (``diagram``, ``point``, ``tangent``, ``steel``, ``ms``) to a parser's
    sub-parsers. Returns the ``thermo`` parser."""
    p = subparsers.add_parser("thermo", help="thermodynamics: Fe–C (Gustafson 1985), steels from a TDB",
                              description="Fe–C thermodynamics (diagram, point properties, tangent) "
                                          "and multicomponent steels from a TDB (steel, ms).")
    sub = p.add_subparsers(dest="thermo_command", metavar="{diagram,point,tangent,steel,ms}")
    sub.required = True

    d = sub.add_parser("diagram", help="draw the Fe–C diagram with T0/T0′ (PNG + CSV)")
    d.add_argument("--out", default="fe-c.png", help="PNG path; the CSV of the lines goes next to it")
    d.add_argument("--points", type=int, default=60, help="points per line (default 60)")
    d.add_argument("--t-min", type=float, default=600.0, help="lowest temperature [K] (default 600)")
    d.add_argument("--stored-energy", type=float, default=BAINITE_STORED_ENERGY,
                   help="stored energy of T0′ [J/mol] (default 400)")
    d.set_defaults(func=_cmd_diagram)

    q = sub.add_parser("point", help="G, mu, d2G/dx2, K and T0 at one (T, x)")
    q.add_argument("--T", type=float, required=True, help="temperature [K]")
    q.add_argument("--x", type=float, required=True, help="C mole fraction")
    q.add_argument("--molar-volume", type=float, default=MOLAR_VOLUME_M3,
                   help="molar volume for K [m^3 per mole of Fe] (default 7.1e-6; thesis 1e-6)")
    q.add_argument("--stored-energy", type=float, default=BAINITE_STORED_ENERGY,
                   help="stored energy of T0′ [J/mol] (default 400)")
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=_cmd_point)

    t = sub.add_parser("tangent", help="draw G of ferrite and austenite and their common tangent")
    t.add_argument("--T", type=float, default=1000.15, help="temperature [K] (default 1000.15, Fig. 2.5)")
    t.add_argument("--out", default="fe-c-tangent.png", help="PNG path")
    t.set_defaults(func=_cmd_tangent)

    s = sub.add_parser("steel", help="T0, T0′, para-equilibrium, Bs and Ms of a multicomponent steel")
    s.add_argument("--composition", required=True,
                   help='e.g. "C=0.79,Si=1.59,Mn=1.94,Cr=1.33,Mo=0.30,V=0.02" (Fe the balance)')
    s.add_argument("--unit", default="wt%", choices=["wt%", "mole"], help="wt%% (default) or mole fractions")
    s.add_argument("--tdb", default=None, help="TDB file (default: the shipped steel subset of MF Steel)")
    s.add_argument("--out", default="steel.png", help="PNG of T0, T0′ and PE boundaries vs carbon ('' for none)")
    s.add_argument("--stored-energy", type=float, default=BAINITE_STORED_ENERGY,
                   help="stored energy of T0′ and of the Bs growth criterion [J/mol] (default 400)")
    s.add_argument("--json", action="store_true", help="print JSON")
    s.set_defaults(func=_cmd_steel)

    m = sub.add_parser("ms", help="Ms (and Bs) of the steels of a CSV file")
    m.add_argument("--input", required=True, help="CSV, one steel per row, X_<EL> mole-fraction columns")
    m.add_argument("--output", required=True, help="CSV written: the rows plus Ms_K, Ms_type, Ms_lath_K, "
                   "Ms_plate_K, Bs_K, reason")
    m.add_argument("--tdb", default=None, help="TDB file (default: the shipped steel subset of MF Steel)")
    m.add_argument("--ignore", default="", help="elements to drop from the compositions, e.g. N,P,S")
    m.set_defaults(func=_cmd_ms)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry: ``main(["thermo", "point", "--T", "993.15", "--x", "0.0111"])``."""
    parser = argparse.ArgumentParser(prog="mesosteel")
    subparsers = parser.add_subparsers(dest="command")
    subparsers.required = True
    register(subparsers)
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
