"""``mesosteel thermo``: the Fe–C diagram, point properties and the common tangent.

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


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``thermo`` command (with ``diagram``, ``point``, ``tangent``) to a parser's
    sub-parsers. Returns the ``thermo`` parser."""
    p = subparsers.add_parser("thermo", help="Fe–C thermodynamics (Gustafson 1985)",
                              description="Fe–C thermodynamics: diagram, point properties, tangent.")
    sub = p.add_subparsers(dest="thermo_command", metavar="{diagram,point,tangent}")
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
