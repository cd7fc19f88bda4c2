"""Parameter sets as C and Fortran source, for the compiled closures of ``include/``.

:func:`c_initializer` writes a ``static const cr_params`` initializer for ``cohesive_rheology.h``,
:func:`fortran_parameter` a ``type(cr_params), parameter`` for the Fortran module
``cohesive_rheology.f90``; both carry the provenance of every value (its source and uncertainty,
the set, the code version) in comments. The values are those of :func:`cohesive_rheology.jit.pack`
(the layout of ``cr_params``), printed with 17 significant digits so that they round-trip exactly.

The command line: ``cohesive-rheology export-c --set hookean-vdw --mu 0.1`` and
``cohesive-rheology export-fortran ...`` (``--fit FILE`` for a calibrated set, ``--published``
for the paper's values only), in :mod:`cohesive_rheology.cli.export`.
"""

from __future__ import annotations

import math
import re

from .kernel_layout import FIELDS, pack
from .parameters import MODEL_CONSTANTS, ParameterSet

__all__ = ["c_initializer", "fortran_parameter", "identifier", "get_include"]

_PAPER = "Gu, Chialvo & Sundaresan, Phys. Rev. E 90, 032206 (2014)"


def get_include() -> str:
    """Folder of ``cohesive_rheology.h``, ``cohesive_rheology_ext.c`` and ``cohesive_rheology.f90``.

    numpy's convention (``numpy.get_include()``): compile with ``-I$(python -c "import
    cohesive_rheology as cr; print(cr.get_include())")``.

    Examples
    --------
    >>> import os, cohesive_rheology as cr
    >>> os.path.isfile(os.path.join(cr.get_include(), "cohesive_rheology.h"))
    True
    """
    from importlib import resources

    return str(resources.files("cohesive_rheology").joinpath("include"))


def identifier(ps: ParameterSet) -> str:
    """A C/Fortran identifier for a set: ``cr_hookean_vdw_mu0p1``.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> identifier(cr.parameter_set("hertz-vdw", mu=0.1))
    'cr_hertz_vdw_mu0p1'
    """
    mu = f"{ps.mu:g}".replace(".", "p").replace("-", "m")
    return "cr_" + re.sub(r"[^0-9a-zA-Z]+", "_", ps.name).strip("_").lower() + f"_mu{mu}"


def _values(ps: ParameterSet) -> list[tuple[str, float, str]]:
    """(field, value, comment) for every field of cr_params, in layout order."""
    vec = pack(ps)
    out = []
    for name, v in zip(FIELDS, vec):
        if name in MODEL_CONSTANTS:
            if name not in ps.needed_names:
                note = "not part of this model"
            else:
                note = ps.sources.get(name, "") or "user-supplied"
                unc = ps.uncertainties.get(name)
                if unc is not None:
                    note += f"; +- {unc:g}"
        elif name == "contact":
            note = f"{ps.contact} (CR_CONTACT_{ps.contact.upper()})"
        elif name == "cohesion":
            note = f"{ps.cohesion} (CR_COHESION_{ps.cohesion.upper()})"
        elif name == "layout":
            note = "CR_LAYOUT_VERSION"
        else:
            note = "derived (cr_params_derive)"
        out.append((name, v, note))
    return out


def _header(ps: ParameterSet, tool: str, command: str | None) -> list[str]:
    from .provenance import code_version

    command = command or f"cohesive-rheology {tool} --set {ps.name} --mu {ps.mu:g}"
    return [
        f"{ps.name}, mu = {ps.mu:g} ({ps.contact} contact, {ps.cohesion} cohesion): the closures "
        f"of {_PAPER}.",
        f"Pressure scale {ps.pressure_scale}; each value with its source (and one-sigma "
        "uncertainty).",
        f"Written by `{command}`, cohesive_rheology {code_version()}.",
    ]


def _num(v: float) -> str:
    if math.isnan(v) or math.isinf(v):
        raise ValueError(f"cannot export a non-finite value {v!r}")
    s = repr(float(v))
    if "." not in s and "e" not in s:
        s += ".0"
    return s


def c_initializer(ps: ParameterSet, name: str | None = None, *,
                  command: str | None = None) -> str:
    """A ``static const cr_params NAME = {...};`` initializer of a complete set, with provenance.

    Positional (C99 and C++ alike), one field per line with its name, source and uncertainty
    in a comment.

    Parameters
    ----------
    ps : ParameterSet
        A complete set (published or calibrated, e.g. from
        :func:`cohesive_rheology.calibration.fitted_parameter_set`).
    name : str, optional
        Identifier of the constant (default :func:`identifier`).
    command : str, optional
        The command line recorded in the provenance comment (default: the ``export-c`` call that
        reproduces a named set).

    Returns
    -------
    str
        C source.

    Raises
    ------
    MissingParameterError
        The set lacks a constant (named in the message).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> src = c_initializer(cr.parameter_set("hertz-vdw", mu=0.1))
    >>> print(src.splitlines()[6])
    static const cr_params cr_hertz_vdw_mu0p1 = {
    >>> print(src.splitlines()[7])
        0.614,  /* phi_c: Sec. VI B text; +- 0.001 */
    """
    name = name or identifier(ps)
    lines = ["/*"] + [" * " + h for h in _header(ps, "export-c", command)] + [" */"]
    lines.append("#include \"cohesive_rheology.h\"")
    lines.append(f"static const cr_params {name} = {{")
    vals = _values(ps)
    for i, (field, v, note) in enumerate(vals):
        comma = "," if i < len(vals) - 1 else ""
        note = note.replace("*/", "* /")
        lines.append(f"    {_num(v)}{comma}  /* {field}: {note} */")
    lines.append("};")
    return "\n".join(lines) + "\n"


def fortran_parameter(ps: ParameterSet, name: str | None = None, *,
                      command: str | None = None) -> str:
    """A ``type(cr_params), parameter :: NAME = cr_params(...)`` of a complete set, with provenance.

    For a program that ``use cohesive_rheology``; one field per continuation line, its name,
    source and uncertainty in a comment. Arguments and errors as :func:`c_initializer`.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> src = fortran_parameter(cr.parameter_set("hertz-vdw", mu=0.1))
    >>> print(src.splitlines()[3])
    type(cr_params), parameter :: cr_hertz_vdw_mu0p1 = cr_params( &
    """
    name = name or identifier(ps)
    lines = ["! " + h for h in _header(ps, "export-fortran", command)]
    lines.append(f"type(cr_params), parameter :: {name} = cr_params( &")
    vals = _values(ps)
    for i, (field, v, note) in enumerate(vals):
        end = ", &" if i < len(vals) - 1 else ")"
        lines.append(f"    {_num(v)}_c_double{end}  ! {field}: {note}")
    return "\n".join(lines) + "\n"
