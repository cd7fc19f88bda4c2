"""Reference DEM: homogeneous simple shear of frictional, cohesive spheres (Sec. II of the paper).

A production run (minutes; a fast example is in :func:`run`)::

    from cohesive_rheology.dem import Scene, run
    res = run(Scene(phi=0.58, gamma_hat=1e-3, mu=0.1, contact="hookean", cohesion="vdw",
                    bond=5e-4, n_particles=2000, seed=1), strain=4.0, average_strain=2.0)
    res.pressure, res.pressure_err, res.stress_ratio, res.homogeneous

Two engines share :class:`Scene` and :class:`ShearResult`: the built-in numba engine
(``engine="builtin"``, :mod:`cohesive_rheology.dem.builtin`) and LAMMPS
(``engine="lammps"``, :mod:`cohesive_rheology.dem.lammps`, needs the ``lammps`` extra).
Their results are assembled and averaged alike: :mod:`.result` (:class:`ShearResult`),
:mod:`.statistics` (block averages), :mod:`.stationarity` (drift test, window, stop rule),
:mod:`.replicas` (pooling independent runs).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..checks import check_real
from .replicas import PooledResult, pool_replicas
from .result import ShearResult, result_from_samples
from .scene import DEFAULT_MAX_STEPS, Scene, check_run_cost, check_run_lengths
from .stationarity import choose_window, drift_test
from .statistics import BlockAverage, block_average, ratio_average

__all__ = [
    "Scene",
    "ShearResult",
    "run",
    "block_average",
    "ratio_average",
    "result_from_samples",
    "BlockAverage",
    "drift_test",
    "choose_window",
    "pool_replicas",
    "PooledResult",
    "ENGINES",
]

ENGINES = ("builtin", "lammps")


def run(
    scene: Scene,
    strain: float,
    average_strain: float,
    engine: str = "builtin",
    target_rel_err: float | None = None,
    *,
    max_strain: float | None = None,
    progress: bool = True,
    checkpoint: str | Path | None = None,
    checkpoint_every: float = 300.0,
    resume: bool = True,
    ranks: int = 1,
    transient: str = "fixed",
    max_steps: float | None = DEFAULT_MAX_STEPS,
    **kw: Any,
) -> ShearResult:
    """Shear ``scene`` to ``strain`` and average the last ``average_strain``.

    Parameters
    ----------
    scene : Scene
        State point and model.
    strain : float
        Total shear strain ``gdot t`` to run (> 0).
    average_strain : float
        Strain at the end of the run over which averages are taken, ``0 < average_strain <= strain``;
        the first ``strain - average_strain`` is the transient.
    engine : {"builtin", "lammps"}
        Simulation engine.
    target_rel_err : float, optional
        Stop as soon as the relative standard errors of p and tau are both below this value, after
        at least ``strain`` has been run; continue up to ``max_strain`` otherwise.  The transient
        ``strain - average_strain`` is always discarded.
    max_strain : float, optional
        Upper bound on the strain with ``target_rel_err`` or ``transient="auto"`` (default
        ``4 * strain``).
    progress : bool
        Show a tqdm progress bar (False: quiet, for batch use).
    checkpoint : path, optional
        File for periodic checkpoints (builtin engine); an existing checkpoint of the same scene
        is resumed when ``resume`` is True.
    checkpoint_every : float
        Seconds of wall time between checkpoints.
    resume : bool
        Resume from ``checkpoint`` if it exists.
    ranks : int
        MPI ranks (LAMMPS engine only).
    transient : {"fixed", "auto"}
        ``"fixed"`` (default): the transient is ``strain - average_strain``.  ``"auto"``: that
        is the minimum; when the window drifts (Geweke test, ``ShearResult.stationary``) its
        start moves to the MSER truncation point, and the run goes on past ``strain``, up to
        ``max_strain``, until the window is stationary (see
        :func:`cohesive_rheology.dem.stationarity.choose_window`).  Either way every result reports
        the test (``stationary``, ``drift_pressure``, ``drift_pressure_z``, ...).
    max_steps : float or None
        Refuse, before any work, a run whose largest strain (``strain``, or ``max_strain`` /
        ``4 * strain`` of an open-ended run) takes more time steps than this (default
        :data:`~cohesive_rheology.dem.scene.DEFAULT_MAX_STEPS`, 1e8); None accepts any length.
    **kw
        Engine-specific options, passed through: builtin ``skin`` (Verlet skin, d),
        ``sample_every`` (steps per sample), ``acc_every`` (stress accumulated every n-th step),
        ``n_samples_target`` (see :func:`cohesive_rheology.dem.builtin.run_builtin`); LAMMPS
        see :func:`cohesive_rheology.dem.lammps.run_lammps`.

    Returns
    -------
    ShearResult

    Examples
    --------
    A tiny run (100 particles, 0.1 strain: about 300 steps):

    >>> from cohesive_rheology.dem import Scene, run
    >>> res = run(Scene(phi=0.55, gamma_hat=1e-2, n_particles=100, seed=1), strain=0.1,
    ...           average_strain=0.05, progress=False)
    >>> res.engine, res.steps, res.n_samples
    ('builtin', 310, 4)
    >>> bool(res.pressure > 0 and 0 < res.stress_ratio < 1)
    True
    """
    strain, average_strain = check_run_lengths(scene, strain, average_strain)
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if target_rel_err is not None:
        target_rel_err = check_real("target_rel_err", target_rel_err)
        if not target_rel_err > 0:
            raise ValueError(f"target_rel_err must be > 0 or None, got {target_rel_err}")
    if max_strain is not None:
        max_strain = check_real("max_strain", max_strain)
        if max_strain < strain:
            raise ValueError(f"max_strain must be >= strain={strain}, got {max_strain}")
    open_ended = target_rel_err is not None or transient == "auto"
    limit = (max_strain if max_strain is not None else 4.0 * strain) if open_ended else strain
    check_run_cost(scene, limit, max_steps)
    if engine == "lammps":
        from .lammps.backend import run_lammps

        return run_lammps(
            scene,
            strain=strain,
            average_strain=average_strain,
            ranks=ranks,
            target_rel_err=target_rel_err,
            max_strain=max_strain,
            progress=progress,
            transient=transient,
            **kw,
        )
    from .builtin.loop import run_builtin

    return run_builtin(
        scene,
        strain=strain,
        average_strain=average_strain,
        target_rel_err=target_rel_err,
        max_strain=max_strain,
        progress=progress,
        checkpoint=checkpoint,
        checkpoint_every=checkpoint_every,
        resume=resume,
        transient=transient,
        **kw,
    )
