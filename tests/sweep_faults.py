"""Fault injection for the sweep tests: the closure runner of the dry run, made to fail the
way a real campaign does.

:func:`faulty_runner` wraps :func:`cohesive_rheology.sweep.model_runner` with a hang after
writing a half-way checkpoint (a run killed mid-scene), an engine error (blow-up),
inhomogeneous shear and a call log; :func:`crashing_runner` kills its worker process.  Both are
module-level functions, so worker processes can unpickle them (this folder is on ``sys.path``
under pytest; a subprocess has to put it there).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from cohesive_rheology.sweep import check_checkpoint, model_runner

__all__ = ["faulty_runner", "crashing_runner", "write_checkpoint", "checkpoint_pid"]


def write_checkpoint(path: Path) -> None:
    """A half-way checkpoint in the built-in engine's container format (npz with ``meta``),
    recording the PID of the process that writes it."""
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, meta=np.array(json.dumps({"pid": os.getpid()})), x=np.zeros(3))
    os.replace(tmp, path)


def checkpoint_pid(path: Path) -> int:
    """The PID recorded by :func:`write_checkpoint`."""
    with np.load(path, allow_pickle=False) as z:
        return int(json.loads(str(z["meta"]))["pid"])


def faulty_runner(point, checkpoint: Path | None, *, hang_seed: int | None = None,
                  hang_seconds: float = 300.0, fail_seed: int | None = None,
                  inhomogeneous_seed: int | None = None, calls_dir: str | None = None,
                  **kw: Any) -> dict[str, Any]:
    """:func:`model_runner`'s row as if from the point's DEM engine, with failures injected
    for chosen seeds.

    Parameters
    ----------
    point : SweepPoint
    checkpoint : Path or None
        A file written half-way (as the real engine does); its presence means "resume".
    hang_seed : int, optional
        For this seed, and only when no checkpoint exists yet, write the checkpoint (an npz
        holding the worker's PID, :func:`write_checkpoint`) and then sleep ``hang_seconds``
        (the test kills the process meanwhile).  An existing checkpoint is read first
        (:func:`~cohesive_rheology.sweep.check_checkpoint`), so a corrupt one fails the scene.
    fail_seed : int, optional
        For this seed raise FloatingPointError (a blow-up).
    inhomogeneous_seed : int, optional
        For this seed report ``homogeneous=False`` (Appendix A).
    calls_dir : str, optional
        Folder in which every call leaves an empty file ``<key>.<ns>`` (to count calls).
    **kw
        Passed to :func:`model_runner`.
    """
    s = point.scene
    if calls_dir is not None:
        Path(calls_dir).mkdir(parents=True, exist_ok=True)
        (Path(calls_dir) / f"{point.key}.{time.time_ns()}").touch()
    resumed = checkpoint is not None and Path(checkpoint).exists()
    if resumed:
        check_checkpoint(Path(checkpoint))     # as the built-in engine's runner does
    if hang_seed is not None and s.seed == hang_seed and not resumed:
        if checkpoint is None:
            raise ValueError("hang_seed needs a checkpoint path")
        write_checkpoint(Path(checkpoint))
        time.sleep(hang_seconds)
    if fail_seed is not None and s.seed == fail_seed:
        raise FloatingPointError("non-finite forces (simulated blow-up)")
    row = model_runner(point, checkpoint, **kw)
    row["engine"] = point.engine        # it stands in for the DEM, not for a dry run
    if inhomogeneous_seed is not None and s.seed == inhomogeneous_seed:
        row.update(homogeneous=False, homogeneity_velocity=0.2)
    return row


def crashing_runner(point, checkpoint, *, crash_seed: int = 0, **kw):
    """:func:`faulty_runner`, except that the worker process dies (``os._exit``, as after a
    segfault or abort in the engine) for ``crash_seed``."""
    if point.scene.seed == crash_seed:
        os._exit(134)
    return faulty_runner(point, checkpoint, **kw)
