"""The ``cohesive-rheology`` command.

Subcommands
-----------
demo        draw the regime map and model curves (Figs. 1, 11), a short DEM run against the
            closure and the continuum demonstrations into a folder
params      list the parameter sets and their provenance
eval        evaluate the closures at one state point
plus the subcommands that the DEM, sweep/calibration and continuum modules register.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

from . import __version__

# modules that may register subcommands through ``add_cli(subparsers)``
_CLI_PLUGINS = (
    "cohesive_rheology.dem.cli",
    "cohesive_rheology.calibration_cli",
    "cohesive_rheology.continuum.cli",
)


def _complete_sets():
    from .parameters import PARAMETER_SETS

    return [ps for by_mu in PARAMETER_SETS.values() for ps in by_mu.values() if ps.complete]


def _cmd_demo(args: argparse.Namespace) -> int:
    from .figures import dem_figures, model_figures

    outdir = Path(args.outdir).resolve()
    outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    written: list[Path] = []
    sets = _complete_sets()
    print(f"cohesive-rheology demo -> {outdir}")
    print("complete parameter sets: " + ", ".join(f"{p.name} (mu={p.mu:g})" for p in sets))
    for ps in sets:
        paths = model_figures(ps, outdir)
        written += paths
        for p in paths:
            print(f"  model figure: {p}")
        for p in dem_figures(ps, Path(args.data), outdir):
            written.append(p)
            print(f"  model with DEM points ({args.data}): {p}")
    stages = []
    if not args.skip_dem:
        stages.append(("DEM run against the closure", "cohesive_rheology.dem.demo"))
    if not args.skip_continuum:
        stages.append(("continuum solvers", "cohesive_rheology.continuum.demo"))
    for title, modname in stages:
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name == modname:
                print(f"  ({title}: not available in this version)")
                continue
            raise
        print(f"{title} ...", flush=True)
        paths = [Path(p) for p in mod.run_demo(outdir)]
        written += paths
        for p in paths:
            print(f"  {title}: {p}")
    print(f"wrote {len(written)} files to {outdir} in {time.perf_counter() - t0:.1f} s")
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    from .parameters import PARAMETER_SETS, parameter_set, parameter_table_markdown

    if args.markdown:
        print(parameter_table_markdown())
        return 0
    if args.set:
        ps = parameter_set(args.set, args.mu)
        print(f"{ps.name}, mu = {ps.mu:g}: " + ("complete" if ps.complete else
                                               "missing " + ", ".join(ps.missing_names)))
        for name, value in ps.to_dict().items():
            if value is None and name not in ps.missing:
                continue
            unc = ps.uncertainties.get(name)
            val = "MISSING" if value is None else f"{value:g}" + (f" +- {unc:g}" if unc else "")
            print(f"  {name:12s} {val:18s} {ps.sources.get(name, '')}")
        return 0
    for name, by_mu in PARAMETER_SETS.items():
        for mu, ps in by_mu.items():
            status = "complete" if ps.complete else "missing " + ", ".join(ps.missing_names)
            print(f"{name:15s} mu = {mu:<4g} {status}")
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    from . import closures
    from .parameters import parameter_set

    ps = parameter_set(args.set, args.mu)
    p = closures.pressure(args.phi, args.gamma_hat, args.bond, ps)
    eta = closures.stress_ratio(args.phi, args.gamma_hat, args.bond, ps)
    reg = closures.regime(args.phi, args.gamma_hat, args.bond, ps)
    inert = closures.inertial_number(args.phi, args.gamma_hat, args.bond, ps)
    scale = "p d/k" if ps.contact == "hookean" else "p/k"
    print(f"{ps.name} mu={ps.mu:g}: phi={args.phi:g} gamma_hat={args.gamma_hat:g} "
          f"Bo*={args.bond:g}")
    print(f"  pressure ({scale}) = {p:.6g}\n  stress ratio eta = {eta:.6g}\n"
          f"  shear stress = {eta * p:.6g}\n  inertial number I = {inert:.6g}\n"
          f"  regime = {reg.value}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``cohesive-rheology`` (with the plugins' subcommands)."""
    parser = argparse.ArgumentParser(
        prog="cohesive-rheology",
        description="Closures, reference DEM, calibration and continuum solvers for dense "
                    "cohesive granular flow (Gu, Chialvo & Sundaresan, PRE 90, 032206, 2014).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Run 'cohesive-rheology COMMAND --help' for the options of a command.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("demo", help="draw the regime map, model curves, a DEM point and "
                                    "continuum runs into a folder",
                       description="Draw the model regime map and the curves of Figs. 1 and 11 "
                                   "for every complete parameter set, a short DEM run against the "
                                   "closure, and the continuum demonstrations.")
    p.add_argument("outdir", nargs="?", default="cohesive-rheology-demo",
                   help="output folder (default: ./cohesive-rheology-demo/)")
    p.add_argument("--skip-dem", action="store_true", help="leave out the DEM run")
    p.add_argument("--data", default="data/dem",
                   help="folder of DEM sweep CSVs drawn on the regime map (default: data/dem)")
    p.add_argument("--skip-continuum", action="store_true", help="leave out the continuum runs")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("params", help="list parameter sets and their provenance")
    p.add_argument("--set", help="one set: hookean-vdw, hertz-vdw or hookean-rognon")
    p.add_argument("--mu", type=float, default=0.1, help="friction coefficient (default 0.1)")
    p.add_argument("--markdown", action="store_true",
                   help="print the documentation table (docs/parameters.md)")
    p.set_defaults(func=_cmd_params)

    p = sub.add_parser("eval", help="evaluate the closures at one state point")
    p.add_argument("phi", type=float, help="volume fraction")
    p.add_argument("gamma_hat", type=float, help="scaled shear rate")
    p.add_argument("bond", type=float, nargs="?", default=0.0, help="Bo* (default 0)")
    p.add_argument("--set", default="hertz-vdw", help="parameter set (default hertz-vdw)")
    p.add_argument("--mu", type=float, default=0.1, help="friction coefficient (default 0.1)")
    p.set_defaults(func=_cmd_eval)

    for modname in _CLI_PLUGINS:
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name == modname:
                continue
            raise
        mod.add_cli(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``cohesive-rheology`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except (ValueError, LookupError) as exc:
        print(f"cohesive-rheology {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
