"""LAMMPS backend (``run(..., engine="lammps")``, needs the ``lammps`` extra).

* :mod:`.backend` -- :func:`run_lammps`, :func:`write_deck`, :func:`read_lammps_run`: a
  :class:`~cohesive_rheology.dem.Scene` in, a :class:`~cohesive_rheology.dem.ShearResult` out;
* :mod:`.deck` -- the input deck (the translation of Eqs. (1)-(5) into LAMMPS commands);
* :mod:`.table` -- the tabulated vdW force Eq. (3) for ``pair_style table``;
* :mod:`.driver` -- runs a deck chunk by chunk through the LAMMPS library (in this process or
  under ``mpiexec``) and applies the built-in engine's stop rule;
* :mod:`.lib` -- finds and loads the LAMMPS shared library of the PyPI wheel.
"""

from __future__ import annotations

from .backend import PREPARATIONS, read_lammps_run, run_lammps, write_deck
from .driver import LammpsRunError
from .lib import LammpsMissingError, lammps_info

__all__ = [
    "PREPARATIONS",
    "LammpsMissingError",
    "LammpsRunError",
    "lammps_info",
    "read_lammps_run",
    "run_lammps",
    "write_deck",
]
