"""``cohesive-rheology calibrate``: fit the model constants to DEM sweep CSVs (Appendix B).

Examples
--------
::

    cohesive-rheology calibrate data/dem/*.csv --set hookean-vdw --mu 0.1 \\
        --out data/fits/hookean-vdw-mu0.1.json --rows data/fits/hookean-vdw-mu0.1-rows.csv
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..calibration import STEPS

__all__ = ["register", "cmd_calibrate", "ORDER"]

def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``calibrate`` to the subcommands of ``cohesive-rheology``."""
    c = subparsers.add_parser(
        "calibrate", help="fit the model constants to DEM sweep CSVs (Appendix B)",
        description="Fit the pressure and stress-ratio constants step by step (Appendix B) "
                    "with lmfit; print values, errors and the comparison with the base set.")
    c.add_argument("csv", type=Path, nargs="+", help="sweep CSV files (data/dem/*.csv)")
    c.add_argument("--set", default="hookean-vdw", help="base parameter set (default hookean-vdw)")
    c.add_argument("--mu", type=float, default=0.1, help="friction coefficient (default 0.1)")
    c.add_argument("--steps", nargs="+", choices=STEPS, default=None,
                   help="steps to run (default all)")
    c.add_argument("--skip-missing", action="store_true",
                   help="skip steps the data cannot constrain instead of failing")
    c.add_argument("--min-share", type=float, default=0.8,
                   help="regime share a point needs to enter a regime fit (default 0.8)")
    c.add_argument("--passes", type=int, default=2, help="passes of the procedure (default 2)")
    c.add_argument("--pure-terms", action="store_true",
                   help="fit the pure regime terms literally as Appendix B (default: through "
                        "the blend)")
    c.add_argument("--n-particles", type=int, default=None,
                   help="use only runs with this many particles (phi_c depends on N)")
    c.add_argument("--no-pool-seeds", action="store_true",
                   help="fit runs that differ only in the seed one by one (default: pool them, "
                        "error from their scatter)")
    c.add_argument("--seed-error", default="measured", metavar="measured|off|CSV",
                   help="seed-to-seed relative error added in quadrature to single runs: the "
                        "measured table (default, cohesive_rheology/data/seed_scatter.csv), "
                        "'off', or a CSV of the same format")
    c.add_argument("--no-seed-scale-with-n", action="store_true",
                   help="add the table's seed-to-seed part as measured (N = 500) to runs of "
                        "every N (default: scaled to each run's N as 1/N in variance)")
    c.add_argument("--min-scatter-replicas", type=int, default=8,
                   help="fewer pooled replicas than this: error = max(scatter error, model "
                        "error) (default 8)")
    c.add_argument("--dataset", default=None, help="dataset name recorded in the provenance")
    c.add_argument("--out", type=Path, default=None, help="write the fit as JSON")
    c.add_argument("--rows", type=Path, default=None,
                   help="write rows for cohesive_rheology/data/parameter_sets.csv")
    c.add_argument("--table", action="store_true", help="print the comparison with the base set")
    c.set_defaults(func=cmd_calibrate)


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Fit the model constants to sweep CSVs (Appendix B) and write the fit."""
    from .. import calibration as cal
    from ..parameters import parameter_set

    df = cal.load_dataset(args.csv)
    base = parameter_set(args.set, args.mu)
    dataset = ", ".join(str(p) for p in args.csv) if args.dataset is None else args.dataset
    try:
        fit = cal.calibrate(df, base, dataset=dataset, steps=args.steps or cal.STEPS,
                            on_missing="skip" if args.skip_missing else "raise",
                            min_share=args.min_share, n_passes=args.passes,
                            blend=not args.pure_terms, n_particles=args.n_particles,
                            pool_seeds=not args.no_pool_seeds,
                            seed_error=(None if args.seed_error == "off" else args.seed_error),
                            min_scatter_replicas=args.min_scatter_replicas,
                            seed_scale_with_n=not args.no_seed_scale_with_n)
    except cal.CalibrationError as exc:
        print(f"calibration failed: {exc}", file=sys.stderr)
        print("(use --skip-missing to fit what the data allow and keep the base values for "
              "the rest)", file=sys.stderr)
        return 2
    print(fit.summary())
    if args.out:
        print(f"fit written to {fit.save(args.out)}")
    if args.rows:
        p = cal.write_parameter_rows(cal.parameter_rows(fit, base), args.rows)
        print(f"parameter_sets.csv rows written to {p}")
    if args.table:
        print()
        print(cal.comparison_table_markdown(fit, base))
    return 0


#: Place in the help listing of ``cohesive-rheology``.
ORDER = 40
