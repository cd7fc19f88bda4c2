"""Provenance of generated data: the code version that produced a DEM row, a fit or a solve.

Every file the project writes into ``data/`` (DEM sweep rows, fits, continuum studies) records
:func:`code_version` so that a number can be traced to the code that made it.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

__all__ = ["code_version"]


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
        root = Path(__file__).resolve().parents[1]
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=5,
        )
        if out.returncode == 0 and out.stdout.strip():
            return f"{ver}+git.{out.stdout.strip()}"
    except (OSError, subprocess.SubprocessError):
        pass
    return str(ver)
