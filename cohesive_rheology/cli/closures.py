"""``cohesive-rheology params`` and ``eval``: the parameter sets and the closures at a point."""

from __future__ import annotations

import argparse

__all__ = ["register", "cmd_params", "cmd_eval", "ORDER"]

def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``params`` and ``eval`` to the subcommands of ``cohesive-rheology``."""
    p = subparsers.add_parser("params", help="list parameter sets and their provenance",
                              description="List the parameter sets and whether each is "
                                          "complete, or one set (--set, --mu) with the source "
                                          "and uncertainty of every value.")
    p.add_argument("--set", help="one set: hookean-vdw, hertz-vdw or hookean-rognon")
    p.add_argument("--mu", type=float, default=None,
                   help="friction coefficient of the --set (default 0.1; needs --set)")
    p.add_argument("--markdown", action="store_true",
                   help="print the documentation table (docs/parameters.md)")
    p.set_defaults(func=cmd_params)

    p = subparsers.add_parser("eval", help="evaluate the closures at one state point",
                              description="Print the pressure (p d/k Hookean, p/k Hertz), "
                                          "stress ratio, shear stress, inertial number and "
                                          "regime of the closures at one state point.")
    p.add_argument("phi", type=float, help="volume fraction")
    p.add_argument("gamma_hat", type=float,
                   help="scaled shear rate gamma_hat = gamma_dot d / sqrt(k / (rho_s d)) "
                        "(Hookean) or gamma_dot d / sqrt(k / rho_s) (Hertz), dimensionless")
    p.add_argument("bond", type=float, nargs="?", default=0.0,
                   help="scaled Bond number Bo* (cohesion / stiffness, dimensionless; "
                        "default 0)")
    p.add_argument("--set", default="hertz-vdw",
                   help="parameter set: hookean-vdw, hertz-vdw or hookean-rognon "
                        "(default hertz-vdw)")
    p.add_argument("--mu", type=float, default=0.1, help="friction coefficient (default 0.1)")
    p.set_defaults(func=cmd_eval)


def cmd_params(args: argparse.Namespace) -> int:
    """List the parameter sets, one set with the source of each value, or the docs table."""
    from ..parameters import PARAMETER_SETS, parameter_set, parameter_table_markdown

    if args.mu is not None and not args.set:
        raise ValueError("--mu selects the friction of one set: give --set too (without "
                         "--set every set is listed at every mu)")
    if args.markdown and (args.set or args.mu is not None):
        raise ValueError("--markdown prints the whole table: leave out --set and --mu")
    if args.markdown:
        print(parameter_table_markdown())
        return 0
    if args.set:
        ps = parameter_set(args.set, 0.1 if args.mu is None else args.mu)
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


def cmd_eval(args: argparse.Namespace) -> int:
    """Print pressure, stress ratio, shear stress, inertial number and regime at one state."""
    from .. import closures
    from ..parameters import parameter_set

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


#: Place in the help listing of ``cohesive-rheology``.
ORDER = 20
