r"""The DEM dataset of a calibration: loading, the usable rows, the weights and the regime shares.

A dataset is one or more sweep CSVs (``data/dem/*.csv``, rows of
:meth:`cohesive_rheology.dem.ShearResult.to_row` plus sweep columns) read into one pandas
DataFrame.  :func:`good_points` keeps the rows a fit may use; :func:`regime_shares` says how
much of each point's pressure each regime term of Eq. (10) carries, which is how the steps
select their points.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Iterable

import numpy as np

from .. import closures as cl
from ..parameters import ParameterSet
from ..provenance import error_estimator

__all__ = ["load_dataset", "good_points", "log_pressure_sigma", "reference_set",
           "regime_shares", "with_error_estimators"]


def load_dataset(paths: str | Path | Iterable[str | Path]):
    """Read one or more sweep CSVs (``data/dem/*.csv``) into one pandas DataFrame.

    A column ``source_file`` records where each row came from.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from cohesive_rheology.calibration import load_dataset
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "a.csv").write_text("phi,gamma_hat,pressure\\n0.58,0.001,0.002\\n")
    >>> df = load_dataset([d / "a.csv"])
    >>> len(df), df["source_file"].iloc[0].endswith("a.csv")
    (1, True)
    """
    import pandas as pd

    if isinstance(paths, (str, Path)):
        paths = [paths]
    frames = []
    for p in paths:
        df = pd.read_csv(p)
        df["source_file"] = str(p)
        frames.append(df)
    if not frames:
        raise ValueError("load_dataset: no files given")
    return pd.concat(frames, ignore_index=True)


def with_error_estimators(df, *, on_unknown: str = "warn"):
    """The dataset with a column ``error_estimator``: which blocking estimator made each row's
    errors, from its ``code_version`` (:func:`cohesive_rheology.provenance.error_estimator`).

    The seed-to-seed table holds, per estimator, what a run's error misses
    (:func:`~cohesive_rheology.calibration.seed_scatter`).

    Parameters
    ----------
    df : pandas.DataFrame
        Rows with a ``code_version`` column.
    on_unknown : {"warn", "raise", "ignore"}
        A version whose commit cannot be checked (no commit in it, no git, commit unknown to
        the repository): taken as "current" with a warning, ValueError, or taken as "current"
        silently.

    Examples
    --------
    >>> import pandas as pd
    >>> from cohesive_rheology.calibration import with_error_estimators
    >>> df = pd.DataFrame({"code_version": ["0.1.0"]})      # a release: no commit to check
    >>> list(with_error_estimators(df, on_unknown="ignore")["error_estimator"])
    ['current']
    """
    if "code_version" not in df:
        raise ValueError("dataset has no column 'code_version'; expected ShearResult.to_row() "
                         "rows")
    out = df.copy()
    out["error_estimator"] = [error_estimator(v, on_unknown=on_unknown)
                              for v in out["code_version"].astype(str)]
    return out


def good_points(df, *, mu: float | None = None, contact: str | None = None,
                cohesion: str | None = None, n_particles: int | None = None):
    """Rows usable in a fit: DEM rows (never a dry run's engine ``"model"``), status ok,
    homogeneous, finite positive p with finite error; of
    rows that repeat one scene, seed and engine (one initial packing; with the same code one
    trajectory run to different lengths, e.g. a fixed-transient run and its
    ``transient = "auto"`` rerun) the longest.

    Parameters
    ----------
    df : pandas.DataFrame
        Rows of :meth:`cohesive_rheology.dem.ShearResult.to_row` plus sweep columns.
    mu, contact, cohesion : optional
        Keep only this friction coefficient / contact law / cohesion model (cohesion ``"none"``
        rows are always kept: they are the Bo* = 0 points of every cohesion model).
    n_particles : int, optional
        Keep only runs with this many particles (phi_c shifts with the system size, so a fit
        should not mix sizes).

    Returns
    -------
    pandas.DataFrame
        The usable rows (index preserved), with ``attrs["excluded"]`` a dict reason -> count.

    Examples
    --------
    >>> import pandas as pd
    >>> from cohesive_rheology.calibration import good_points
    >>> df = pd.DataFrame({"phi": [0.58, 0.58, 0.60], "gamma_hat": [1e-3, 1e-3, 1e-3],
    ...                    "pressure": [2e-3, 2e-3, -1.0], "status": ["ok", "failed", "ok"]})
    >>> g = good_points(df)
    >>> list(g.index), sorted(g.attrs["excluded"].values())
    ([0], [1, 1])
    """
    import pandas as pd

    d = df.copy()
    keep = pd.Series(True, index=d.index)
    excluded: dict[str, int] = {}

    def drop(mask, reason):
        nonlocal keep
        n = int((keep & mask).sum())
        if n:
            excluded[reason] = excluded.get(reason, 0) + n
        keep = keep & ~mask

    if "engine" in d:
        drop(d["engine"].astype(str) == "model",
             "dry-run row (engine 'model': closure values, not DEM data)")
    if "status" in d:
        drop(d["status"].astype(str) != "ok",
             "status not ok (failed, inhomogeneous or nonstationary run)")
    if "homogeneous" in d:
        h = d["homogeneous"].astype(str).str.lower()
        drop(h.isin(["false", "0", "0.0"]), "inhomogeneous shear (Appendix A)")
    for col in ("phi", "gamma_hat", "pressure"):
        if col not in d:
            raise ValueError(f"dataset has no column {col!r}; expected ShearResult.to_row() rows")
    p = pd.to_numeric(d["pressure"], errors="coerce")
    drop(~(np.isfinite(p) & (p > 0)), "pressure not finite and positive")
    if "pressure_err" in d:
        pe = pd.to_numeric(d["pressure_err"], errors="coerce")
        drop(~np.isfinite(pe), "pressure error not finite")
    if mu is not None and "mu" in d:
        drop(~np.isclose(d["mu"].astype(float), mu), f"mu != {mu}")
    if contact is not None and "contact" in d:
        drop(d["contact"].astype(str) != contact, f"contact != {contact}")
    if cohesion is not None and "cohesion" in d:
        c = d["cohesion"].astype(str)
        drop(~c.isin([cohesion, "none"]), f"cohesion not in ({cohesion}, none)")
    if n_particles is not None and "n_particles" in d:
        drop(d["n_particles"].astype(int) != int(n_particles), f"n_particles != {n_particles}")
    if "bond" not in d:
        d["bond"] = 0.0
    drop(_shorter_repeats(d[keep]).reindex(d.index, fill_value=False),
         "same scene, seed and engine as a longer run (one trajectory: the longer supersedes)")
    out = d[keep].copy()
    out.attrs["excluded"] = excluded
    return out


def _shorter_repeats(d):
    """Mask of the rows that repeat the scene, seed and engine of a longer row (largest
    ``strain``; the last one on a tie).  Such rows start from the same packing, and with the
    same code the deterministic engine makes them one trajectory run to different lengths (e.g.
    a fixed-transient run and its ``transient = "auto"`` rerun, or a scene run in two sweeps):
    not independent runs, so pooling them as seed replicas would be wrong
    (:func:`~cohesive_rheology.calibration.pool_seed_replicas` refuses them)."""
    import pandas as pd

    from ..dem import Scene

    cols = [f.name for f in dataclasses.fields(Scene) if f.name in d]
    if "engine" in d:
        cols.append("engine")
    mask = pd.Series(False, index=d.index)
    if "seed" not in d or len(d) < 2:
        return mask
    order = (pd.to_numeric(d["strain"], errors="coerce").fillna(-np.inf) if "strain" in d
             else pd.Series(0.0, index=d.index))
    key = d[cols].astype(str).agg("|".join, axis=1)
    pos = pd.Series(np.arange(len(d)), index=d.index)
    best = pd.DataFrame({"key": key, "o": order, "pos": pos}).sort_values(
        ["o", "pos"]).groupby("key").tail(1).index
    mask[:] = True
    mask[best] = False
    return mask


def log_pressure_sigma(df, rel_floor: float) -> np.ndarray:
    """Standard error of log p of every row, the weights of the pressure fits are its inverse:
    ``sqrt((pressure_err / p)^2 + rel_floor^2)`` (no error column: ``rel_floor``).

    Examples
    --------
    >>> import pandas as pd
    >>> from cohesive_rheology.calibration import log_pressure_sigma
    >>> df = pd.DataFrame({"pressure": [0.01], "pressure_err": [3e-4]})
    >>> round(float(log_pressure_sigma(df, 0.04)[0]), 6)
    0.05
    """
    p = df["pressure"].to_numpy(float)
    pe = df["pressure_err"].to_numpy(float) if "pressure_err" in df else np.zeros_like(p)
    return np.sqrt((pe / p) ** 2 + rel_floor ** 2)


def reference_set(ps: ParameterSet, **override) -> ParameterSet:
    """The set that classifies points: ``ps`` with a missing alpha_coh2 counted as 0 and the
    given overrides.  A missing alpha_coh2 only lowers the cohesive share, so the rule is
    conservative.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import reference_set
    >>> reference_set(cr.parameter_set("hookean-vdw", 0.1).published()).alpha_coh2
    0.0
    """
    values = {}
    if ps.alpha_coh2 is None:
        values["alpha_coh2"] = 0.0
    values.update(override)
    return dataclasses.replace(ps, **values) if values else ps


def regime_shares(phi, gamma_hat, bond, params: ParameterSet) -> dict[str, np.ndarray]:
    r"""Share of each regime term in the blended pressure of Eq. (10) at each point.

    The share of a term t is the elasticity :math:`\partial \ln p / \partial \ln t` of the
    blended pressure p (:func:`cohesive_rheology.closures.pressure`), with the terms of
    Eqs. (7)-(9), (11), (12) (:func:`~cohesive_rheology.closures.p_quasistatic`,
    :func:`~cohesive_rheology.closures.p_intermediate`,
    :func:`~cohesive_rheology.closures.p_inertial`,
    :func:`~cohesive_rheology.closures.p_cohesive_1`,
    :func:`~cohesive_rheology.closures.p_cohesive_2`).  Above phi_c (additive blend) it is
    t / p.  Below phi_c (harmonic blend of the branches a = p_inert + p_coh,1 and
    b = p_int + p_coh,2) branch a carries p / a = b / (a + b), branch b the rest, split within a
    branch in proportion to its terms.  The shares lie in [0, 1] and sum to 1 at every point;
    :func:`cohesive_rheology.closures.regime` is the largest one.

    Returns
    -------
    dict
        Arrays ``quasistatic``, ``inertial``, ``intermediate``, ``cohesive_1``, ``cohesive_2``.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import regime_shares
    >>> ps = cr.parameter_set("hookean-vdw", 0.1)
    >>> s = regime_shares([0.55, 0.63], [1e-3, 1e-5], [0.0, 0.0], ps)
    >>> bool(s["inertial"][0] > 0.9), bool(s["quasistatic"][1] > 0.9)
    (True, True)
    >>> float(sum(v[0] for v in s.values()))
    1.0
    """
    p = np.asarray(cl.pressure(phi, gamma_hat, bond, params), dtype=float)   # validates
    phi, g, b = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (phi, gamma_hat,
                                                                         bond)))
    above = phi >= params.phi_c
    below = ~above
    zero = np.zeros(phi.shape)
    p_int = cl.p_intermediate(g, params.eps, params.chi, params.alpha_int)
    p_qs = np.where(above, cl.p_quasistatic(phi, params.phi_c, params.eps, params.alpha_qs), 0.0)
    p_coh2 = (cl.p_cohesive_2(b, params.eps, params.chi, params.alpha_coh2)
              if np.any(b > 0) else zero)
    with np.errstate(divide="ignore", invalid="ignore"):
        p_inert = (np.where(below, cl.p_inertial(phi, g, params.phi_c, params.chi,
                                                 params.alpha_inert), np.inf)
                   if np.any(below) else np.full(phi.shape, np.inf))
        p_coh1 = (np.where(below, cl.p_cohesive_1(phi, b, params.phi_c, params.phi_a,
                                                  params.alpha_coh1), 0.0)
                  if np.any((b > 0) & below) else zero)
        br_a = p_inert + p_coh1
        br_b = p_int + p_coh2
        wa = np.where(np.isinf(br_a), 0.0, np.where(br_a > 0, p / br_a, 1.0))
        wb = 1.0 - wa
        fa_inert = np.where(np.isinf(br_a), 1.0, np.where(br_a > 0, p_inert / br_a, 0.0))
        fb_int = np.where(br_b > 0, p_int / br_b, 1.0)
        out = {
            "quasistatic": np.where(above, p_qs / p, 0.0),
            "intermediate": np.where(above, p_int / p, wb * fb_int),
            "cohesive_2": np.where(above, p_coh2 / p, wb * (1.0 - fb_int)),
            "inertial": np.where(above, 0.0, wa * fa_inert),
            "cohesive_1": np.where(above, 0.0, wa * (1.0 - fa_inert)),
        }
    return {k: np.nan_to_num(v, nan=0.0) for k, v in out.items()}
