"""Run a written LAMMPS deck through the LAMMPS Python module, in chunks, on one or more ranks.

Used in-process for ``ranks=1`` and as ``mpiexec -n N python -m
cohesive_rheology.dem.lammps.driver <workdir>/driver.json`` for ``ranks > 1`` (every rank runs
this same code on ``MPI_COMM_WORLD``; no mpi4py needed).

The deck (``in.lammps``) is executed with ``-var shear_steps 0``: it prepares the packing, sets
up shear and measurement and stops.  The driver then advances the shear in chunks of ``run``
commands.  After each chunk it

* counts the contacts of this rank in the extension and compression quadrants from the local
  array of ``compute pair/local dx dz`` (appended to ``fabric.<rank>.dat``; summed over ranks
  afterwards), and
* with ``target_rel_err`` or ``transient="auto"``, reads the time series that ``fix ave/time``
  wrote and applies the built-in engine's stop rule (:func:`..stationarity.stop_check`:
  relative standard errors of p and tau below the target, and with ``"auto"`` a stationary
  window), at the first chunk past ``min_steps`` and then on the built-in engine's schedule
  (:func:`..stationarity.check_due`, every 5-10 % of the samples: the error analysis costs
  10-25 ms a call).  All ranks read the same rows of the same file (they wait until it holds the samples
  up to the current step), so they reach the same decision without any communication of their
  own.

Rank 0 writes ``status.json`` (steps, wall times) at the end.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["drive", "read_timeseries", "read_profiles", "LammpsRunError"]

STATUS_FILE = "status.json"
#: Blow-up bound on the overlap (units of d), the built-in engine's value.
OVERLAP_LIMIT = 0.25
CONFIG_FILE = "driver.json"


class LammpsRunError(RuntimeError):
    """LAMMPS stopped with an error, or the run blew up."""


# ---------------------------------------------------------------------------- output readers
class _TailReader:
    """Incremental reader of a whitespace table that another writer appends to."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.offset = 0
        self.rows: list[list[float]] = []
        self._partial = ""

    def update(self) -> list[list[float]]:
        if not self.path.exists():
            return self.rows
        with open(self.path) as fh:
            fh.seek(self.offset)
            chunk = fh.read()
            self.offset = fh.tell()
        text = self._partial + chunk
        lines = text.split("\n")
        self._partial = lines.pop()  # incomplete last line (or "")
        for ln in lines:
            ln = ln.strip()
            if ln and not ln.startswith("#"):
                self.rows.append([float(x) for x in ln.split()])
        return self.rows


def read_timeseries(path: str | Path) -> np.ndarray:
    """Rows of a ``fix ave/time`` file (step first), duplicates of a step dropped."""
    rows = _TailReader(Path(path)).update()
    if not rows:
        return np.zeros((0, 0))
    arr = np.asarray(rows, dtype=float)
    _, idx = np.unique(arr[:, 0], return_index=True)
    return arr[np.sort(idx)]


def read_profiles(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """A ``fix ave/chunk`` file: steps (n,) and values (n, n_chunks, n_columns).

    Columns per chunk are those after the chunk index: ``Coord1 Ncount <values...>``.
    """
    steps: list[float] = []
    blocks: list[np.ndarray] = []
    with open(path) as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.startswith("#")]
    i = 0
    while i < len(lines):
        head = lines[i].split()
        step, nch = float(head[0]), int(float(head[1]))
        block = np.array([[float(x) for x in lines[i + 1 + k].split()[1:]] for k in range(nch)])
        if i + nch >= len(lines) and block.shape[0] < nch:  # pragma: no cover - truncated file
            break
        if not steps or step != steps[-1]:
            steps.append(step)
            blocks.append(block)
        i += 1 + nch
    if not steps:
        return np.zeros(0), np.zeros((0, 0, 0))
    return np.asarray(steps), np.stack(blocks)


# ---------------------------------------------------------------------------- driver
@contextmanager
def _cwd(path: Path) -> Iterator[None]:
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def _lammps_error(exc: BaseException, workdir: Path) -> LammpsRunError:
    msg = str(exc)
    hint = ""
    if "table inner cutoff" in msg or "Lost atoms" in msg or "Out of range atoms" in msg:
        hint = (
            " The particles overlapped far beyond a sane bound: the time step is too large "
            "for this state (use a smaller Scene.dt_fraction) or the packing blew up."
        )
    return LammpsRunError(f"LAMMPS failed: {msg.strip()}.{hint} Log: {workdir / 'log.lammps'}")


def drive(cfg: dict[str, Any], *, mpi: bool = False) -> dict[str, Any]:
    """Run the deck in ``cfg["workdir"]`` and advance the shear (see module docstring).

    Parameters
    ----------
    cfg : dict
        ``workdir``, ``min_steps`` (steps of ``strain``), ``max_steps``, ``chunk_steps``,
        ``sample_every``, ``dt``, ``gdot``, ``transient_steps`` (discarded before averaging),
        ``target_rel_err`` (or None), ``transient`` ("fixed" or "auto"; default "fixed"),
        ``progress`` (bool).
    mpi : bool
        Running under ``mpiexec``: finalize MPI at the end.

    Returns
    -------
    dict
        The status also written to ``status.json`` by rank 0: ``steps``, ``prep_wall``,
        ``shear_wall``, ``stopped_by``, ``checks`` (stop-rule evaluations).
    """
    from .deck import DECK_FILE, TS_COLUMNS, TS_FILE
    from .lib import load_lammps

    workdir = Path(cfg["workdir"]).resolve()
    lammps = load_lammps()
    with _cwd(workdir):
        lmp = lammps(
            cmdargs=["-log", "log.lammps", "-screen", "none", "-nocite", "-var", "shear_steps", "0"]
        )
        rank = int(lmp.extract_setting("world_rank"))
        status: dict[str, Any] = {}
        try:
            t0 = time.perf_counter()
            try:
                lmp.file(DECK_FILE)
            except Exception as exc:
                raise _lammps_error(exc, workdir) from exc
            t1 = time.perf_counter()
            status = _shear_loop(lmp, cfg, rank, workdir, TS_FILE, TS_COLUMNS)
            status["prep_wall"] = t1 - t0
            status["ranks"] = int(lmp.extract_setting("world_size"))
            if rank == 0:
                (workdir / STATUS_FILE).write_text(json.dumps(status, indent=1))
        finally:
            lmp.close()
            if mpi:
                lmp.finalize()
    return status


def _shear_loop(
    lmp: Any,
    cfg: dict[str, Any],
    rank: int,
    workdir: Path,
    ts_file: str,
    ts_columns: tuple[str, ...],
) -> dict[str, Any]:
    from ..stationarity import check_due, stop_check

    min_steps = int(cfg["min_steps"])
    max_steps = int(cfg["max_steps"])
    chunk = max(int(cfg["chunk_steps"]), 1)
    ns = int(cfg["sample_every"])
    strain_per_step = float(cfg["dt"]) * float(cfg["gdot"])
    target = cfg.get("target_rel_err")
    mode = cfg.get("transient", "fixed")
    open_ended = target is not None or mode == "auto"
    transient = int(cfg["transient_steps"])
    n_checked: int | None = None  # samples at the last chunk past min_steps
    checks = 0
    reader = _TailReader(workdir / ts_file)
    i_pxx, i_pzz, i_pxz = 1, 3, 1 + ts_columns.index("pxz")
    i_dmin = 1 + ts_columns.index("min_dist")
    fab_path = workdir / f"fabric.{rank}.dat"
    fab = open(fab_path, "w")
    fab.write(
        "# step n_ext n_com n_pairs (contacts with overlap on this rank; n_x n_z > 0 / < 0)\n"
    )
    bar = None
    if cfg.get("progress") and rank == 0:
        from tqdm.auto import tqdm

        bar = tqdm(
            total=round(min_steps * strain_per_step, 3),
            unit="strain",
            desc="LAMMPS shear",
            bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} [{elapsed}<{remaining}{postfix}]",
        )
    steps = 0
    stopped_by = "strain"
    t0 = time.perf_counter()
    try:
        while steps < max_steps:
            n = min(chunk, max_steps - steps)
            try:
                lmp.command(f"run {n}")
            except Exception as exc:
                raise _lammps_error(exc, workdir) from exc
            steps += n
            # fabric: contacts split by quadrant of the shear plane (Fig. 5)
            loc = lmp.numpy.extract_compute("pl", 2, 2)  # LMP_STYLE_LOCAL, LMP_TYPE_ARRAY
            if loc is None or np.size(loc) == 0:
                n_ext = n_com = n_pairs = 0
            else:
                loc = np.asarray(loc).reshape(-1, 3)
                prod = loc[:, 1] * loc[:, 2]
                n_ext, n_com, n_pairs = int((prod > 0).sum()), int((prod < 0).sum()), loc.shape[0]
            fab.write(f"{steps} {n_ext} {n_com} {n_pairs}\n")
            fab.flush()
            # time series written so far (all ranks read the same rows)
            expect = steps // ns + 1
            rows = reader.update()
            for _ in range(200):
                if len(rows) >= expect:
                    break
                time.sleep(0.01)
                rows = reader.update()
            arr = np.asarray(rows[:expect], dtype=float)
            last = arr[-1]
            if not np.all(np.isfinite(last)):
                raise LammpsRunError(
                    f"non-finite stress at step {steps}: the run blew up; use a "
                    "smaller Scene.dt_fraction"
                )
            if 0 < last[i_dmin] < 1.0 - OVERLAP_LIMIT:
                raise LammpsRunError(
                    f"overlap of {1 - last[i_dmin]:.3f} d at step {steps}: beyond a sane bound "
                    f"({OVERLAP_LIMIT} d, as the built-in engine); the time step is too large "
                    "for this state, use a smaller Scene.dt_fraction"
                )
            p_now = (last[i_pxx] + last[i_pxx + 1] + last[i_pzz]) / 3.0
            if bar is not None:
                bar.n = round(min(steps, min_steps) * strain_per_step, 3)
                win = arr[arr[:, 0] >= transient]
                if win.shape[0] > 1:
                    pm = win[:, 1:4].mean()
                    bar.set_postfix_str(f"p={pm:.3g} eta={-win[:, i_pxz].mean() / pm:.3f}")
                else:
                    bar.set_postfix_str(f"p={p_now:.3g}")
                bar.refresh()
            if steps >= min_steps:
                if not open_ended:
                    break
                n_rows = arr.shape[0]
                due = n_checked is None or check_due(n_rows, n_checked)
                n_checked = n_rows
                if due and (arr[:, 0] >= transient).sum() >= 16:
                    checks += 1
                    stop, why, _ = stop_check(
                        arr[:, 0] * strain_per_step, arr[:, 1:4].mean(axis=1), -arr[:, i_pxz],
                        transient_strain=transient * strain_per_step, target_rel_err=target,
                        transient=mode)
                    if stop:
                        stopped_by = why
                        break
                if steps >= max_steps:
                    stopped_by = "max_strain"
    finally:
        fab.close()
        if bar is not None:
            bar.close()
    return {"steps": steps, "shear_wall": time.perf_counter() - t0, "stopped_by": stopped_by,
            "checks": checks}


def _main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(
            "usage: python -m cohesive_rheology.dem.lammps.driver <driver.json>", file=sys.stderr
        )
        return 2
    cfg = json.loads(Path(argv[1]).read_text())
    try:
        drive(cfg, mpi=True)
    except LammpsRunError as exc:
        print(f"cohesive_rheology LAMMPS driver: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover - exercised through mpiexec in the tests
    raise SystemExit(_main(sys.argv))
