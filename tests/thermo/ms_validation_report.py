"""Ms of the shipped W_crit model against the measured Ms it was fitted on (docs/validation.md).

    PYTHONPATH=src python tests/thermo/ms_validation_report.py MS_TRAIN.csv [--png docs/img/ms-parity.png]

Prints the mean absolute error per martensite type (lath, plate) of
* the shipped model with the row's type (what the fit minimised),
* the shipped model without the type (Ms = the higher of lath and plate),
* a 5-fold cross-validation of the fit (each fifth predicted by constants fitted on the rest),
* Andrews' (1965) linear formula on the same rows (wt%), for comparison,
and draws the parity plot. Not run by the tests (one to two minutes).
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from mesosteel.thermo import ms, ms_fit
from mesosteel.thermo.tdb import summary
from mesosteel.thermo.steel import default_tdb


def andrews_linear(x: dict, masses: dict) -> float:
    """Andrews (1965): Ms/°C = 539 − 423 C − 30.4 Mn − 17.7 Ni − 12.1 Cr − 7.5 Mo (wt%)."""
    tot = sum(v * masses[e] for e, v in x.items())
    w = {e: 100.0 * v * masses[e] / tot for e, v in x.items()}
    g = lambda e: w.get(e, 0.0)
    return 273.15 + 539 - 423 * g("C") - 30.4 * g("MN") - 17.7 * g("NI") - 12.1 * g("CR") - 7.5 * g("MO")


def predict(model, r, mtype):
    return ms.highest_crossing(ms.T_GRID, r["dg"] + ms.w_crit(model, r["x"], mtype))


def mae(pairs):
    e = np.array([abs(p - m) for p, m in pairs])
    return float(np.nanmean(e)), int(np.isnan(e).sum())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("train")
    ap.add_argument("--png", default=None)
    args = ap.parse_args()
    table, left = ms_fit.training_table(args.train)
    model = ms.load_model()
    masses = summary(default_tdb())["masses"]
    rng = np.random.default_rng(0)
    folds = np.array_split(rng.permutation(len(table)), 5)
    cv = {}
    for f in folds:
        held = set(f.tolist())
        m = ms.fit([r for i, r in enumerate(table) if i not in held], ms.ELEMENTS)
        for i in held:
            cv[i] = predict(m, table[i], table[i]["type"])
    print(f"rows: {len(table)} used, {len(left)} left out "
          f"({sum(1 for _, why in left if why.startswith('type'))} epsilon)")
    res = {}
    for t in ms.TYPES:
        idx = [i for i, r in enumerate(table) if r["type"] == t]
        typed = [(predict(model, table[i], t), table[i]["Ms"]) for i in idx]
        free = [(ms.ms_of(_Row(table[i]), model, None, table[i]["dg"])[0], table[i]["Ms"]) for i in idx]
        res[t] = {"typed": typed}
        print(f"{t:5s} n={len(idx):3d}  MAE: model (type known) {mae(typed)[0]:.1f} K, "
              f"model (type unknown) {mae(free)[0]:.1f} K, 5-fold CV {mae([(cv[i], table[i]['Ms']) for i in idx])[0]:.1f} K, "
              f"Andrews 1965 linear {mae([(andrews_linear(table[i]['x'], masses), table[i]['Ms']) for i in idx])[0]:.1f} K"
              f"  (no Ms found: {mae(typed)[1]})")
    if args.png:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5.2, 5.0))
        for t, c in (("lath", "tab:blue"), ("plate", "tab:red")):
            p, m = np.array(res[t]["typed"]).T
            ax.plot(m, p, "o", ms=3, alpha=0.6, color=c, label=f"{t} (n={p.size}, MAE {mae(res[t]['typed'])[0]:.1f} K)")
        lim = [150, 850]
        ax.plot(lim, lim, "k-", lw=0.8)
        for d in (-50, 50):
            ax.plot(lim, [lim[0] + d, lim[1] + d], "k:", lw=0.6)
        ax.set_xlim(lim)
        ax.set_ylim(lim)
        ax.set_xlabel("measured Ms [K]")
        ax.set_ylabel("predicted Ms [K]: ΔG(γ→α)(Ms) = −W_crit")
        ax.legend(fontsize=8, loc="upper left")
        ax.set_title("Ms on the training rows (dotted: ±50 K)", fontsize=9)
        fig.tight_layout()
        fig.savefig(args.png, dpi=110)
        print(f"wrote {args.png}")


class _Row:
    """A table row seen as a steel (composition only) by :func:`ms.ms_of`."""

    def __init__(self, r):
        self.x = r["x"]
        self.x_c = r["x"]["C"]


if __name__ == "__main__":
    main()
