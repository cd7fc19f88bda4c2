"""The sweep CSV: one row per finished scene, rewritten atomically after each scene.

Only the parent process of a sweep writes the file: :func:`write_results` writes a temporary
file and renames it over the CSV (``os.replace``), so a kill at any moment leaves a valid CSV,
and :func:`read_results` is what a rerun reads to skip the finished scenes.  A sweep holds
:func:`output_lock` on its CSV while it runs, so a second sweep writing the same CSV is refused
(:class:`OutputLockedError`, naming the holder) instead of losing rows.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import socket
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

from ..dem import Scene

__all__ = ["PROVENANCE_COLUMNS", "read_results", "write_results", "campaign_cost",
           "output_lock", "OutputLockedError"]

#: Columns every row carries beside :meth:`ShearResult.to_row` (written first).
PROVENANCE_COLUMNS = (
    "key", "sweep", "status", "failure", "engine", "code_version", "seed", "n_particles",
    "strain_target", "average_strain_target", "target_rel_err", "max_strain", "wall_time",
    "cpu_time", "resumed", "host", "started", "finished",
)


def read_results(path: str | Path):
    """The rows of a sweep CSV as a pandas DataFrame (empty if the file does not exist)."""
    import pandas as pd

    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return pd.DataFrame(columns=list(PROVENANCE_COLUMNS))
    return pd.read_csv(path)


def write_results(path: str | Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Rewrite the CSV at ``path`` atomically with ``rows``.

    Parameters
    ----------
    path : str or Path
        The sweep CSV; its folder is created if needed.
    rows : sequence of mapping
        All rows of the file (a sweep passes the rows it read plus the new ones).  The columns
        are their union: :data:`PROVENANCE_COLUMNS` first, then the Scene fields, then the rest.

    Examples
    --------
    >>> import tempfile
    >>> f = Path(tempfile.mkdtemp()) / "s.csv"
    >>> write_results(f, [{"phi": 0.58, "key": "a", "status": "ok"}])
    >>> list(read_results(f).columns)
    ['key', 'status', 'phi']
    """
    import pandas as pd

    path = Path(path)
    df = pd.DataFrame(list(rows))
    first = [c for c in PROVENANCE_COLUMNS if c in df]
    scene_cols = [c for c in (f.name for f in dataclasses.fields(Scene)) if c in df
                  and c not in first]
    rest = [c for c in df.columns if c not in first and c not in scene_cols]
    df = df[first + scene_cols + rest]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    df.to_csv(tmp, index=False)
    os.replace(tmp, path)


def campaign_cost(df) -> dict[str, float]:
    """CPU seconds, particle-steps and their rate summed over the rows of a sweep CSV."""
    import numpy as np

    cpu = float(np.nansum(df["cpu_time"].to_numpy(float))) if "cpu_time" in df else math.nan
    wall = float(np.nansum(df["wall_time"].to_numpy(float))) if "wall_time" in df else math.nan
    if "steps" in df:
        ps = float(np.nansum(df["steps"].to_numpy(float) * df["n_particles"].to_numpy(float)))
    else:
        ps = math.nan
    return {"cpu_time": cpu, "wall_time": wall, "particle_steps": ps,
            "particle_steps_per_cpu_s": ps / cpu if cpu else math.nan, "rows": len(df)}



class OutputLockedError(OSError):
    """Another process holds the lock of a sweep CSV (:func:`output_lock`)."""


@contextlib.contextmanager
def output_lock(path: str | Path) -> Iterator[Path]:
    """Hold an exclusive lock on the sweep CSV ``path`` for the duration of the block.

    The lock is ``fcntl.flock`` on ``<path>.lock`` (created, with the holder's PID and host
    written into it); the kernel drops it when the holder exits, even after SIGKILL, so a
    stale lock file never blocks a later sweep.  ``flock`` is reliable on local file systems;
    on NFS run the sweeps that share a CSV from one host.

    Parameters
    ----------
    path : str or Path
        The sweep CSV (its folder is created if needed).

    Yields
    ------
    Path
        The lock file.

    Raises
    ------
    OutputLockedError
        Another process holds the lock; the message names its PID and host.

    Examples
    --------
    >>> import tempfile
    >>> f = Path(tempfile.mkdtemp()) / "s.csv"
    >>> with output_lock(f) as lock:
    ...     lock.name
    's.csv.lock'
    """
    import fcntl

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = path.with_name(path.name + ".lock")
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "unknown"
            raise OutputLockedError(
                f"{path} is being written by another sweep ({holder}); wait for it to end or "
                "give this sweep another output (--output)") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on host {socket.gethostname()}\n".encode(), 0)
        try:
            yield lock
        finally:
            os.ftruncate(fd, 0)
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)
