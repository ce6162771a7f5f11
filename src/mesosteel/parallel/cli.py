"""``mesosteel sweep``: the command line of :mod:`mesosteel.parallel.sweep`."""
from __future__ import annotations


def _cmd_sweep(args) -> int:
    import logging

    from .sweep import parse_params, sweep

    # dask's own INFO/WARNING lines (worker start-up, slow shutdown of busy workers) are
    # not the user's business here; errors still show
    logging.getLogger("distributed").setLevel(logging.ERROR)

    from pathlib import Path

    params = parse_params(args.param)
    out = Path(args.out) if args.out else Path("outputs") / f"sweep_{Path(args.case).stem}"
    rows = sweep(args.case, params, out, overrides=args.set, scheduler=args.scheduler, workers=args.workers, retries=args.retries,
                 plot_keys=args.plot or None)
    done = sum(r["status"] == "completed" for r in rows)
    print(f"sweep: {done}/{len(rows)} runs completed; tables {out}/sweep.csv and sweep.md, plot {out}/sweep.png")
    for r in rows:
        if r["status"] != "completed":
            print(f"  {r['run']}: {r['status']} {r['error']}")
    return 0 if done == len(rows) else 1


def register(sub) -> None:
    p = sub.add_parser("sweep", help="run every combination of case parameters on dask.distributed",
                       description="Run every combination of the --param values as independent runs "
                                   "(a dask LocalCluster, or --scheduler ADDRESS) and collect their "
                                   "summary.json into sweep.csv / sweep.md / sweep.png. Started again "
                                   "with the same --out, finished runs are not repeated.")
    p.add_argument("case", help="case file (TOML) or shipped case name")
    p.add_argument("--param", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a case key and its values, e.g. cahn_hilliard.kappa=1,2 (repeat for more keys)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="fixed override for every run")
    p.add_argument("--out", help="sweep directory (default outputs/sweep_<case>)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler, e.g. tcp://head:8786")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: the number of cores)")
    p.add_argument("--retries", type=int, default=2, help="tries again for a run whose task raised (default 2)")
    p.add_argument("--plot", action="append", default=[], metavar="KEY", help="summary key to plot (repeatable)")
    p.set_defaults(func=_cmd_sweep)
