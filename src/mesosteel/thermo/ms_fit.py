"""Fitting the Ms model (:mod:`mesosteel.thermo.ms`) on measured martensite-start data:
``python -m mesosteel.thermo.ms_fit TRAIN.csv OUT.toml`` reads the training file, computes
ΔG^{γ→α}(T) of every lath and plate steel, fits W_crit and writes the model file.
Kept apart from :mod:`~mesosteel.thermo.ms` (which :class:`~mesosteel.thermo.steel.Steel`
uses) because it builds :class:`Steel` objects itself.
"""
from __future__ import annotations

from pathlib import Path

from .ms import ELEMENTS, IGNORED, MAX_IGNORED, TYPES, delta_g_curve, fit, read_rows, row_composition
from .steel import Steel


def training_table(path: str | Path, tdb=None) -> tuple[list[dict], list[tuple[int, str]]]:
    """Lath and plate rows of a measured-Ms file with ΔG(T) of each steel; and the rows left
    out, with the reason (another type, too much of an element the database lacks)."""
    table, left = [], []
    for i, r in enumerate(read_rows(path)):
        if r.get("type") not in TYPES:
            left.append((i, f"type {r.get('type')!r}"))
            continue
        comp, dropped = row_composition(r, IGNORED)
        ign = sum(float(r["X_" + e]) for e in dropped)
        if ign > MAX_IGNORED:
            left.append((i, f"{'+'.join(dropped)} = {ign:.4f} > {MAX_IGNORED} (not in the database)"))
            continue
        steel = Steel(comp, unit="mole", tdb=tdb)
        table.append({"row": i, "type": r["type"], "x": steel.x, "Ms": float(r["Ms_measured_K"]),
                      "dg": delta_g_curve(steel), "reference": r.get("reference", "")})
    return table, left


def main(argv=None) -> int:
    """``python -m mesosteel.thermo.ms_fit TRAIN.csv OUT.toml``: fit W_crit, write the model."""
    import argparse

    import tomli_w

    ap = argparse.ArgumentParser(prog="python -m mesosteel.thermo.ms_fit", description=main.__doc__)
    ap.add_argument("train", help="measured Ms (CSV: type, Ms_measured_K, X_<EL> mole fractions)")
    ap.add_argument("out", help="TOML file of the fitted model")
    args = ap.parse_args(argv)
    table, left = training_table(args.train)
    model = fit(table, ELEMENTS)
    model["source"] = {
        "training_file": Path(args.train).name,
        "training_rows": {t: model[t]["rows"] for t in TYPES},
        "rows_left_out": len(left),
        "ignored_elements": list(IGNORED), "max_ignored_mole_fraction": MAX_IGNORED,
        "database": "steel subset of MF Steel shipped with mesosteel (data/mf-steel-steel.tdb)",
        "method": "IRLS, least absolute error in Ms to first order (mesosteel.thermo.ms.fit)",
    }
    Path(args.out).write_text("# W_crit = W0 + sum_i k_i sqrt(x_i) [J/mol], per martensite type\n"
                              "# written by python -m mesosteel.thermo.ms_fit; do not edit by hand\n"
                              + tomli_w.dumps(model))
    print(f"fitted on {sum(model[t]['rows'] for t in TYPES)} rows ({len(left)} left out); wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
