"""Checkpoints of the built-in engine: the full state, contact history and the samples so far.

A checkpoint is one ``.npz`` file: the arrays of :meth:`.state.DEMState.arrays`, the sample rows
(``sample_<key>``, one array per key) and a JSON ``meta`` entry (scene, format, code version,
wall times).  It is written to a temporary file and renamed, so an interrupted write leaves the
previous checkpoint intact.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ...provenance import code_version
from ..scene import Scene
from .state import DEMState

__all__ = ["CHECKPOINT_FORMAT", "READABLE_CHECKPOINT_FORMATS", "load_checkpoint", "save_checkpoint"]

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
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays, **ser)
    os.replace(tmp, path)


def load_checkpoint(path: Path, scene: Scene
                    ) -> tuple[DEMState, list[dict[str, Any]], dict[str, Any]]:
    """The state, sample rows and metadata of the checkpoint ``path`` of ``scene``.

    Raises
    ------
    ValueError
        If the file has an unreadable format, belongs to another scene, or holds arrays that do
        not fit the scene (:meth:`.state.DEMState.from_arrays`); the message says to delete it
        or pass ``resume=False``.  An example is in :func:`save_checkpoint`.
    """
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        if meta.get("format") not in READABLE_CHECKPOINT_FORMATS:
            raise ValueError(f"checkpoint {path} has format {meta.get('format')}, expected one of "
                             f"{READABLE_CHECKPOINT_FORMATS}; delete it or pass resume=False")
        if Scene.from_dict(meta["scene"]) != scene:
            raise ValueError(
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

