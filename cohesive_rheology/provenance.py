"""Provenance of generated data: the code version that produced a DEM row, a fit or a solve.

Every file the project writes into ``data/`` (DEM sweep rows, fits, continuum studies) records
:func:`code_version` so that a number can be traced to the code that made it, and
:func:`error_estimator` reads back from that version which blocking estimator made a DEM row's
standard errors.
"""

from __future__ import annotations

import functools
import re
import subprocess
import warnings
from pathlib import Path

__all__ = ["code_version", "error_estimator", "ESTIMATOR_COMMIT"]

#: The first commit whose blocking estimator (a model fit of the blocking curve for short
#: series) made the DEM standard errors; rows from code before it carry the ``"v0"`` errors.
ESTIMATOR_COMMIT = "b433889"

_ROOT = Path(__file__).resolve().parents[1]


def code_version() -> str:
    """Package version plus ``git describe`` of the working tree, when it is a git checkout.

    Returns
    -------
    str
        ``"<version>+git.<describe>"`` (``<describe>`` ends in ``-dirty`` for a tree with
        uncommitted changes) inside a git checkout, else ``"<version>"``.

    Examples
    --------
    >>> from cohesive_rheology.provenance import code_version
    >>> code_version().startswith("0.")
    True
    """
    from cohesive_rheology import __version__ as ver

    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],
            cwd=_ROOT,
            capture_output=True,
            text=True,
            timeout=5,
        )
        if out.returncode == 0 and out.stdout.strip():
            return f"{ver}+git.{out.stdout.strip()}"
    except (OSError, subprocess.SubprocessError):
        pass
    return str(ver)


@functools.lru_cache(maxsize=None)
def _is_ancestor(commit: str) -> bool | None:
    """True/False: :data:`ESTIMATOR_COMMIT` is/is not an ancestor of ``commit`` (or the commit
    itself) in the package's git checkout; None where git cannot tell (no git, no checkout,
    commit unknown)."""
    try:
        r = subprocess.run(["git", "merge-base", "--is-ancestor", ESTIMATOR_COMMIT, commit],
                           cwd=_ROOT, capture_output=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return {0: True, 1: False}.get(r.returncode)


def error_estimator(version: str, *, on_unknown: str = "warn") -> str:
    """Which blocking estimator made the errors of a DEM row run by code ``version``.

    The version is a :func:`code_version` string, ``"<version>+git.<commit>[-dirty]"`` (a dirty
    tree counts as its commit).  The row's errors are ``"current"`` when :data:`ESTIMATOR_COMMIT`
    is the commit or one of its ancestors, ``"v0"`` otherwise; git decides, in the checkout the
    package is installed from.

    Parameters
    ----------
    version : str
        The row's ``code_version``.
    on_unknown : {"warn", "raise", "ignore"}
        What happens where the ancestry cannot be checked: the version names no commit (a
        release), git is not installed, the package is not a git checkout, or the checkout
        does not hold the commit.  "warn" (default) and "ignore" return ``"current"`` (the
        estimator of every release), with or without a warning; "raise" raises ValueError.

    Returns
    -------
    str
        ``"current"`` or ``"v0"`` (the values of
        :data:`cohesive_rheology.calibration.ERROR_ESTIMATORS`).

    Examples
    --------
    >>> from cohesive_rheology.provenance import error_estimator
    >>> error_estimator("0.1.0", on_unknown="ignore")      # no commit to check
    'current'
    >>> error_estimator("0.1.0+git.b433889", on_unknown="ignore")
    'current'
    """
    if on_unknown not in ("warn", "raise", "ignore"):
        raise ValueError(f"on_unknown must be 'warn', 'raise' or 'ignore', got {on_unknown!r}")
    m = re.search(r"git\.([0-9a-f]{7,40})", str(version))
    if m:
        anc = _is_ancestor(m.group(1))
        if anc is not None:
            return "current" if anc else "v0"
        why = (f"git cannot compare commit {m.group(1)} with {ESTIMATOR_COMMIT} (no git, no "
               "checkout, or the commit is not in it)")
    else:
        why = "it names no commit"
    msg = f"error estimator of code_version {version!r} unknown: {why}"
    if on_unknown == "raise":
        raise ValueError(msg)
    if on_unknown == "warn":
        warnings.warn(msg + "; taken as 'current'", stacklevel=2)
    return "current"
