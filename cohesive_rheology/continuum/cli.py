"""``cohesive-rheology chute`` subcommand; the lead's cli.py calls :func:`add_cli`."""

from __future__ import annotations

import argparse


def add_cli(subparsers) -> None:
    """Register ``chute`` on an argparse subparsers object (sets ``func``)."""
    p = subparsers.add_parser("chute", help="steady chute profile (FiPy continuum solver)")
    p.add_argument("--set", default="hertz-vdw")
    p.add_argument("--mu", type=float, default=0.1)
    p.add_argument("--theta", type=float, required=True, help="inclination [deg]")
    p.add_argument("--depth", type=float, required=True, help="layer depth [m]")
    p.add_argument("--diameter", type=float, required=True, help="[m]")
    p.add_argument("--density", type=float, required=True, help="[kg/m^3]")
    p.add_argument("--stiffness", type=float, required=True, help="[Pa] Hertz, [N/m] Hookean")
    p.add_argument("--bond", type=float, default=0.0)
    p.add_argument("--cells", type=int, default=200)
    p.add_argument("--csv", default=None, help="write the profile here")
    p.set_defaults(func=_chute)


def _chute(args: argparse.Namespace) -> int:
    from ..parameters import parameter_set
    from .chute import solve_chute
    from ._common import NoSteadyStateError

    ps = parameter_set(args.set, mu=args.mu)
    try:
        r = solve_chute(ps, theta_deg=args.theta, depth=args.depth, diameter=args.diameter,
                        density=args.density, stiffness=args.stiffness, bond=args.bond,
                        n_cells=args.cells)
    except NoSteadyStateError as e:
        print(f"no steady state ({e.reason}): {e}")
        return 3
    print(f"surface velocity {r.surface_velocity:.6g} m/s, plug depth {r.plug_depth():.4g} m, "
          f"{r.info['n_cells']} cells, {r.info['wall_time_s']:.2f} s")
    if args.csv:
        r.to_frame().to_csv(args.csv, index=False)
    return 0
