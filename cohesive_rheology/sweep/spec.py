"""Sweep specifications: :class:`SweepPoint`, :class:`Sweep`, grids, seed replicas, TOML files.

The TOML format is described in :mod:`cohesive_rheology.sweep`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..checks import check_int
from ..dem import ENGINES, Scene
from ..dem.stationarity import TRANSIENT_MODES

__all__ = ["SweepPoint", "Sweep", "grid", "replicate", "load_sweep", "RUN_KEYS"]

#: Run settings a point may carry (the rest of its keys are Scene fields).
RUN_KEYS = ("strain", "average_strain", "target_rel_err", "max_strain", "engine", "transient")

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
    try:
        return SweepPoint(scene=Scene(**scene_kw), **run_kw)
    except TypeError as exc:  # a missing field or a value of the wrong type (e.g. a string)
        raise ValueError(f"{exc} (point {dict(d)})") from None


def _check_replicas(n: Any, where: str) -> int:
    """``n`` as a Python int >= 1 (numpy integers accepted, as Scene's integer fields)."""
    what = "an integer >= 1 (independent seeds per point)"
    n = check_int(f"{where}: replicas", n, what)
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
    """Read a sweep from a TOML file (format in :mod:`cohesive_rheology.sweep`).

    ``output`` overrides the file's ``output``; a relative output is taken relative to the
    current directory (the repository root, where ``data/dem/`` lives).
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            cfg = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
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
    try:
        points = _points(path, grids, cfg, run_defaults, scene_defaults, engine, n_rep)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}" if str(path) not in str(exc) else str(exc)) from None
    if not points:
        raise ValueError(f"{path}: the sweep has no points (give [[grid]] or [[points]])")
    out = Path(output or cfg.get("output", f"data/dem/{name}.csv"))
    return Sweep(name=name, points=points, output=out,
                 checkpoint_dir=cfg.get("checkpoint_dir"))


def _points(path, grids, cfg, run_defaults, scene_defaults, engine, n_rep) -> list[SweepPoint]:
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
    return points

