"""The ``--dry-run`` runner: result rows from the closures instead of a DEM simulation.

:func:`model_runner` has the runner signature of :func:`~cohesive_rheology.sweep.run_sweep`
(``runner(point, checkpoint, **kw)``) and returns a row shaped like
:meth:`~cohesive_rheology.dem.ShearResult.to_row`, so that a sweep file, the CSV it writes and
the calibration that reads it can be checked in seconds.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from ..closures import pressure, stress_ratio
from ..parameters import parameter_set
from .run import MODEL_ENGINE

__all__ = ["model_runner"]


def model_runner(point, checkpoint: Path | None, *, params: str = "hertz-vdw", mu: float = 0.1,
                 **_: Any) -> dict[str, Any]:
    """The closure's p, tau and eta at the point's state, as a result row.

    Parameters
    ----------
    point : SweepPoint
        State point; its friction ``scene.mu`` replaces the parameter set's.
    checkpoint : Path or None
        Not written; its existence is reported as ``extra_resumed_from_checkpoint``.
    params, mu : str, float
        Named parameter set of the values (a complete set; default Hertz + vdW, mu = 0.1).
    **_
        Further runner keywords (``checkpoint_every``, ...), ignored.

    Returns
    -------
    dict
        Scene fields, ``pressure``, ``shear_stress``, ``stress_ratio`` (Eqs. (10) and (13)-(19)
        of the set), 1 % errors, ``homogeneous=True``, ``engine="model"``.

    Examples
    --------
    >>> from cohesive_rheology.dem import Scene
    >>> from cohesive_rheology.sweep import SweepPoint
    >>> row = model_runner(SweepPoint(Scene(phi=0.58, gamma_hat=1e-3, mu=0.1)), None)
    >>> row["engine"], row["shear_stress"] == row["stress_ratio"] * row["pressure"]
    ('model', True)
    """
    s = point.scene
    resumed = checkpoint is not None and Path(checkpoint).exists()
    ps = dataclasses.replace(parameter_set(params, mu), mu=s.mu)
    p = float(pressure(s.phi, s.gamma_hat, s.bond, ps))
    eta = float(stress_ratio(s.phi, s.gamma_hat, s.bond, ps))
    row = dict(s.to_dict())
    row.update(pressure=p, pressure_err=0.01 * p, shear_stress=eta * p,
               shear_stress_err=0.01 * eta * p, stress_ratio=eta, stress_ratio_err=0.01 * eta,
               inertial_number=s.gamma_hat / math.sqrt(p), homogeneous=True,
               homogeneity_velocity=0.02, homogeneity_phi=0.01,
               steps=1000, strain=point.strain, wall_time=0.001, engine=MODEL_ENGINE,
               code_version="model", extra_max_overlap=0.001,
               extra_resumed_from_checkpoint=resumed)
    return row


#: :func:`~cohesive_rheology.sweep.run_sweep` keeps the CSV of a runner with this attribute
#: apart from DEM CSVs.
model_runner.dry_run = True  # type: ignore[attr-defined]
