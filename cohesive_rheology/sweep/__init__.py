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
(``docs/validation/dem.md``), so several replicas are the honest error of a point.

:func:`run_sweep` runs the points that the output CSV does not yet hold, on local cores
(``concurrent.futures.ProcessPoolExecutor``) or on a Dask cluster (``scheduler="tcp://..."``,
needs the ``dask`` extra).  Only the parent process writes the CSV: after each scene it rewrites
the whole file atomically (temporary file + ``os.replace``), so a kill at any moment leaves a
valid CSV; while it runs it holds an exclusive lock on the CSV (:func:`output_lock`), so a
second sweep writing the same file is refused, naming the holder.  A dry run
(:func:`model_runner`, engine ``"model"``) and a DEM sweep never share a CSV: either refuses a
file holding the other's rows.  Pool workers end when the sweep process dies, and a checkpoint
is deleted only after its row is in the CSV, so a killed sweep resumes every unfinished scene.
A rerun skips every scene whose key is in the CSV (``retry_failed=True`` reruns the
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

from .dryrun import model_runner
from .run import (BLOWUP_OVERLAP, MODEL_ENGINE, CorruptCheckpointError, SweepReport,
                  check_checkpoint, classify, default_runner, run_point, run_sweep)
from .spec import RUN_KEYS, Sweep, SweepPoint, grid, load_sweep, replicate
from .store import (PROVENANCE_COLUMNS, OutputLockedError, campaign_cost, output_lock,
                    read_results, write_results)

__all__ = [
    "SweepPoint",
    "Sweep",
    "grid",
    "replicate",
    "load_sweep",
    "RUN_KEYS",
    "run_sweep",
    "run_point",
    "SweepReport",
    "default_runner",
    "classify",
    "BLOWUP_OVERLAP",
    "read_results",
    "write_results",
    "campaign_cost",
    "PROVENANCE_COLUMNS",
    "model_runner",
    "MODEL_ENGINE",
    "CorruptCheckpointError",
    "check_checkpoint",
    "OutputLockedError",
    "output_lock",
]
