"""``cohesive-rheology plane-shear`` and ``chute``: the FiPy continuum solvers in SI units."""

from __future__ import annotations

import argparse
import dataclasses
import sys

__all__ = ["register", "cmd_chute", "cmd_plane_shear", "ORDER"]

def _add_set(p: argparse.ArgumentParser) -> None:
    """--set and --mu: the parameter set of the closures."""
    p.add_argument("--set", default="hertz-vdw",
                   help="parameter set: hookean-vdw, hertz-vdw or hookean-rognon "
                        "(default hertz-vdw)")
    p.add_argument("--mu", type=float, default=0.1,
                   help="friction coefficient mu of the set (default 0.1)")


def _add_material(p: argparse.ArgumentParser) -> None:
    """The particles in SI units and the cohesion."""
    p.add_argument("--diameter", type=float, required=True, help="particle diameter d [m]")
    p.add_argument("--density", type=float, required=True,
                   help="particle material density rho_s [kg/m^3]")
    p.add_argument("--stiffness", type=float, required=True,
                   help="contact stiffness k: [Pa] for a Hertz set, [N/m] for a Hookean set")
    p.add_argument("--bond", type=float, default=0.0,
                   help="scaled Bond number Bo* (dimensionless, default 0: no cohesion)")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``plane-shear`` and ``chute`` to the subcommands of ``cohesive-rheology``."""
    _add_plane_shear(subparsers)
    p = subparsers.add_parser(
        "chute", help="steady chute profile (FiPy continuum solver)",
        description="Solve the steady, fully developed flow of a cohesive granular layer down "
                    "an inclined plane (closures of the chosen set, SI units) and print the "
                    "surface velocity and plug depth.  Exit status 3 when no steady state "
                    "exists (the verdict on stderr), 2 for bad input.")
    _add_set(p)
    p.add_argument("--theta", type=float, required=True, help="inclination [deg]")
    p.add_argument("--depth", type=float, required=True, help="layer depth [m]")
    _add_material(p)
    p.add_argument("--cells", type=int, default=200,
                   help="finite-volume cells across the depth (default 200)")
    p.add_argument("--csv", default=None,
                   help="write the profile (z [m], velocity [m/s], phi, pressure [Pa], shear "
                        "rate [1/s]) to this CSV file")
    p.set_defaults(func=cmd_chute)


def _check_destination(path: str | None) -> None:
    """Refuse an output path whose folder is missing or not writable, before any work."""
    import os
    from pathlib import Path

    if path is None:
        return
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise ValueError(f"--csv {path}: is a folder; give a file name")
    if not folder.is_dir():
        raise ValueError(f"--csv {path}: the folder {folder} does not exist (create it first)")
    if not os.access(folder, os.W_OK):
        raise ValueError(f"--csv {path}: the folder {folder} is not writable")


def cmd_chute(args: argparse.Namespace) -> int:
    """Solve the steady chute profile; exit status 3 when no steady state exists."""
    from ..continuum import NoSteadyStateError, solve_chute
    from ..parameters import parameter_set

    _check_destination(args.csv)
    ps = parameter_set(args.set, mu=args.mu)
    try:
        r = solve_chute(ps, theta_deg=args.theta, depth=args.depth, diameter=args.diameter,
                        density=args.density, stiffness=args.stiffness, bond=args.bond,
                        n_cells=args.cells)
    except NoSteadyStateError as e:
        print(f"no steady state ({e.reason}): {e}", file=sys.stderr)
        return 3
    print(f"surface velocity {r.surface_velocity:.6g} m/s, plug depth {r.plug_depth():.4g} m, "
          f"{r.info['n_cells']} cells, {r.info['wall_time_s']:.2f} s")
    if args.csv:
        r.to_frame().to_csv(args.csv, index=False)
    return 0


def _add_plane_shear(subparsers) -> None:
    p = subparsers.add_parser(
        "plane-shear",
        help="plane shear between walls from a perturbed homogeneous state to steady state "
             "(FiPy, shear banding)",
        description="Integrate plane Couette shear of a cohesive granular layer between two "
                    "walls (closures of the chosen set with a gradient term, SI units) from "
                    "a perturbed homogeneous state to steady state, and report the selected "
                    "stress and the shear bands.  Exit status 4 when the solve does not "
                    "converge (the verdict on stderr), 2 for bad input.")
    _add_set(p)
    p.add_argument("--alpha4", type=float, default=None,
                   help="override alpha_4 (e.g. 0.1, the Table I value, for the banding demo)")
    p.add_argument("--gap", type=float, required=True, help="layer thickness H [m]")
    p.add_argument("--wall-speed", type=float, required=True, help="upper wall speed U [m/s]")
    _add_material(p)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--normal-stress", type=float, help="imposed normal load [Pa]")
    g.add_argument("--phi-mean", type=float,
                   help="fixed mean volume fraction (dimensionless; instead of --normal-stress)")
    p.add_argument("--xi", type=float, default=2.0,
                   help="gradient length xi/d (0: purely local model); default 2")
    p.add_argument("--cells", type=int, default=100,
                   help="finite-volume cells across the gap (default 100)")
    p.add_argument("--regularization", type=float, default=1e-3,
                   help="regularisation rate gamma_r/(U/H), dimensionless (default 1e-3); 0 "
                        "switches the regularisation off")
    p.add_argument("--csv", default=None,
                   help="write the steady profile (z [m], velocity [m/s], phi, pressure and "
                        "stress [Pa], shear rate [1/s]) to this CSV file")
    p.add_argument("--progress", action="store_true",
                   help="show a tqdm bar of the time stepping on stderr")
    p.set_defaults(func=cmd_plane_shear)


def cmd_plane_shear(args: argparse.Namespace) -> int:
    """Run plane shear to steady state and report the bands; exit status 4 when the solve
    does not converge."""
    from ..continuum import ConvergenceError, solve_plane_shear
    from ..parameters import parameter_set

    _check_destination(args.csv)
    ps = parameter_set(args.set, mu=args.mu)
    if args.alpha4 is not None:
        ps = dataclasses.replace(ps, alpha_4=args.alpha4,
                                 name=f"{ps.name} (alpha_4={args.alpha4:g}, modified)")
    try:
        r = solve_plane_shear(ps, gap=args.gap, wall_speed=args.wall_speed,
                              diameter=args.diameter, density=args.density,
                              stiffness=args.stiffness, bond=args.bond,
                              normal_stress=args.normal_stress, phi_mean=args.phi_mean,
                              xi_d=args.xi, n_cells=args.cells,
                              regularization=args.regularization or None,
                              progress=args.progress)
    except ConvergenceError as e:
        print(f"not converged: {e}", file=sys.stderr)
        return 4
    b = r.bands
    print(f"steady ({r.info['steady_reason']}) after strain {r.info['strain']:.4g}, "
          f"{r.info['steps']} steps, {r.info['wall_time_s']:.1f} s; selected stress "
          f"{r.selected_stress:.6g} Pa (S/p = {r.selected_stress / r.pressure[0]:.5f}), "
          f"pressure {r.pressure[0]:.6g} Pa, mean phi {float(r.phi.mean()):.4f}")
    if b["banded"]:
        rate = r.scales.rate
        print(f"bands: flowing width {b['width_high']:.3f} d at {b['gamma_high'] * rate:.4g} 1/s, "
              f"static width {b['width_low']:.3f} d at {b['gamma_low'] * rate:.4g} 1/s, "
              f"interface (10-90 %) {b['interface_width']:.3f} d, "
              f"{b['n_interfaces']} interface(s)")
    else:
        print("homogeneous (no bands)")
    if args.csv:
        r.to_frame().to_csv(args.csv, index=False)
    return 0


#: Place in the help listing of ``cohesive-rheology``.
ORDER = 50
