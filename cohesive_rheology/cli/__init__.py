"""The ``cohesive-rheology`` command.

Each command group is one module of this package with a function ``register(subparsers)``
that adds its subcommands (each sets ``func``, called with the parsed arguments, returning
the exit status) and an integer ``ORDER``, its place in the help listing.  Every public module
of the package is a command group: adding one is adding a module.

Command groups
--------------
:mod:`~cohesive_rheology.cli.demo`
    ``demo``: the regime map and model curves (Figs. 1, 11), a short DEM run against the
    closure and the continuum demonstrations, into a folder.
:mod:`~cohesive_rheology.cli.closures`
    ``params`` (the parameter sets and their provenance), ``eval`` (the closures at one state
    point).
:mod:`~cohesive_rheology.cli.sweep`
    ``sweep``: run or resume a DEM sweep from a TOML file.
:mod:`~cohesive_rheology.cli.calibrate`
    ``calibrate``: fit the model constants to sweep CSVs (Appendix B).
:mod:`~cohesive_rheology.cli.continuum`
    ``plane-shear``, ``chute``: the FiPy continuum solvers in SI units.

Examples
--------
>>> from cohesive_rheology.cli import main
>>> main(["eval", "0.58", "1e-3", "--set", "hertz-vdw"])       # doctest: +ELLIPSIS
hertz-vdw mu=0.1: phi=0.58 gamma_hat=0.001 Bo*=0
  pressure (p/k) = ...
0
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from types import ModuleType

from .. import __version__

__all__ = ["main", "build_parser", "command_groups", "USER_ERRORS"]


def command_groups() -> list[ModuleType]:
    """The command-group modules of this package (every module not starting with ``_``), in
    the order of their ``ORDER``.

    Examples
    --------
    >>> [m.__name__.rsplit(".", 1)[1] for m in command_groups()][:2]
    ['demo', 'closures']
    """
    mods = [importlib.import_module(f"{__name__}.{info.name}")
            for info in pkgutil.iter_modules(__path__) if not info.name.startswith("_")]
    return sorted(mods, key=lambda m: m.ORDER)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``cohesive-rheology``, with the subcommands of every command
    group.

    Examples
    --------
    >>> build_parser().prog
    'cohesive-rheology'
    """
    parser = argparse.ArgumentParser(
        prog="cohesive-rheology",
        description="Closures, reference DEM, calibration and continuum solvers for dense "
                    "cohesive granular flow (Gu, Chialvo & Sundaresan, PRE 90, 032206, 2014).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Run 'cohesive-rheology COMMAND --help' for the options of a command.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for group in command_groups():
        group.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``cohesive-rheology`` command.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 on success, 2 for a user error (bad value, missing or unreadable file,
        bad TOML, unreachable scheduler, an output another sweep holds: one line on stderr, no
        traceback), or the command's own status.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    except USER_ERRORS as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in msg:
            msg += f": {exc.filename}"
        print(f"cohesive-rheology {args.command}: error: {msg}", file=sys.stderr)
        return 2


#: Exceptions that :func:`main` reports as a user error (exit status 2): bad values
#: (ValueError, including TOML syntax errors), unknown names (LookupError), files and network
#: (OSError: missing file, permission, a scheduler that does not answer), a locked sweep output.
USER_ERRORS: tuple[type[BaseException], ...] = (ValueError, LookupError, OSError)
