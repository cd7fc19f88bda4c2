"""``cohesive-rheology export-c`` and ``export-fortran``: a parameter set as C or Fortran source.

The source text comes from :mod:`cohesive_rheology.export`: a ``static const cr_params``
initializer for ``cohesive_rheology.h`` or a ``type(cr_params), parameter`` for the Fortran
module, each value with its source and uncertainty in a comment.

Examples
--------
::

    cohesive-rheology export-c --set hookean-vdw --mu 0.1 > params.h
    cohesive-rheology export-fortran --set hertz-vdw --mu 0.1 > params.inc
    cohesive-rheology export-c --set hookean-vdw --mu 0.1 \\
        --fit data/fits/hookean-vdw-mu0.1-N2000.json
"""

from __future__ import annotations

import argparse

__all__ = ["register", "cmd_export", "ORDER"]


def _selected_set(args: argparse.Namespace):
    from ..parameters import parameter_set

    ps = parameter_set(args.set, args.mu)
    if args.fit:
        from ..calibration import fitted_parameter_set

        ps = fitted_parameter_set(args.fit, base=ps)
    if args.published:
        ps = ps.published()
    ps.require(*ps.needed_names)    # refuses an incomplete set, naming what is missing
    return ps


def cmd_export(args: argparse.Namespace) -> int:
    """Print the selected set as C (``export-c``) or Fortran (``export-fortran``) source."""
    from ..export import c_initializer, fortran_parameter

    ps = _selected_set(args)
    fn = c_initializer if args.command == "export-c" else fortran_parameter
    cmd = f"cohesive-rheology {args.command} --set {args.set} --mu {args.mu:g}"
    cmd += (f" --fit {args.fit}" if args.fit else "") + (" --published" if args.published else "")
    print(fn(ps, args.name, command=cmd), end="")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``export-c`` and ``export-fortran`` to the subcommands of ``cohesive-rheology``."""
    for cmd, what in (("export-c", "a static const cr_params initializer (cohesive_rheology.h)"),
                      ("export-fortran", "a type(cr_params) named constant "
                                         "(cohesive_rheology.f90)")):
        p = subparsers.add_parser(cmd, help=f"print a parameter set as {what}",
                                  description=f"Print a complete parameter set as {what}, with "
                                              "the source and uncertainty of every value in "
                                              "comments.")
        p.add_argument("--set", required=True,
                       help="parameter set: hookean-vdw, hertz-vdw or hookean-rognon")
        p.add_argument("--mu", type=float, default=0.1, help="friction coefficient (default 0.1)")
        p.add_argument("--fit", metavar="FILE",
                       help="a calibration result (JSON of `cohesive-rheology calibrate`) whose "
                            "fitted constants replace the set's")
        p.add_argument("--published", action="store_true",
                       help="the paper's values only (refused when the paper lacks one)")
        p.add_argument("--name", help="identifier of the constant (default cr_<set>_mu<mu>)")
        p.set_defaults(func=cmd_export)


#: place of this group in the help listing
ORDER = 60
