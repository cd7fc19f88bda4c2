"""``cohesive-rheology sweep`` and ``cohesive-rheology calibrate``.

:func:`add_cli` registers both subcommands on the ``argparse`` subparsers of
:mod:`cohesive_rheology.cli`.

Examples
--------
::

    cohesive-rheology sweep validation/sweeps/inertial-mu0.1.toml --workers 2
    cohesive-rheology sweep my.toml --scheduler tcp://10.0.0.5:8786
    cohesive-rheology sweep my.toml --dry-run          # closure values instead of DEM, seconds
    cohesive-rheology calibrate data/dem/*.csv --set hookean-vdw --mu 0.1 \\
        --out data/fits/hookean-vdw-mu0.1.json --rows data/fits/hookean-vdw-mu0.1-rows.csv
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_cli", "cmd_sweep", "cmd_calibrate"]


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run (or resume) a sweep from a TOML file."""
    from . import sweep as sw

    s = sw.load_sweep(args.file, output=args.output)
    if args.engine:
        import dataclasses

        s.points = [dataclasses.replace(p, engine=args.engine) for p in s.points]
    runner = None
    kw = {}
    if args.dry_run:
        from ._sweep_fake import model_runner

        runner = model_runner
        if args.output is None:
            s.output = s.output.with_name(s.output.stem + "-dryrun.csv")
            s.checkpoint_dir = s.output.with_suffix(".checkpoints")
    if args.checkpoint_every is not None and not args.dry_run:
        kw["checkpoint_every"] = args.checkpoint_every
    print(f"sweep {s.name}: {len(s.points)} scenes -> {s.output}"
          + (" (dry run: closure values, no DEM)" if args.dry_run else ""))
    if args.list:
        done = sw.read_results(s.output)
        keys = set(done["key"].astype(str)) if len(done) else set()
        for p in s.points:
            print(f"  {'done ' if p.key in keys else 'to do'} {p.key} {p.label()} "
                  f"strain={p.strain:g} target_rel_err={p.target_rel_err}")
        return 0
    rep = sw.run_sweep(s, workers=args.workers, scheduler=args.scheduler, runner=runner,
                       runner_kw=kw, retry_failed=args.retry_failed,
                       progress=not args.no_progress)
    print(rep)
    for k, why in rep.failures.items():
        print(f"  failed {k}: {why}")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Fit the model constants to sweep CSVs (Appendix B) and write the fit."""
    from . import calibration as cal
    from .parameters import parameter_set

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


def add_cli(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``sweep`` and ``calibrate`` subcommands."""
    p = subparsers.add_parser(
        "sweep", help="run or resume a DEM sweep from a TOML file into data/dem/*.csv",
        description="Run the scenes of a sweep (TOML) that its CSV does not hold yet, in "
                    "parallel; a killed sweep resumes where it stopped.")
    p.add_argument("file", type=Path, help="sweep TOML file")
    p.add_argument("--output", type=Path, default=None, help="CSV (overrides the file)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores; 0: serial)")
    p.add_argument("--scheduler", default=None,
                   help="dask.distributed scheduler address, e.g. tcp://host:8786")
    p.add_argument("--engine", choices=("builtin", "lammps"), default=None,
                   help="override the engine of every scene")
    p.add_argument("--retry-failed", action="store_true", help="rerun scenes recorded as failed")
    p.add_argument("--checkpoint-every", type=float, default=None,
                   help="seconds between checkpoints of a scene (builtin engine)")
    p.add_argument("--dry-run", action="store_true",
                   help="closure values instead of DEM (checks the sweep file in seconds)")
    p.add_argument("--list", action="store_true", help="list the scenes and whether they are done")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    from .calibration import STEPS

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
