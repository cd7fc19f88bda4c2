"""Running a sweep: one scene in a worker (:func:`run_point`), many on a local process pool or a
Dask cluster (:func:`run_sweep`), and the status of a finished scene (:func:`classify`).
"""

from __future__ import annotations

import concurrent.futures as cf
import datetime as _dt
import math
import os
import shutil
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from ..provenance import code_version
from .spec import Sweep, SweepPoint
from .store import output_lock, read_results, write_results

__all__ = ["run_sweep", "run_point", "SweepReport", "default_runner", "classify",
           "BLOWUP_OVERLAP", "CorruptCheckpointError", "MODEL_ENGINE", "check_checkpoint"]

#: The ``engine`` column of the rows of a dry run (:func:`~.dryrun.model_runner`): closure
#: values, never DEM data.
MODEL_ENGINE = "model"


class CorruptCheckpointError(ValueError):
    """A scene's checkpoint cannot be read (truncated, not an npz archive, bad metadata)."""


def check_checkpoint(path: Path) -> None:
    """Read every array and the metadata of the built-in engine's checkpoint ``path``.

    Raises
    ------
    CorruptCheckpointError
        The file cannot be read; the message names it and the remedy.
    """
    import json
    import zipfile

    import numpy as np

    try:
        with np.load(path, allow_pickle=False) as z:
            for k in z.files:
                z[k]
            json.loads(str(z["meta"]))
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        from ..dem.builtin.checkpoint import unreadable_reason

        raise CorruptCheckpointError(
            f"checkpoint {path} is unreadable ({unreadable_reason(exc)})") from exc

#: A run whose largest overlap exceeds this fraction of d is recorded as a blow-up: particles
#: half-way through each other mean the integration broke down.  (Soft Hookean particles at
#: gamma_hat = 0.1 reach overlaps of about 0.2 d physically, so the bound is not lower.)
BLOWUP_OVERLAP = 0.5


def default_runner(point: SweepPoint, checkpoint: Path | None, **kw: Any):
    """Run one point with :func:`cohesive_rheology.dem.run` (quiet, checkpointed)."""
    from ..dem import run

    opts: dict[str, Any] = dict(progress=False, transient=point.transient)
    opts.update(kw)
    opts.pop("keep_checkpoint", None)
    if point.engine == "builtin" and checkpoint is not None:
        if Path(checkpoint).exists():
            check_checkpoint(Path(checkpoint))
        opts.update(checkpoint=checkpoint, resume=True)
    return run(point.scene, strain=point.strain, average_strain=point.average_strain,
               engine=point.engine, target_rel_err=point.target_rel_err,
               max_strain=point.max_strain, **opts)


def classify(row: Mapping[str, Any]) -> tuple[str, str]:
    """``("ok", "")``, ``("failed", reason)`` (blow-up, inhomogeneous) or
    ``("nonstationary", reason)`` (the averages still drift: ``stationary`` False, see
    :func:`cohesive_rheology.dem.result.drift_test`) for a result row."""
    p = row.get("pressure")
    tau = row.get("shear_stress")
    for name, v in (("pressure", p), ("shear_stress", tau)):
        if v is None or not isinstance(v, (int, float)) or not math.isfinite(v):
            return "failed", f"blow-up: {name} is {v!r}"
    ov = row.get("extra_max_overlap")
    if isinstance(ov, (int, float)) and math.isfinite(ov) and ov > BLOWUP_OVERLAP:
        return "failed", f"blow-up: largest overlap {ov:.3g} d > {BLOWUP_OVERLAP} d"
    h = row.get("homogeneous")
    if h is False or (isinstance(h, str) and h.lower() == "false"):
        return "failed", ("inhomogeneous shear (Appendix A): velocity-profile rms "
                          f"{row.get('homogeneity_velocity', float('nan')):.3g}, phi-profile rms "
                          f"{row.get('homogeneity_phi', float('nan')):.3g}")
    st = row.get("stationary")
    if st is False or (isinstance(st, str) and st.lower() == "false"):
        def num(k: str) -> float:
            v = row.get(k)
            return float(v) if isinstance(v, (int, float)) else float("nan")

        return "nonstationary", (
            "averages still drift (Geweke test at 3 sigma): p changes by "
            f"{num('drift_pressure'):+.1%} (z = {num('drift_pressure_z'):.2g}), tau by "
            f"{num('drift_shear_stress'):+.1%} (z = {num('drift_shear_stress_z'):.2g}) over the "
            "window; run with transient='auto' or a larger max_strain")
    return "ok", ""


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _move_aside(ckpt: Path) -> Path:
    """Rename an unreadable checkpoint to ``<name>.corrupt-<UTC time>`` (kept for inspection)."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S")
    dest = ckpt.with_name(f"{ckpt.name}.corrupt-{stamp}")
    shutil.move(ckpt, dest)
    return dest


def run_point(point: SweepPoint, checkpoint: str | None, runner: Callable, sweep_name: str,
              runner_kw: Mapping[str, Any], *, delete_checkpoint: bool = True) -> dict[str, Any]:
    """Run one point and return its CSV row (never raises for engine errors).

    This is what every worker of :func:`run_sweep` calls; a script that runs single points
    itself gets the same row, status and provenance columns as a sweep.

    Parameters
    ----------
    point : SweepPoint
    checkpoint : str or None
        Checkpoint file of the scene; it is deleted once the scene finishes ``ok`` unless
        ``runner_kw`` has ``keep_checkpoint=True`` or ``delete_checkpoint`` is False.  An
        unreadable checkpoint (:class:`CorruptCheckpointError`) is moved aside to
        ``<name>.corrupt-<time>`` and the row is ``failed``: a retry starts the scene afresh.
    runner : callable
        ``runner(point, checkpoint_path, **runner_kw) -> ShearResult | dict``
        (:func:`default_runner` runs the DEM).
    sweep_name : str
        Recorded in the ``sweep`` column.
    runner_kw : mapping
        Extra keyword arguments of the runner.
    delete_checkpoint : bool
        False leaves the deletion to the caller: :func:`run_sweep` deletes a checkpoint only
        after the row is in the CSV, so a sweep killed in between loses no work.

    Returns
    -------
    dict
        The scene's fields, the runner's result row and :data:`~.store.PROVENANCE_COLUMNS`;
        ``status`` is ``"failed"`` with the exception in ``failure`` when the runner raised.

    Examples
    --------
    >>> from cohesive_rheology.dem import Scene
    >>> from cohesive_rheology.sweep import model_runner
    >>> pt = SweepPoint(Scene(phi=0.58, gamma_hat=1e-3, mu=0.1, contact="hertz"))
    >>> row = run_point(pt, None, model_runner, "example", {})
    >>> row["status"], row["key"] == pt.key
    ('ok', True)
    """
    started = _now()
    t0 = time.perf_counter()
    c0 = time.process_time()
    ckpt = Path(checkpoint) if checkpoint else None
    resumed = bool(ckpt is not None and ckpt.exists())
    row: dict[str, Any] = dict(point.scene.to_dict())
    try:
        res = runner(point, ckpt, **runner_kw)
        out = res.to_row() if hasattr(res, "to_row") else dict(res)
        row.update(out)
        status, failure = classify(row)
    except CorruptCheckpointError as exc:
        dest = _move_aside(ckpt) if ckpt is not None and ckpt.exists() else None
        status, failure = "failed", (f"error: {exc}; moved to {dest}, rerun with "
                                     "--retry-failed to start the scene afresh")[:500]
    except (Exception, FloatingPointError) as exc:  # noqa: BLE001 - recorded, not hidden
        status, failure = "failed", f"error: {type(exc).__name__}: {exc}"[:500]
    wall = time.perf_counter() - t0
    row.update({
        "key": point.key, "sweep": sweep_name, "status": status, "failure": failure,
        "engine": row.get("engine") or point.engine,
        "code_version": row.get("code_version") or code_version(),
        "seed": point.scene.seed, "n_particles": point.scene.n_particles,
        "strain_target": point.strain, "average_strain_target": point.average_strain,
        "target_rel_err": point.target_rel_err, "max_strain": point.max_strain,
        "wall_time": row["wall_time"] if isinstance(row.get("wall_time"), (int, float))
        else wall,
        "attempt_wall_time": wall,
        "cpu_time": time.process_time() - c0, "resumed": resumed, "host": socket.gethostname(),
        "started": started, "finished": _now(),
    })
    if delete_checkpoint and status == "ok":
        _drop_checkpoint(ckpt, runner_kw)
    return row


def _drop_checkpoint(ckpt: str | Path | None, runner_kw: Mapping[str, Any]) -> None:
    if ckpt is not None and Path(ckpt).exists() and not runner_kw.get("keep_checkpoint", False):
        Path(ckpt).unlink()


#: Seconds between a pool worker's checks that the sweep process is still alive.
PARENT_POLL_S = 0.5


def _watch_parent(parent: int) -> None:
    """Initializer of the pool workers: a daemon thread ends the worker (``os._exit``) as soon
    as the sweep process ``parent`` is gone, so an orphaned worker neither runs on nor deletes
    its checkpoint; a restarted sweep resumes the scene from it."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(75)

    threading.Thread(target=watch, name="watch-sweep-parent", daemon=True).start()



@dataclass
class SweepReport:
    """What :func:`run_sweep` did (``failed`` counts every row not ``ok``: failed or
    nonstationary; ``failures`` holds their reasons)."""

    output: Path
    total: int
    skipped: int
    ran: int
    ok: int
    failed: int
    wall_time: float
    cpu_time: float
    failures: dict[str, str] = field(default_factory=dict)

    def __str__(self) -> str:
        return (f"sweep -> {self.output}: {self.total} scenes, {self.skipped} already done, "
                f"{self.ran} run ({self.ok} ok, {self.failed} failed) in {self.wall_time:.1f} s "
                f"wall, {self.cpu_time:.1f} s CPU")


def run_sweep(sweep: Sweep, *, workers: int | None = None, scheduler: str | None = None,
              runner: Callable | None = None, runner_kw: Mapping[str, Any] | None = None,
              retry_failed: bool = False, progress: bool = True,
              order: str = "cheap-first") -> SweepReport:
    """Run the points of ``sweep`` that its CSV does not hold yet.

    Parameters
    ----------
    sweep : Sweep
    workers : int, optional
        Local worker processes (default: ``os.cpu_count()``); ``0`` runs serially in this
        process (debugging, tests).
    scheduler : str, optional
        Address of a ``dask.distributed`` scheduler (``"tcp://host:8786"``); the points are
        submitted to that cluster instead of local processes.
    runner : callable, optional
        ``runner(point, checkpoint_path, **runner_kw) -> ShearResult | dict`` (default
        :func:`default_runner`); must be picklable (a module-level function) for workers.
    runner_kw : mapping, optional
        Extra keyword arguments of the runner (e.g. ``checkpoint_every``).
    retry_failed : bool
        Rerun scenes recorded as failed (default: they count as finished).  A failed scene keeps
        its checkpoint, so a retry resumes from it: a run that had finished and failed only by
        classification (e.g. after a change of :data:`BLOWUP_OVERLAP`) is re-evaluated without
        new steps; delete ``<checkpoint_dir>/<key>.npz`` to simulate it afresh.
    progress : bool
        tqdm bar with done / running / failed and the time left.
    order : {"cheap-first", "as-given"}
        Submission order; cheap-first sorts by the estimated steps (strain / gamma_hat * N),
        so the fast scenes fill the CSV early.

    Returns
    -------
    SweepReport

    Raises
    ------
    OutputLockedError
        Another sweep is writing the same CSV (:func:`~.store.output_lock`).
    ValueError
        The CSV holds dry-run rows (engine ``"model"``) and this is a DEM sweep, or DEM rows
        and this is a dry run (``runner.dry_run`` true): the two never share a CSV, so a
        dry-run row can neither stand in for a DEM scene nor enter a fit beside DEM rows.
    """
    if workers is not None and workers < 0:
        raise ValueError(f"workers must be >= 0 or None, got {workers}")
    if order not in ("cheap-first", "as-given"):
        raise ValueError(f"order must be 'cheap-first' or 'as-given', got {order!r}")
    runner = runner or default_runner
    runner_kw = dict(runner_kw or {})
    with output_lock(sweep.output):
        return _run_locked(sweep, workers, scheduler, runner, runner_kw, retry_failed, progress,
                           order)


def _check_engine_mix(existing, dry: bool, path: Path) -> None:
    """Refuse to mix dry-run rows (engine "model") and DEM rows in one CSV."""
    if not len(existing) or "engine" not in existing:
        return
    is_model = existing["engine"].astype(str) == MODEL_ENGINE
    if dry and (~is_model).any():
        raise ValueError(f"{path} holds {int((~is_model).sum())} DEM rows; a dry run writes "
                         "closure values and must go to another CSV (--output)")
    if not dry and is_model.any():
        raise ValueError(f"{path} holds {int(is_model.sum())} dry-run rows (engine 'model', "
                         "closure values): a DEM sweep would skip their scenes; delete those "
                         "rows or write the DEM sweep to another CSV (--output)")


def _run_locked(sweep: Sweep, workers, scheduler, runner, runner_kw, retry_failed, progress,
                order) -> SweepReport:
    t0 = time.perf_counter()
    existing = read_results(sweep.output)
    _check_engine_mix(existing, bool(getattr(runner, "dry_run", False)), sweep.output)
    rows: list[dict[str, Any]] = existing.to_dict("records") if len(existing) else []
    done: dict[str, str] = {}
    for r in rows:
        done[str(r.get("key"))] = str(r.get("status"))
    todo = []
    for p in sweep.points:
        st = done.get(p.key)
        if st is None or (retry_failed and st != "ok"):
            todo.append(p)
    if retry_failed:
        retry_keys = {p.key for p in todo}
        rows = [r for r in rows if str(r.get("key")) not in retry_keys]
    if order == "cheap-first":
        todo.sort(key=lambda p: (p.max_strain or p.strain) / p.scene.gamma_hat
                  * p.scene.n_particles)
    skipped = len(sweep.points) - len(todo)
    assert sweep.checkpoint_dir is not None
    if todo:
        sweep.checkpoint_dir.mkdir(parents=True, exist_ok=True)
        gi = sweep.checkpoint_dir / ".gitignore"
        if not gi.exists():
            gi.write_text("*\n")
    report = SweepReport(output=sweep.output, total=len(sweep.points), skipped=skipped, ran=0,
                         ok=0, failed=0, wall_time=0.0, cpu_time=0.0)
    bar = None
    if progress and todo:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(todo), desc=f"sweep {sweep.name}", unit="scene")

    def record(row: dict[str, Any], running: int) -> None:
        rows.append(row)
        write_results(sweep.output, rows)
        if row["status"] == "ok":
            _drop_checkpoint(sweep.checkpoint_dir / f"{row['key']}.npz", runner_kw)
        report.ran += 1
        report.cpu_time += float(row.get("cpu_time") or 0.0)
        if row["status"] == "ok":
            report.ok += 1
        else:
            report.failed += 1
            report.failures[row["key"]] = row["failure"]
        if bar is not None:
            bar.set_postfix_str(f"done={report.ran} running={running} failed={report.failed}")
            bar.update(1)

    try:
        args = [(p, str(sweep.checkpoint(p)), runner, sweep.name, runner_kw) for p in todo]
        if not todo:
            pass
        elif scheduler is not None:
            from dask.distributed import Client, as_completed as dask_completed

            with Client(scheduler) as client:
                futs = [client.submit(run_point, *a, pure=False, delete_checkpoint=False)
                        for a in args]
                pending = len(futs)
                for fut in dask_completed(futs):
                    pending -= 1
                    record(fut.result(), pending)
        elif workers == 0:
            for i, a in enumerate(args):
                record(run_point(*a, delete_checkpoint=False), len(args) - i - 1)
        else:
            _run_pool(args, workers or os.cpu_count() or 1, record)
    finally:
        if bar is not None:
            bar.close()
        report.wall_time = time.perf_counter() - t0
    return report


def _crash_row(a: tuple, why: str) -> dict[str, Any]:
    point, ckpt, _runner, sweep_name, _kw = a
    row: dict[str, Any] = dict(point.scene.to_dict())
    row.update({"key": point.key, "sweep": sweep_name, "status": "failed", "failure": why,
                "engine": point.engine, "seed": point.scene.seed,
                "n_particles": point.scene.n_particles, "strain_target": point.strain,
                "average_strain_target": point.average_strain,
                "target_rel_err": point.target_rel_err, "max_strain": point.max_strain,
                "resumed": bool(ckpt and Path(ckpt).exists()), "host": socket.gethostname(),
                "finished": _now()})
    return row


def _run_pool(args: list[tuple], workers: int, record: Callable) -> None:
    """Run ``run_point`` on a process pool, surviving workers that die (segfault, abort).

    A worker that dies breaks the whole pool (``BrokenProcessPool``) and every unfinished
    scene with it.  Those scenes are resubmitted to a fresh pool; a scene caught in a second
    break is run alone in its own one-process pool, so that a scene that crashes the engine
    every time is recorded as failed ("worker process died") and the others go on.
    """
    attempts: dict[str, int] = {}
    queue = list(args)
    while queue:
        shared = [a for a in queue if attempts.get(a[0].key, 0) < 2]
        alone = [a for a in queue if attempts.get(a[0].key, 0) >= 2]
        queue = []
        batches = ([(shared, min(workers, len(shared)))] if shared else []) + \
            [([a], 1) for a in alone]
        for batch, nw in batches:
            broken = False
            with cf.ProcessPoolExecutor(max_workers=nw, initializer=_watch_parent,
                                        initargs=(os.getpid(),)) as ex:
                futs = {ex.submit(run_point, *a, delete_checkpoint=False): a for a in batch}
                pending = set(futs)
                while pending:
                    finished, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                    running = sum(f.running() for f in pending)
                    for f in finished:
                        try:
                            row = f.result()
                        except cf.process.BrokenProcessPool:
                            broken = True
                            a = futs[f]
                            attempts[a[0].key] = attempts.get(a[0].key, 0) + 1
                            if nw == 1 and len(batch) == 1:
                                record(_crash_row(a, "worker process died (the engine crashed:"
                                                     " segfault/abort) twice, the second time "
                                                     "running alone"), running)
                            else:
                                queue.append(a)
                            continue
                        record(row, running)
            if broken and nw > 1:
                # a fresh pool for the rest of this round, too
                continue

