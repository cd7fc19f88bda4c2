"""``cohesive-rheology demo``: the model figures, a short DEM run and the continuum runs."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

__all__ = ["register", "cmd_demo", "ORDER"]

def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``demo`` to the subcommands of ``cohesive-rheology``."""
    p = subparsers.add_parser("demo", help="draw the regime map, model curves, a DEM point and "
                                           "continuum runs into a folder",
                              description="Draw the model regime map and the curves of Figs. 1 "
                                          "and 11 for every complete parameter set, a short DEM "
                                          "run against the closure, and the continuum "
                                          "demonstrations.")
    p.add_argument("outdir", nargs="?", default="cohesive-rheology-demo",
                   help="output folder (default: ./cohesive-rheology-demo/)")
    p.add_argument("--skip-dem", action="store_true", help="leave out the DEM run")
    p.add_argument("--data", default=None,
                   help="folder of DEM sweep CSVs drawn on the regime map (default: data/dem "
                        "when it exists); a folder that does not exist is refused")
    p.add_argument("--skip-continuum", action="store_true", help="leave out the continuum runs")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bars for the DEM runs (default: one tqdm bar per run, "
                        "on stderr)")
    p.set_defaults(func=cmd_demo)


def cmd_demo(args: argparse.Namespace) -> int:
    """Draw the model figures of every complete parameter set (with the DEM points of
    ``args.data``), then run the DEM and the continuum demonstrations into ``args.outdir``."""
    from ..figures import dem_figures, model_figures
    from ..parameters import complete_parameter_sets

    if args.data is None:
        data = Path("data/dem")
    else:
        data = Path(args.data)
        if not data.is_dir():
            raise ValueError(f"--data {args.data}: no such folder (give a folder of sweep "
                             "CSVs, or leave --data out)")
    outdir = Path(args.outdir).resolve()
    outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    written: list[Path] = []
    sets = complete_parameter_sets()
    print(f"cohesive-rheology demo -> {outdir}")
    print("complete parameter sets: " + ", ".join(f"{p.name} (mu={p.mu:g})" for p in sets))
    for ps in sets:
        paths = model_figures(ps, outdir)
        written += paths
        for p in paths:
            print(f"  model figure: {p}")
        for p in dem_figures(ps, data, outdir):
            written.append(p)
            print(f"  model with DEM points ({data}): {p}")
    stages = []
    if not args.skip_dem:
        from ..dem.demo import run_demo as dem_demo

        def dem_stage(out: Path) -> list[Path]:
            return dem_demo(out, progress=not args.no_progress)

        stages.append(("DEM run against the closure", dem_stage))
    if not args.skip_continuum:
        from ..continuum.demo import run_demo as continuum_demo

        stages.append(("continuum solvers", continuum_demo))
    for title, run_demo in stages:
        print(f"{title} ...", flush=True)
        paths = [Path(p) for p in run_demo(outdir)]
        written += paths
        for p in paths:
            print(f"  {title}: {p}")
    print(f"wrote {len(written)} files to {outdir} in {time.perf_counter() - t0:.1f} s")
    return 0


#: Place in the help listing of ``cohesive-rheology``.
ORDER = 10
