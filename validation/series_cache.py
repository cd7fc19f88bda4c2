"""The sample-series cache of the DEM studies: one ``.npz`` per study in ``data/``.

A study that runs many replicas keeps each one's sample series (strain, stress) so that any
estimator can be re-applied to the same data later.  The file holds, per record ``key``, the
arrays ``<tag>__<name>`` (``tag`` = the key with ``/`` replaced by ``__``) and one JSON
``index`` of every record's other fields.  :func:`save` rewrites the file atomically
(temporary file + ``os.replace``) after each replica, so a killed study resumes with the
replicas it had; a record without its arrays (a failed run) keeps only its index entry.

Used by ``studies/dem_error_bars.py``, ``studies/dem_replica_pooling.py``,
``studies/dem_transient.py`` and ``bench/dem_speed_accuracy.py``; the scripts put this folder
on ``sys.path``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

__all__ = ["load", "save"]


def _tag(key: str) -> str:
    return key.replace("/", "__")


def load(path: Path, arrays: Mapping[str, str]) -> dict[str, dict[str, Any]]:
    """``{key: record}`` of the cache at ``path`` (``{}`` if there is none).

    Parameters
    ----------
    path : Path
        The ``.npz`` file.
    arrays : mapping
        Record field -> array name in the file (``{"strain": "strain", "stress": "stress"}``);
        the arrays come back as float64, under their field names.
    """
    if not Path(path).exists():
        return {}
    out: dict[str, dict[str, Any]] = {}
    with np.load(path, allow_pickle=False) as z:
        index = json.loads(str(z["index"]))
        for key, rec in index.items():
            rec = dict(rec)
            for field, name in arrays.items():
                stored = f"{_tag(key)}__{name}"
                if stored in z:
                    rec[field] = np.asarray(z[stored], dtype=float)
            out[key] = rec
    return out


def save(path: Path, cache: Mapping[str, Mapping[str, Any]],
         arrays: Mapping[str, tuple[str, Any]]) -> None:
    """Write ``cache`` to ``path`` atomically.

    Parameters
    ----------
    path : Path
        The ``.npz`` file (its folder is created).
    cache : mapping
        ``{key: record}``; the fields named in ``arrays`` are stored as arrays (a record may
        lack them), every other field goes to the JSON index.
    arrays : mapping
        Record field -> (array name in the file, dtype stored), e.g.
        ``{"stress": ("stress", np.float32)}``.
    """
    path = Path(path)
    stored: dict[str, np.ndarray] = {}
    index: dict[str, dict[str, Any]] = {}
    for key, rec in cache.items():
        for field, (name, dtype) in arrays.items():
            if field in rec:
                stored[f"{_tag(key)}__{name}"] = np.asarray(rec[field], dtype=dtype)
        index[key] = {k: v for k, v in rec.items() if k not in arrays}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, index=np.array(json.dumps(index)), **stored)
    os.replace(tmp, path)
