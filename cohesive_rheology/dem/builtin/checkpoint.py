"""Checkpoints of the built-in engine: the full state, contact history and the samples so far.

A checkpoint is one ``.npz`` file: the arrays of :meth:`.state.DEMState.arrays`, the sample rows
(``sample_<key>``, one array per key) and a JSON ``meta`` entry (scene, format, code version,
wall times, the run settings, the largest overlap so far and a SHA-256 checksum of every
array).  It is written to a temporary file and renamed, so an interrupted write leaves the
previous checkpoint intact.  On load the checksum and the sample arrays' lengths are verified
and the run settings compared with the resuming run's (:func:`load_checkpoint`); checkpoints
written without them (before they were recorded) are read with a :class:`UserWarning` and
only the scene and the arrays' shapes are checked.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
import zipfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ...provenance import code_version
from ..scene import Scene
from .state import DEMState

__all__ = ["CHECKPOINT_FORMAT", "READABLE_CHECKPOINT_FORMATS", "load_checkpoint", "save_checkpoint",
           "CheckpointError", "RUN_SETTINGS", "array_checksum", "unreadable_reason"]

#: Run settings recorded in a checkpoint and compared on resume: a checkpoint written for one
#: run length, window, stop rule or engine is refused by a run that asks for another.
RUN_SETTINGS = ("engine", "strain", "average_strain", "target_rel_err", "max_strain",
                "transient")


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: unreadable, damaged (checksum), or written for another
    scene or other run settings.  The message names the file and the remedy."""


def array_checksum(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 over the names, dtypes, shapes and bytes of ``arrays`` (sorted by name).

    Examples
    --------
    >>> a = {"x": np.arange(3.0)}
    >>> array_checksum(a) == array_checksum({"x": np.arange(3.0)}) != array_checksum(
    ...     {"x": np.arange(2.0)})
    True
    """
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(f"{k}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()

#: Checkpoint layout written.  Format 3: the pairs in two lists, near (``nl_start``,
#: ``nl_j``, ``hist``) and far (``fl_start``, ``fl_j``, ``far_capacity``; see
#: :func:`.kernels.build_neighbor_list`).  Format 2: ``sf`` holds the :data:`.layout.N_SF`
#: entries, one pair list.  Format 1: one pair list, ``sf`` with the 6 entries or with the
#: first 5 (no step counter ``SF_STEP``).  Formats 1 and 2 are read: a 5-entry ``sf`` gets its
#: step counter (the number of shear steps done) appended; without vdW their single pair list
#: is the near list as it is (the far list is empty: such resumes stay bit-identical), with
#: vdW it is rebuilt into near and far lists at load (springs carried over, as at any list
#: build), so the resumed run continues with a list build at that point: the same physics, a
#: trajectory that differs from an uninterrupted one in round-off.  Every array of a
#: checkpoint is checked against the scene before the kernels see it
#: (:meth:`.state.DEMState.from_arrays`): a mismatched array would be indexed out of bounds by
#: the kernels, which are compiled without bounds checks.
CHECKPOINT_FORMAT = 3
READABLE_CHECKPOINT_FORMATS = (1, 2, 3)


def save_checkpoint(path: Path, state: DEMState, rows: list[dict[str, Any]],
                    meta: dict[str, Any]) -> None:
    """Write ``state``, the sample ``rows`` so far and ``meta`` (plus scene, format and code
    version) to ``path``, through a temporary file renamed at the end.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from cohesive_rheology.dem import Scene
    >>> from cohesive_rheology.dem.builtin import prepare
    >>> from cohesive_rheology.dem.builtin.checkpoint import load_checkpoint, save_checkpoint
    >>> sc = Scene(phi=0.55, gamma_hat=1e-2, n_particles=100, seed=1)
    >>> path = Path(tempfile.mkdtemp()) / "run.npz"
    >>> save_checkpoint(path, prepare(sc), [], {"wall_time": 0.0})
    >>> state, rows, meta = load_checkpoint(path, sc)
    >>> state.n, rows, meta["format"]
    (100, [], 3)
    """
    arrays = state.arrays()
    ser: dict[str, Any] = {}
    if rows:
        for key in rows[0]:
            ser["sample_" + key] = np.array([r[key] for r in rows])
    meta = dict(meta)
    meta["scene"] = state.scene.to_dict()
    meta["format"] = CHECKPOINT_FORMAT
    meta["code_version"] = code_version()
    meta["rng"] = "no random numbers are drawn after the seeded preparation (seed in scene)"
    meta["checksum"] = array_checksum({**arrays, **ser})
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays, **ser)
    os.replace(tmp, path)


def load_checkpoint(path: Path, scene: Scene, settings: Mapping[str, Any] | None = None
                    ) -> tuple[DEMState, list[dict[str, Any]], dict[str, Any]]:
    """The state, sample rows and metadata of the checkpoint ``path`` of ``scene``.

    Parameters
    ----------
    path : Path
    scene : Scene
        The scene of the resuming run.
    settings : mapping, optional
        The resuming run's :data:`RUN_SETTINGS`; each one the checkpoint records must be equal.

    Raises
    ------
    CheckpointError
        (a ``ValueError``) If the file cannot be read (truncated, not an npz archive, bad
        metadata), has an unreadable format, fails its checksum, holds sample arrays of unequal
        lengths, belongs to another scene or to other run settings (both values named), or holds
        arrays that do not fit the scene (:meth:`.state.DEMState.from_arrays`); the message
        names the file and says to delete it or pass ``resume=False``.  An example is in
        :func:`save_checkpoint`.

    Warns
    -----
    UserWarning
        The checkpoint records no run settings or checksum (written before they were recorded):
        it is resumed with the scene and the arrays' shapes checked only.
    """
    try:
        return _load(path, scene, settings)
    except CheckpointError:
        raise
    except (OSError, EOFError, KeyError, zipfile.BadZipFile, ValueError) as exc:
        raise CheckpointError(
            f"checkpoint {path} is unreadable ({unreadable_reason(exc)}); delete it (the run "
            "starts afresh) or pass resume=False") from exc


def unreadable_reason(exc: BaseException) -> str:
    """What an exception of reading a checkpoint means, in a few words (never numpy's advice
    to unpickle a file that is not an npz archive)."""
    if isinstance(exc, json.JSONDecodeError):
        return "its metadata is not valid JSON"
    if isinstance(exc, KeyError):
        return f"no entry {exc}"
    if isinstance(exc, (zipfile.BadZipFile, EOFError)) or "pickle" in str(exc):
        return "not a complete npz archive: truncated or another kind of file"
    return f"{type(exc).__name__}: {str(exc)[:200]}"


def _load(path: Path, scene: Scene, settings: Mapping[str, Any] | None):
    fix = "delete it or pass resume=False"
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        if "checksum" in meta and meta.get("format") == CHECKPOINT_FORMAT:
            got = array_checksum({k: z[k] for k in z.files if k != "meta"})
            if got != meta["checksum"]:
                raise CheckpointError(f"checkpoint {path} fails its checksum (arrays damaged or "
                                      f"edited); {fix}")
        recorded = meta.get("settings")
        if recorded is None or "checksum" not in meta:
            warnings.warn(f"checkpoint {path} records no run settings or checksum (an older "
                          "checkpoint): resuming with the scene and array shapes checked only",
                          UserWarning, stacklevel=4)
        if recorded is not None and settings is not None:
            for k in RUN_SETTINGS:
                if k in recorded and k in settings and recorded[k] != settings[k]:
                    raise CheckpointError(
                        f"checkpoint {path} was written by a run with {k}={recorded[k]!r}; this "
                        f"run asks for {k}={settings[k]!r}; {fix}")
        lengths = {k: z[k].shape[0] for k in z.files if k.startswith("sample_")}
        if len(set(lengths.values())) > 1:
            raise CheckpointError(f"checkpoint {path} holds sample arrays of unequal lengths "
                                  f"{lengths}; {fix}")
        if meta.get("format") not in READABLE_CHECKPOINT_FORMATS:
            raise CheckpointError(f"checkpoint {path} has format {meta.get('format')}, expected one of "
                             f"{READABLE_CHECKPOINT_FORMATS}; delete it or pass resume=False")
        if Scene.from_dict(meta["scene"]) != scene:
            raise CheckpointError(
                f"checkpoint {path} belongs to another scene ({meta['scene']}); delete it or pass resume=False"
            )
        state = DEMState.from_arrays(scene, z, source=f"checkpoint {path}",
                                     far_list_required=meta["format"] >= 3)
        keys = [k for k in z.files if k.startswith("sample_")]
        rows: list[dict[str, Any]] = []
        if keys:
            nrow = z[keys[0]].shape[0]
            data = {k[7:]: z[k] for k in keys}
            rows = [{k: (v[i] if v.ndim > 1 else float(v[i])) for k, v in data.items()} for i in range(nrow)]
    return state, rows, meta

