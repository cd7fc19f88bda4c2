r"""Sweeps: many DEM scenes, run in parallel, resumable, with provenance, into ``data/dem/*.csv``.

A sweep is a list of :class:`SweepPoint` (a :class:`~cohesive_rheology.dem.Scene` plus its run
settings).  Build it in Python (:func:`grid`, :class:`Sweep`) or from a TOML file
(:func:`load_sweep`)::

    name = "inertial-mu0.1"
    output = "data/dem/inertial-mu0.1.csv"     # relative to the TOML file's folder's cwd
    engine = "builtin"                         # or "lammps"

    [run]                                      # defaults of every point
    strain = 4.0
    average_strain = 2.0
    target_rel_err = 0.03                      # run on until p and tau are this precise ...
    max_strain = 20.0                          # ... but no further than this
    transient = "auto"                         # optional (default "fixed"): a drifting window
                                               # is moved/extended, not left "nonstationary"

    [scene]                                    # Scene defaults of every point
    mu = 0.1
    n_particles = 500

    [[grid]]                                   # a cartesian product: lists are axes
    phi = [0.55, 0.57, 0.59]
    gamma_hat = [1e-3, 3e-3, 1e-2]

    [[points]]                                 # single points; may override run settings
    phi = 0.614
    gamma_hat = 1e-3
    cohesion = "vdw"
    bond = 1e-3
    strain = 8.0

Seed replicas (independent packings of one state point, pooled by the calibration with
:func:`cohesive_rheology.dem.replicas.pool_replicas`): ``replicas = n`` at the top level, or in
one ``[[grid]]`` / ``[[points]]`` entry, runs every point of it with the seeds ``seed``,
``seed + 1``, ..., ``seed + n - 1`` (``seed`` from the point or ``[scene]``; default 0); in
Python ``grid(..., replicas=n)`` or :func:`replicate`.  Equivalently a ``seed = [1, 2, 3]`` axis
of a grid.  One run's blocking error misses the seed-to-seed part of the scatter
(``docs/dem.md``), so several replicas are the honest error of a point.

:func:`run_sweep` runs the points that the output CSV does not yet hold, on local cores
(``concurrent.futures.ProcessPoolExecutor``) or on a Dask cluster (``scheduler="tcp://..."``,
needs the ``dask`` extra).  Only the parent process writes the CSV: after each scene it rewrites
the whole file atomically (temporary file + ``os.replace``), so a kill at any moment leaves a
valid CSV.  A rerun skips every scene whose key is in the CSV (``retry_failed=True`` reruns the
failed ones); a scene that was interrupted resumes from its checkpoint
(``<output stem>.checkpoints/<key>.npz``; the built-in engine writes it every
``checkpoint_every`` seconds).  On a Dask cluster the checkpoint folder must be on a file system
all workers share.

Each row is :meth:`ShearResult.to_row` plus the provenance columns :data:`PROVENANCE_COLUMNS`:
``key``, ``sweep``, ``status`` (``ok``, ``failed`` or ``nonstationary``), ``failure`` (the
reason), ``engine``,
``code_version``, ``seed``, ``n_particles``, ``strain_target``, ``average_strain_target``,
``target_rel_err``, ``max_strain``, ``wall_time``, ``cpu_time`` (CPU seconds of the attempt that
finished), ``resumed``, ``host``, ``started``, ``finished``.  A scene fails when the engine
raises, when the stresses are not finite or an overlap exceeds :data:`BLOWUP_OVERLAP` (a
blow-up), or when the Appendix A check finds inhomogeneous shear; it is ``nonstationary`` when
its averaging window fails the drift test (``ShearResult.stationary`` False).  Such rows carry
their reason and are dropped by :func:`cohesive_rheology.calibration.good_points` (status not
``ok``), so they never enter a fit; ``retry_failed=True`` reruns them (for a
``nonstationary`` row this gives the same window again, the engine being deterministic:
``transient = "auto"`` or a longer ``strain``, a new point, is the remedy).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import datetime as _dt
import hashlib
import itertools
import json
import math
import os
import socket
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from .dem import ENGINES, Scene
from .dem.result import TRANSIENT_MODES
from .dem.scene import _check_int

__all__ = [
    "SweepPoint",
    "Sweep",
    "grid",
    "load_sweep",
    "run_sweep",
    "read_results",
    "classify",
    "default_runner",
    "PROVENANCE_COLUMNS",
    "BLOWUP_OVERLAP",
    "RUN_KEYS",
    "replicate",
]

#: A run whose largest overlap exceeds this fraction of d is recorded as a blow-up: particles
#: half-way through each other mean the integration broke down.  (Soft Hookean particles at
#: gamma_hat = 0.1 reach overlaps of about 0.2 d physically, so the bound is not lower.)
BLOWUP_OVERLAP = 0.5

#: Run settings a point may carry (the rest of its keys are Scene fields).
RUN_KEYS = ("strain", "average_strain", "target_rel_err", "max_strain", "engine", "transient")

PROVENANCE_COLUMNS = (
    "key", "sweep", "status", "failure", "engine", "code_version", "seed", "n_particles",
    "strain_target", "average_strain_target", "target_rel_err", "max_strain", "wall_time",
    "cpu_time", "resumed", "host", "started", "finished",
)

_SCENE_FIELDS = {f.name for f in dataclasses.fields(Scene)}


@dataclass(frozen=True)
class SweepPoint:
    """One scene of a sweep with its run settings.

    Parameters
    ----------
    scene : Scene
        State point and model.
    strain, average_strain : float
        As in :func:`cohesive_rheology.dem.run`: total strain and the averaging window at the end.
    target_rel_err : float, optional
        Stop once p and tau have this relative standard error (after ``strain``).
    max_strain : float, optional
        Upper bound with ``target_rel_err``.
    engine : {"builtin", "lammps"}
        DEM engine.
    transient : {"fixed", "auto"}
        As in :func:`cohesive_rheology.dem.run`: ``"auto"`` moves the start of a drifting
        averaging window (MSER-5) and runs on up to ``max_strain`` until the window passes the
        drift test, instead of recording the run as ``nonstationary``.
    """

    scene: Scene
    strain: float = 4.0
    average_strain: float = 2.0
    target_rel_err: float | None = None
    max_strain: float | None = None
    engine: str = "builtin"
    transient: str = "fixed"

    def __post_init__(self) -> None:
        if not isinstance(self.scene, Scene):
            raise ValueError(f"scene must be a Scene, got {type(self.scene).__name__}")
        if self.engine not in ENGINES:
            raise ValueError(f"engine must be one of {ENGINES}, got {self.engine!r}")
        if not (self.strain > 0 and 0 < self.average_strain <= self.strain):
            raise ValueError(f"need strain > 0 and 0 < average_strain <= strain, got strain="
                             f"{self.strain}, average_strain={self.average_strain}")
        if self.target_rel_err is not None and not self.target_rel_err > 0:
            raise ValueError(f"target_rel_err must be > 0 or None, got {self.target_rel_err}")
        if self.max_strain is not None and self.max_strain < self.strain:
            raise ValueError(f"max_strain ({self.max_strain}) must be >= strain ({self.strain})")
        if self.transient not in TRANSIENT_MODES:
            raise ValueError(f"transient must be one of {TRANSIENT_MODES}, got {self.transient!r}")

    @property
    def key(self) -> str:
        """Stable identifier: a hash of the scene, the engine and the run settings."""
        d = {"scene": self.scene.to_dict(), "engine": self.engine, "strain": self.strain,
             "average_strain": self.average_strain, "target_rel_err": self.target_rel_err,
             "max_strain": self.max_strain}
        if self.transient != "fixed":  # keys of the fixed-transient runs already on disk unchanged
            d["transient"] = self.transient
        return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]

    def label(self) -> str:
        s = self.scene
        return (f"phi={s.phi:g} gamma_hat={s.gamma_hat:.3g} Bo*={s.bond:.3g} mu={s.mu:g} "
                f"N={s.n_particles} seed={s.seed}")


def _point_from_mapping(d: Mapping[str, Any], defaults_run: Mapping[str, Any],
                        defaults_scene: Mapping[str, Any], engine: str) -> SweepPoint:
    unknown = set(d) - _SCENE_FIELDS - set(RUN_KEYS)
    if unknown:
        raise ValueError(f"unknown sweep keys {sorted(unknown)}; Scene fields are "
                         f"{sorted(_SCENE_FIELDS)}, run settings {RUN_KEYS}")
    scene_kw = dict(defaults_scene)
    scene_kw.update({k: v for k, v in d.items() if k in _SCENE_FIELDS})
    if scene_kw.get("bond", 0) and scene_kw.get("cohesion", "none") == "none":
        scene_kw["cohesion"] = "vdw"
    run_kw = dict(defaults_run)
    run_kw.update({k: v for k, v in d.items() if k in RUN_KEYS})
    run_kw.setdefault("engine", engine)
    return SweepPoint(scene=Scene(**scene_kw), **run_kw)


def _check_replicas(n: Any, where: str) -> int:
    """``n`` as a Python int >= 1 (numpy integers accepted, as Scene's integer fields)."""
    what = "an integer >= 1 (independent seeds per point)"
    n = _check_int(f"{where}: replicas", n, what)
    if n < 1:
        raise ValueError(f"{where}: replicas must be {what}, got {n!r}")
    return n


def replicate(points: Sequence[SweepPoint], replicas: int) -> list[SweepPoint]:
    """Each point ``replicas`` times with seeds ``seed, seed + 1, ..., seed + replicas - 1``.

    Parameters
    ----------
    points : sequence of SweepPoint
    replicas : int
        Independent packings per point (>= 1; 1 returns the points unchanged).

    Returns
    -------
    list of SweepPoint
        Point by point, its replicas together.  Seeds that collide with another point of the
        same scene make :class:`Sweep` refuse the list (same key twice).

    Examples
    --------
    >>> pts = replicate(grid({"phi": [0.58, 0.60]}, gamma_hat=1e-3, seed=1), 3)
    >>> [(p.scene.phi, p.scene.seed) for p in pts]
    [(0.58, 1), (0.58, 2), (0.58, 3), (0.6, 1), (0.6, 2), (0.6, 3)]
    """
    replicas = _check_replicas(replicas, "replicate")
    return [dataclasses.replace(p, scene=p.scene.replace(seed=p.scene.seed + i))
            for p in points for i in range(replicas)]


def grid(axes: Mapping[str, Any] | None = None, *, run: Mapping[str, Any] | None = None,
         engine: str = "builtin", replicas: int = 1, **fixed: Any) -> list[SweepPoint]:
    """Cartesian product of scene (and run) settings.

    Parameters
    ----------
    axes : mapping, optional
        Name -> list of values (Scene fields or run settings); scalars are held fixed.
    run : mapping, optional
        Default run settings (strain, average_strain, target_rel_err, max_strain).
    engine : str
        DEM engine.
    replicas : int
        Seed replicas of every point (:func:`replicate`); default 1.
    **fixed
        Further fixed Scene fields or run settings.

    Examples
    --------
    >>> pts = grid({"phi": [0.55, 0.58], "gamma_hat": [1e-3, 1e-2]}, mu=0.1, n_particles=500)
    >>> len(pts)
    4
    """
    axes = dict(axes or {})
    axes.update(fixed)
    names = list(axes)
    values = [v if isinstance(v, (list, tuple)) else [v] for v in axes.values()]
    return replicate([_point_from_mapping(dict(zip(names, combo)), run or {}, {}, engine)
                      for combo in itertools.product(*values)], replicas)


@dataclass
class Sweep:
    """A named list of points and the CSV they go to.

    Attributes
    ----------
    name : str
        Recorded in every row.
    points : list of SweepPoint
    output : Path
        CSV file (``data/dem/<name>.csv``).
    checkpoint_dir : Path, optional
        Folder of per-scene checkpoints (default ``<output without .csv>.checkpoints``); it
        receives a ``.gitignore`` of ``*`` so checkpoints are never committed.
    """

    name: str
    points: list[SweepPoint]
    output: Path
    checkpoint_dir: Path | None = None

    def __post_init__(self) -> None:
        self.output = Path(self.output)
        if self.checkpoint_dir is None:
            self.checkpoint_dir = self.output.with_suffix(".checkpoints")
        self.checkpoint_dir = Path(self.checkpoint_dir)
        keys = [p.key for p in self.points]
        if len(set(keys)) != len(keys):
            dup = next(k for k in keys if keys.count(k) > 1)
            raise ValueError(f"sweep {self.name!r} lists the same scene twice (key {dup}); give "
                             "repeated runs different seeds")

    def checkpoint(self, point: SweepPoint) -> Path:
        return self.checkpoint_dir / f"{point.key}.npz"


def load_sweep(path: str | Path, *, output: str | Path | None = None) -> Sweep:
    """Read a sweep from a TOML file (format in the module docstring).

    ``output`` overrides the file's ``output``; a relative output is taken relative to the
    current directory (the repository root, where ``data/dem/`` lives).
    """
    path = Path(path)
    with path.open("rb") as fh:
        cfg = tomllib.load(fh)
    known = {"name", "output", "engine", "run", "scene", "grid", "points", "checkpoint_dir",
             "description", "replicas"}
    unknown = set(cfg) - known
    if unknown:
        raise ValueError(f"{path}: unknown top-level keys {sorted(unknown)}; valid: "
                         f"{sorted(known)}")
    name = cfg.get("name", path.stem)
    engine = cfg.get("engine", "builtin")
    run_defaults = cfg.get("run", {})
    bad = set(run_defaults) - set(RUN_KEYS)
    if bad:
        raise ValueError(f"{path}: [run] has unknown keys {sorted(bad)}; valid: {RUN_KEYS}")
    scene_defaults = cfg.get("scene", {})
    grids = cfg.get("grid", [])
    if isinstance(grids, dict):
        grids = [grids]
    n_rep = _check_replicas(cfg.get("replicas", 1), f"{path}")
    points: list[SweepPoint] = []
    for j, g in enumerate(grids):
        g = dict(g)
        n = _check_replicas(g.pop("replicas", n_rep), f"{path}: [[grid]] {j + 1}")
        names = list(g)
        vals = [v if isinstance(v, list) else [v] for v in g.values()]
        points += replicate([_point_from_mapping(dict(zip(names, combo)), run_defaults,
                                                 scene_defaults, engine)
                             for combo in itertools.product(*vals)], n)
    for j, d in enumerate(cfg.get("points", [])):
        d = dict(d)
        n = _check_replicas(d.pop("replicas", n_rep), f"{path}: [[points]] {j + 1}")
        points += replicate([_point_from_mapping(d, run_defaults, scene_defaults, engine)], n)
    if not points:
        raise ValueError(f"{path}: the sweep has no points (give [[grid]] or [[points]])")
    out = Path(output or cfg.get("output", f"data/dem/{name}.csv"))
    return Sweep(name=name, points=points, output=out,
                 checkpoint_dir=cfg.get("checkpoint_dir"))


# ---------------------------------------------------------------------------------------------
# one scene
# ---------------------------------------------------------------------------------------------

def default_runner(point: SweepPoint, checkpoint: Path | None, **kw: Any):
    """Run one point with :func:`cohesive_rheology.dem.run` (quiet, checkpointed)."""
    from .dem import run

    opts: dict[str, Any] = dict(progress=False, transient=point.transient)
    opts.update(kw)
    if point.engine == "builtin" and checkpoint is not None:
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


def _execute(point: SweepPoint, checkpoint: str | None, runner: Callable, sweep_name: str,
             runner_kw: Mapping[str, Any]) -> dict[str, Any]:
    """Run one point in a worker and return its CSV row (never raises for engine errors)."""
    from .dem.result import code_version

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
    if status == "ok" and ckpt is not None and ckpt.exists() and not runner_kw.get(
            "keep_checkpoint", False):
        ckpt.unlink()
    return row


# ---------------------------------------------------------------------------------------------
# the CSV
# ---------------------------------------------------------------------------------------------

def read_results(path: str | Path):
    """The rows of a sweep CSV as a pandas DataFrame (empty if the file does not exist)."""
    import pandas as pd

    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return pd.DataFrame(columns=list(PROVENANCE_COLUMNS))
    return pd.read_csv(path)


def _write_rows(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Rewrite the CSV atomically with the union of the columns (provenance first)."""
    import pandas as pd

    df = pd.DataFrame(list(rows))
    first = [c for c in PROVENANCE_COLUMNS if c in df]
    scene_cols = [c for c in (f.name for f in dataclasses.fields(Scene)) if c in df
                  and c not in first]
    rest = [c for c in df.columns if c not in first and c not in scene_cols]
    df = df[first + scene_cols + rest]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    df.to_csv(tmp, index=False)
    os.replace(tmp, path)


# ---------------------------------------------------------------------------------------------
# the sweep
# ---------------------------------------------------------------------------------------------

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
    """
    if workers is not None and workers < 0:
        raise ValueError(f"workers must be >= 0 or None, got {workers}")
    if order not in ("cheap-first", "as-given"):
        raise ValueError(f"order must be 'cheap-first' or 'as-given', got {order!r}")
    runner = runner or default_runner
    runner_kw = dict(runner_kw or {})
    t0 = time.perf_counter()
    existing = read_results(sweep.output)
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
        _write_rows(sweep.output, rows)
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
                futs = [client.submit(_execute, *a, pure=False) for a in args]
                pending = len(futs)
                for fut in dask_completed(futs):
                    pending -= 1
                    record(fut.result(), pending)
        elif workers == 0:
            for i, a in enumerate(args):
                record(_execute(*a), len(args) - i - 1)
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
    """Run ``_execute`` on a process pool, surviving workers that die (segfault, abort).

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
            with cf.ProcessPoolExecutor(max_workers=nw) as ex:
                futs = {ex.submit(_execute, *a): a for a in batch}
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
