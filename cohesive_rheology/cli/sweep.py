"""``cohesive-rheology sweep``: run or resume a DEM sweep from a TOML file.

Examples
--------
::

    cohesive-rheology sweep data/dem/inertial-mu0.1.toml --workers 2
    cohesive-rheology sweep my.toml --scheduler tcp://10.0.0.5:8786
    cohesive-rheology sweep my.toml --dry-run          # closure values instead of DEM, seconds
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

__all__ = ["register", "cmd_sweep", "ORDER"]

def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``sweep`` to the subcommands of ``cohesive-rheology``."""
    p = subparsers.add_parser("sweep",
                              help="run or resume a DEM sweep from a TOML file into "
                                   "data/dem/*.csv",
                              description="Run the scenes of a sweep (TOML) that its CSV does "
                                          "not hold yet, in parallel; a killed sweep resumes "
                                          "where it stopped.  Exit status 0 when every "
                                          "scene is ok, 1 when any scene failed, 2 for bad "
                                          "input or an output another sweep is writing.")
    p.add_argument("file", type=Path, help="sweep TOML file")
    p.add_argument("--output", type=Path, default=None, help="CSV (overrides the file)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores; 0: serial)")
    p.add_argument("--scheduler", default=None,
                   help="dask.distributed scheduler address, e.g. tcp://host:8786")
    p.add_argument("--engine", choices=("builtin", "lammps"), default=None,
                   help="override the engine of every scene")
    p.add_argument("--retry-failed", action="store_true",
                   help="rerun scenes recorded as failed (an unreadable checkpoint has been "
                        "moved aside: the scene starts afresh)")
    p.add_argument("--checkpoint-every", type=float, default=None,
                   help="seconds between checkpoints of a scene (builtin engine)")
    p.add_argument("--dry-run", action="store_true",
                   help="closure values instead of DEM (checks the sweep file in seconds)")
    p.add_argument("--list", action="store_true", help="list the scenes and whether they are done")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run (or resume) a sweep from a TOML file; 1 when any scene is not ok (listed on
    stderr)."""
    from .. import sweep as sw

    s = sw.load_sweep(args.file, output=args.output)
    if args.engine:
        s.points = [dataclasses.replace(p, engine=args.engine) for p in s.points]
    runner = None
    kw = {}
    if args.dry_run:
        runner = sw.model_runner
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
        print(f"  failed {k}: {why}", file=sys.stderr)
    return 1 if rep.failed else 0


#: Place in the help listing of ``cohesive-rheology``.
ORDER = 30
