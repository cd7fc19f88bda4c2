"""A fast stand-in for the DEM engine: rows from the closures, for dry runs and sweep tests.

:func:`model_runner` has the runner signature of :func:`cohesive_rheology.sweep.run_sweep`
(``runner(point, checkpoint, **kw)``) and returns a row shaped like
:meth:`~cohesive_rheology.dem.ShearResult.to_row`, computed from a parameter set instead of a
simulation.  It can simulate the failures a real campaign meets, so that resuming and failure
recording can be tested in milliseconds: a hang after writing a half-way checkpoint (a run
killed mid-scene), an engine error (blow-up), and inhomogeneous shear.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

__all__ = ["model_runner", "crashing_runner"]


def model_runner(point, checkpoint: Path | None, *, params: str = "hertz-vdw", mu: float = 0.1,
                 hang_seed: int | None = None, hang_seconds: float = 300.0,
                 fail_seed: int | None = None, inhomogeneous_seed: int | None = None,
                 calls_dir: str | None = None, **_: Any) -> dict[str, Any]:
    """Return the closure's p, tau, eta at the point's state as a result row.

    Parameters
    ----------
    point : SweepPoint
    checkpoint : Path or None
        A file written half-way (as the real engine does); its presence means "resume".
    params, mu : str, float
        Named parameter set used for the values (a complete set; the default is Hertz + vdW,
        mu = 0.1, the only complete set of the transcribed paper).
    hang_seed : int, optional
        For this seed, and only when no checkpoint exists yet, write the checkpoint and then
        sleep ``hang_seconds`` (a test kills the process meanwhile).
    fail_seed : int, optional
        For this seed raise FloatingPointError (a blow-up).
    inhomogeneous_seed : int, optional
        For this seed report ``homogeneous=False`` (Appendix A).
    calls_dir : str, optional
        Folder in which every call leaves an empty file ``<key>.<ns>`` (to count calls).
    """
    import cohesive_rheology as cr

    s = point.scene
    if calls_dir is not None:
        Path(calls_dir).mkdir(parents=True, exist_ok=True)
        (Path(calls_dir) / f"{point.key}.{time.time_ns()}").touch()
    resumed = checkpoint is not None and Path(checkpoint).exists()
    if hang_seed is not None and s.seed == hang_seed and not resumed:
        if checkpoint is None:
            raise ValueError("hang_seed needs a checkpoint path")
        Path(checkpoint).write_text("half-way\n")
        time.sleep(hang_seconds)
    if fail_seed is not None and s.seed == fail_seed:
        raise FloatingPointError("non-finite forces (simulated blow-up)")
    ps = cr.parameter_set(params, mu)
    ps = dataclasses.replace(ps, mu=s.mu)
    p = float(cr.pressure(s.phi, s.gamma_hat, s.bond, ps))
    eta = float(cr.stress_ratio(s.phi, s.gamma_hat, s.bond, ps))
    homog = not (inhomogeneous_seed is not None and s.seed == inhomogeneous_seed)
    row = dict(s.to_dict())
    row.update(pressure=p, pressure_err=0.01 * p, shear_stress=eta * p,
               shear_stress_err=0.01 * eta * p, stress_ratio=eta, stress_ratio_err=0.01 * eta,
               inertial_number=s.gamma_hat / math.sqrt(p), homogeneous=homog,
               homogeneity_velocity=0.02 if homog else 0.2, homogeneity_phi=0.01,
               steps=1000, strain=point.strain, wall_time=0.001, engine="model",
               code_version="model", extra_max_overlap=0.001,
               extra_resumed_from_checkpoint=resumed)
    return row


def crashing_runner(point, checkpoint, *, crash_seed: int = 0, **kw):
    """:func:`model_runner`, except that the worker process dies (``os._exit``, as after a
    segfault or abort in the engine) for ``crash_seed``."""
    import os

    if point.scene.seed == crash_seed:
        os._exit(134)
    return model_runner(point, checkpoint, **kw)
