"""Locate and load the LAMMPS shared library from the PyPI wheels (``lammps[mpi]`` + ``mpich``).

The ``lammps`` wheel links ``liblammps.so`` against ``libmpi.so.12``, which the ``mpich`` wheel
installs outside the loader's search path.  :func:`load_lammps` finds that library through the
``mpich`` distribution's file list (falling back to ``<sys.prefix>/lib``), preloads it with
``RTLD_GLOBAL`` and only then imports :mod:`lammps`, so the user needs no ``LD_LIBRARY_PATH``.

:func:`mpiexec_path` and :func:`lmp_path` give the ``mpiexec`` launcher of the same ``mpich``
wheel and the ``lmp`` executable of the ``lammps`` wheel (for ``ranks > 1`` and for running a
written deck by hand); :func:`lammps_env` is the environment such a subprocess needs.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any

__all__ = [
    "INSTALL_HINT",
    "LammpsMissingError",
    "mpich_libdir",
    "load_lammps",
    "mpiexec_path",
    "lmp_path",
    "lammps_env",
    "lammps_info",
]

#: What to install when LAMMPS is missing.
INSTALL_HINT = 'pip install "cohesive-rheology[lammps]"  (brings lammps[mpi] and mpich)'


class LammpsMissingError(ImportError):
    """LAMMPS (or the MPI library its wheel needs) is not installed."""


def _dist_file(dist: str, needle: str) -> Path | None:
    """First file of distribution ``dist`` whose path ends with ``needle``, located on disk."""
    try:
        from importlib import metadata

        files = metadata.files(dist) or []
    except Exception:  # distribution not installed
        return None
    for f in files:
        s = str(f).replace("\\", "/")
        if s.endswith(needle):
            p = Path(f.locate()).resolve()
            if p.exists():
                return p
    return None


def mpich_libdir() -> Path | None:
    """Directory holding ``libmpi.so.12`` of the ``mpich`` wheel (None if not found)."""
    p = _dist_file("mpich", "libmpi.so.12")
    if p is not None:
        return p.parent
    for cand in (Path(sys.prefix) / "lib", Path(sys.base_prefix) / "lib"):
        if (cand / "libmpi.so.12").exists():
            return cand
    return None


@lru_cache(maxsize=1)
def _preload_mpi() -> str | None:
    libdir = mpich_libdir()
    if libdir is None:
        return None
    path = libdir / "libmpi.so.12"
    ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
    return str(path)


def load_lammps() -> Any:
    """Return the :class:`lammps.lammps` class, loading ``libmpi.so.12`` first if needed.

    Raises
    ------
    LammpsMissingError
        If the ``lammps`` package is not installed or its shared library cannot be loaded;
        the message says which extra to install.
    """
    try:
        import lammps as _lammps_pkg  # noqa: F401  (pure Python part; loads nothing yet)
    except ImportError as exc:
        raise LammpsMissingError(
            f"the LAMMPS engine needs the 'lammps' package, which is not installed: {INSTALL_HINT}"
        ) from exc
    mpi = None
    if sys.platform.startswith("linux"):
        try:
            mpi = _preload_mpi()
        except OSError as exc:
            raise LammpsMissingError(
                f"found libmpi.so.12 but could not load it ({exc}); reinstall: {INSTALL_HINT}"
            ) from exc
    try:
        from lammps import lammps
    except (ImportError, OSError) as exc:  # pragma: no cover - depends on the wheel
        raise LammpsMissingError(
            f"could not load the LAMMPS library ({exc}): {INSTALL_HINT}"
        ) from exc
    # The shared library itself is opened when an instance is created; check it once here so the
    # failure is clear and early.
    _check_instance(lammps, mpi)
    return lammps


@lru_cache(maxsize=1)
def _check_instance(lammps_cls: Any, mpi: str | None) -> None:
    try:
        lmp = lammps_cls(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    except OSError as exc:
        hint = "" if mpi else " (libmpi.so.12 of the mpich wheel was not found)"
        raise LammpsMissingError(f"could not load liblammps{hint}: {exc}; {INSTALL_HINT}") from exc
    try:
        missing = [p for p in ("GRANULAR",) if not lmp.has_package(p)]
    finally:
        lmp.close()
    if missing:
        raise LammpsMissingError(f"this LAMMPS build lacks the packages {missing}; {INSTALL_HINT}")


def lammps_info() -> dict[str, Any]:
    """Version and packages of the loaded LAMMPS (for provenance)."""
    cls = load_lammps()
    lmp = cls(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        return {
            "lammps_version": int(lmp.version()),
            "lammps_mpi": bool(lmp.has_mpi_support),
            "lammps_lepton": bool(lmp.has_package("LEPTON")),
        }
    finally:
        lmp.close()


def mpiexec_path() -> Path:
    """``mpiexec`` of the ``mpich`` wheel (falls back to one on ``PATH``).

    Raises
    ------
    LammpsMissingError
        If no ``mpiexec`` can be found.
    """
    for needle in ("bin/mpiexec.hydra", "bin/mpiexec"):
        p = _dist_file("mpich", needle)
        if p is not None:
            return p
    for cand in (Path(sys.prefix) / "bin" / "mpiexec", Path(sys.executable).parent / "mpiexec"):
        if cand.exists():
            return cand
    w = shutil.which("mpiexec")
    if w:
        return Path(w)
    raise LammpsMissingError(f"ranks > 1 needs mpiexec from the mpich wheel: {INSTALL_HINT}")


def lmp_path() -> Path | None:
    """The ``lmp`` executable shipped inside the ``lammps`` wheel (None if absent)."""
    p = _dist_file("lammps", "lammps/lmp")
    if p is not None:
        return p
    w = shutil.which("lmp")
    return Path(w) if w else None


def lammps_env() -> dict[str, str]:
    """Environment for a LAMMPS subprocess: ``LD_LIBRARY_PATH`` gains the mpich wheel's lib dir."""
    env = dict(os.environ)
    libdir = mpich_libdir()
    if libdir is not None:
        cur = env.get("LD_LIBRARY_PATH", "")
        env["LD_LIBRARY_PATH"] = f"{libdir}:{cur}" if cur else str(libdir)
    # one OpenMP thread per rank: ranks, not threads, are the parallelism we ask for
    env.setdefault("OMP_NUM_THREADS", "1")
    return env
