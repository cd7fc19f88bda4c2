r"""Honest errors for the fits: seed-to-seed scatter and seed-replica pooling.

One run's blocking error sees only the time fluctuations of its own packing; packings of the
same state differ by a further seed-to-seed part.  Before the steps,
:func:`~cohesive_rheology.calibration.calibrate` calls :func:`replica_errors`, which

* pools the good runs that differ only in ``seed`` (every :class:`~cohesive_rheology.dem.Scene`
  field but the seed equal, same engine) into one point with
  :func:`~cohesive_rheology.dem.pool_replicas` (:func:`pool_seed_replicas`): the mean of the
  replicas, and as its error the standard error from their scatter, ``std(ddof=1)/sqrt(M)``,
  which contains the seed-to-seed part.  Below ``min_scatter_replicas`` replicas the scatter
  error, with M - 1 degrees of freedom, is too noisy to weight a fit (points whose replicas
  happen to agree get too much weight and the fit errors come out too small); there the error
  is the larger of it and the model error ``sqrt(mean(e_i^2) + (s x)^2) / sqrt(M)``;
* adds to the error of a point with a single run the measured seed-to-seed relative standard
  deviation ``s`` of its regime in quadrature (:func:`seed_scatter`): ``pressure_err ->
  sqrt(pressure_err^2 + (s_p p)^2)`` and ``stress_ratio_err -> sqrt(e^2 + (s_eta eta)^2)``, so
  that the log-p weight is ``1 / sqrt((e_p/p)^2 + s_p^2 + rel_floor^2)``.

The values ``s`` come from :data:`SEED_SCATTER_FILE` (written by :func:`write_seed_scatter`
from seed replicas), per contact law, cohesion model, regime (the arg-max regime of Eq. 10
under the reference set, :func:`cohesive_rheology.closures.regime`) and error estimator
(:data:`ERROR_ESTIMATORS`).  Measured results (how large ``s`` is, how well the pooled errors
cover) are in ``docs/validation/dem.md`` and ``docs/calibration.md``.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .. import closures as cl
from ..parameters import ParameterSet
from .dataset import reference_set

__all__ = ["SEED_SCATTER_FILE", "SEED_REGIMES", "ERROR_ESTIMATORS", "load_seed_scatter",
           "seed_scatter", "row_as_replica", "pool_seed_replicas", "replica_errors",
           "rel_sd_error", "seed_table_row", "write_seed_scatter"]

#: Measured seed-to-seed relative standard deviations (one row per contact law, cohesion model,
#: regime, quantity and measured state), written by :func:`write_seed_scatter`.
SEED_SCATTER_FILE = Path(__file__).resolve().parents[1] / "data" / "seed_scatter.csv"

#: Regimes of :func:`cohesive_rheology.closures.regime` a point is classified into.
SEED_REGIMES = ("quasistatic", "intermediate", "inertial", "cohesive")

_SEED_COLUMNS = ("contact", "cohesion", "regime", "quantity", "rel_var")


def load_seed_scatter(path: str | Path | None = None):
    """The seed-to-seed table (default :data:`SEED_SCATTER_FILE`) as a pandas DataFrame.

    Columns (at least): ``contact``, ``cohesion`` ("none" for the noncohesive regimes),
    ``regime`` (one of :data:`SEED_REGIMES`), ``quantity`` ("pressure", "shear_stress",
    "stress_ratio"), ``rel_var`` (unbiased seed-to-seed variance of one run over mean^2, may be
    negative by chance), ``rel_sd`` = sqrt(max(rel_var, 0)), ``rel_sd_err``, ``status``
    ("measured" or "assumed: ...") and the provenance of the measurement.

    Examples
    --------
    >>> from cohesive_rheology.calibration import load_seed_scatter, SEED_REGIMES
    >>> t = load_seed_scatter()
    >>> set(t["regime"]) <= set(SEED_REGIMES), sorted(set(t["errors"]))
    (True, ['current', 'v0'])
    """
    import pandas as pd

    path = Path(path) if path is not None else SEED_SCATTER_FILE
    if not path.exists():
        raise FileNotFoundError(f"seed-to-seed table {path} not found (written by "
                                "write_seed_scatter); pass seed_error=None to "
                                "fit without it")
    t = pd.read_csv(path)
    missing = [c for c in _SEED_COLUMNS if c not in t]
    if missing:
        raise ValueError(f"seed-to-seed table {path} lacks columns {missing}")
    bad = sorted(set(t["regime"]) - set(SEED_REGIMES))
    if bad:
        raise ValueError(f"seed-to-seed table {path}: unknown regimes {bad}; valid: "
                         f"{SEED_REGIMES}")
    return t


#: Error estimators a table row may refer to (column ``errors``): ``current`` -- the blocking
#: estimator since :data:`cohesive_rheology.provenance.ESTIMATOR_COMMIT` (a model fit of the
#: blocking curve for short series); ``v0`` -- the one before it, whose errors of
#: campaign-length runs fall short (``docs/validation/dem.md``).  A dataset column
#: ``error_estimator`` says which made each row's errors
#: (:func:`~cohesive_rheology.calibration.with_error_estimators`).
ERROR_ESTIMATORS = ("current", "v0")


def _table_rel_sd(t) -> dict[tuple[str, str, str, str, str], tuple[float, float]]:
    """(errors, contact, cohesion, regime, quantity) -> (rel_var, N rel_var): the seed-to-seed
    variances of the states measured for one key averaged (unbiased), as they are and times the
    number of particles of their runs, ``<N_t s_t^2>`` (states of different N_t may share a key:
    each is brought to the common constant of s^2 = c / N before the average).  ``N rel_var`` is
    nan for a key any of whose states lacks ``n_particles`` (or without the column): such an
    entry is never scaled.

    Raises
    ------
    ValueError
        A table ``n_particles`` that is given but not > 0.
    """
    import pandas as pd

    if "errors" not in t:
        t = t.assign(errors="current")
    rv = t["rel_var"].astype(float)
    if "n_particles" in t:
        nt = t["n_particles"].astype(float)
        bad = nt[nt.notna() & ~(nt > 0)]
        if len(bad):
            raise ValueError(f"seed-to-seed table: n_particles must be > 0 (or empty), got "
                             f"{sorted(set(bad))}")
    else:
        nt = pd.Series(math.nan, index=t.index)
    keys = ["errors", "contact", "cohesion", "regime", "quantity"]
    g = t.assign(rel_var=rv, n_rel_var=rv * nt, _no_n=nt.isna()).groupby(keys)
    mean = g[["rel_var", "n_rel_var"]].mean()
    no_n = g["_no_n"].any()
    return {tuple(str(x) for x in k): (float(v["rel_var"]),
                                       math.nan if no_n[k] else float(v["n_rel_var"]))
            for k, v in mean.iterrows()}


def _regimes(df, ref: ParameterSet) -> np.ndarray:
    """Arg-max regime of Eq. (10) of every row under ``ref`` (a missing alpha_coh2 counts 0,
    a missing alpha_inert as Table I's illegible value is replaced by 0.02)."""
    r = reference_set(ref)
    if r.alpha_inert is None:
        r = dataclasses.replace(r, alpha_inert=0.02)
    return np.asarray(cl.regime(df["phi"].to_numpy(float), df["gamma_hat"].to_numpy(float),
                                df["bond"].to_numpy(float), r), dtype=str)


def seed_scatter(df, ref: ParameterSet, seed_error: Any = "measured", *,
                 scale_with_n: bool = True):
    """Seed-to-seed relative standard deviations of p and eta for every row.

    Parameters
    ----------
    df : pandas.DataFrame
        Rows with phi, gamma_hat, bond, contact, cohesion.
    ref : ParameterSet
        Reference set that classifies the regime (:func:`cohesive_rheology.closures.regime`).
    seed_error : "measured", path, mapping or None
        "measured": :data:`SEED_SCATTER_FILE`; a path: a table of the same format; a mapping
        ``{regime: (s_p, s_eta)}`` (relative, e.g. 0.011 for 1.1 %) for every regime of
        :data:`SEED_REGIMES`; None: zeros.
    scale_with_n : bool
        For a table: scale the variance of ``current``-estimator entries to the row's number of
        particles, ``s^2(N) = <N_t s_t^2> / N`` (default True).  The seed-to-seed part is a
        fluctuation of the whole packing, so its variance falls as 1/N (the measurement is in
        ``docs/calibration.md``).  ``v0`` entries hold the old estimator's deficit as well,
        whose dependence on N is not modelled: they are never scaled (at N > N_t this errs on
        the large side for the seed part).  ``<N_t s_t^2>`` averages the table's states of one
        entry, each times its own N_t.  Rows without ``n_particles`` (column absent or nan), and
        table entries any of whose states lacks it, are not scaled.

    Returns
    -------
    regime, s_p, s_eta : ndarray
        The regime of each row and the relative seed-to-seed sd of p and of eta.  Table lookup:
        (errors, contact, cohesion, regime), cohesion "none" outside the cohesive regime, errors
        the row's ``error_estimator`` ("current" if the column is absent; see
        :data:`ERROR_ESTIMATORS`: for "v0" rows the table holds what such errors miss in all,
        the estimator's deficit and the seed part); missing entries fall back to the Hookean
        ones of the same cohesion, then to Hookean + vdW.

    Raises
    ------
    ValueError
        A mapping without an entry for a regime present, a negative value, a table without
        any entry for a regime present, or an ``n_particles`` (row or table) that is not > 0.

    Examples
    --------
    >>> import pandas as pd, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import seed_scatter
    >>> df = pd.DataFrame({"phi": [0.55, 0.63], "gamma_hat": [1e-2, 1e-5], "bond": [0.0, 0.0]})
    >>> reg, s_p, s_eta = seed_scatter(df, cr.parameter_set("hookean-vdw", 0.1),
    ...                                {r: (0.01, 0.02) for r in ("quasistatic", "intermediate",
    ...                                                           "inertial", "cohesive")})
    >>> reg.tolist(), s_p.tolist()
    (['inertial', 'quasistatic'], [0.01, 0.01])
    """
    n = len(df)
    reg = _regimes(df, ref) if n else np.array([], dtype=str)
    if seed_error is None:
        return reg, np.zeros(n), np.zeros(n)
    if isinstance(seed_error, Mapping):
        out_p, out_e = np.zeros(n), np.zeros(n)
        for i, r in enumerate(reg):
            r = str(r)
            if r not in seed_error:
                raise ValueError(f"seed_error mapping has no entry for regime {r!r}; give "
                                 f"(s_p, s_eta) for each of {SEED_REGIMES}")
            sp, se = (float(v) for v in seed_error[r])
            if sp < 0 or se < 0:
                raise ValueError(f"seed_error[{r!r}] must be >= 0, got {seed_error[r]!r}")
            out_p[i], out_e[i] = sp, se
        return reg, out_p, out_e
    table = _table_rel_sd(load_seed_scatter(None if seed_error == "measured" else seed_error))
    est = (df["error_estimator"].astype(str).to_numpy() if "error_estimator" in df
           else np.full(n, "current"))
    bad = sorted(set(est) - set(ERROR_ESTIMATORS))
    if bad:
        raise ValueError(f"error_estimator column has unknown values {bad}; valid: "
                         f"{ERROR_ESTIMATORS}")
    contact = df["contact"].astype(str).to_numpy() if "contact" in df else np.full(n, "hookean")
    cohesion = (df["cohesion"].astype(str).to_numpy() if "cohesion" in df
                else np.full(n, "none"))
    n_row = (df["n_particles"].to_numpy(float) if "n_particles" in df
             else np.full(n, math.nan))
    bad_n = sorted(set(n_row[np.isfinite(n_row) & ~(n_row > 0)]))
    if bad_n:
        raise ValueError(f"n_particles must be > 0 (or missing), got {bad_n}")
    out_p, out_e = np.zeros(n), np.zeros(n)
    for i in range(n):
        r = str(reg[i])
        coh = cohesion[i] if r == "cohesive" else "none"
        if coh == "none" and r == "cohesive":
            coh = "vdw"
        vals = []
        for q in ("pressure", "stress_ratio"):
            v = None
            for c, h in ((contact[i], coh), ("hookean", coh), ("hookean", "vdw")):
                v = table.get((est[i], c, h, r, q))
                if v is not None:
                    break
            if v is None:
                raise ValueError(f"seed-to-seed table has no entry for regime {r!r}, "
                                 f"quantity {q!r} ({contact[i]}, {coh}, errors {est[i]})")
            var, n_var = v
            if (scale_with_n and est[i] == "current" and math.isfinite(n_var)
                    and n_row[i] > 0):
                var = n_var / n_row[i]
            vals.append(math.sqrt(max(var, 0.0)))
        out_p[i], out_e[i] = vals
    return reg, out_p, out_e


def _scene_columns() -> tuple[str, ...]:
    """Scene columns that must agree for runs to be pooled: every Scene field but the seed."""
    from ..dem import Scene

    return tuple(f.name for f in dataclasses.fields(Scene) if f.name != "seed")


def _row_scene(row: Mapping[str, Any]):
    from ..dem import Scene

    kw: dict[str, Any] = {}
    for f in dataclasses.fields(Scene):
        if f.name not in row:
            continue
        v = row[f.name]
        if f.name in ("n_particles", "seed"):
            kw[f.name] = int(v)
        elif isinstance(f.default, str):
            kw[f.name] = str(v)
        else:
            kw[f.name] = float(v)
    return Scene(**kw)


def _row_stress(row: Mapping[str, Any], suffix: str = "") -> np.ndarray:
    st = np.full((3, 3), np.nan)
    for i, a in enumerate("xyz"):
        for j, b in enumerate("xyz"):
            k = f"sigma_{a}{b}{suffix}" if i <= j else f"sigma_{b}{a}{suffix}"
            if k in row:
                st[i, j] = float(row[k])
    return st


def row_as_replica(row: Mapping[str, Any]):
    """A ShearResult-like record of one sweep row (:meth:`ShearResult.to_row` columns), for
    :func:`~cohesive_rheology.dem.pool_replicas`.

    ``homogeneous`` is False where the row says so (bool or its CSV text, as
    :func:`~cohesive_rheology.calibration.good_points` reads it), else None, so
    ``pool_replicas(..., on_bad="exclude")`` keeps banded runs out.

    Examples
    --------
    >>> from cohesive_rheology.calibration import row_as_replica
    >>> from cohesive_rheology.dem import pool_replicas
    >>> rows = [dict(phi=0.6, gamma_hat=1e-3, seed=s, engine="builtin", pressure=p,
    ...              pressure_err=1e-5, shear_stress=0.3 * p, shear_stress_err=1e-5,
    ...              stress_ratio=0.3, stress_ratio_err=0.01) for s, p in ((1, 1e-3), (2, 1.2e-3))]
    >>> pooled = pool_replicas([row_as_replica(r) for r in rows])
    >>> round(pooled.pressure.mean, 6), pooled.n_replicas
    (0.0011, 2)
    """
    from types import SimpleNamespace

    def f(k):
        v = row.get(k, math.nan)
        try:
            return float(v)
        except (TypeError, ValueError):
            return math.nan

    return SimpleNamespace(
        scene=_row_scene(row), engine=str(row.get("engine", "")),
        code_version=str(row.get("code_version", "")),
        homogeneous=(False if str(row.get("homogeneous")).lower() in ("false", "0", "0.0")
                     else None),
        **{k: f(k) for k in ("pressure", "pressure_err", "shear_stress", "shear_stress_err",
                             "stress_ratio", "stress_ratio_err", "coordination",
                             "coordination_err")},
        stress=_row_stress(row), stress_err=_row_stress(row, "_err"))


def _single_run_columns(d) -> None:
    """Add, in place, the replica columns of rows that stand for one run each: n_replicas 1,
    seeds and pooled_index their own, the run's errors as ``*_err_run``."""
    d["n_replicas"] = 1
    d["seeds"] = d["seed"].astype(int).astype(str) if "seed" in d else ""
    d["pooled_index"] = [str(i) for i in d.index]
    d["pressure_err_run"] = d["pressure_err"].astype(float)
    d["stress_ratio_err_run"] = (d["stress_ratio_err"].astype(float) if "stress_ratio_err" in d
                                 else np.nan)


def pool_seed_replicas(df, *, min_scatter_replicas: int = 8, s_p=None, s_eta=None):
    """Merge the rows that differ only in ``seed`` into one pooled row each.

    Rows are grouped by every :class:`~cohesive_rheology.dem.Scene` field but ``seed`` and by
    ``engine`` (runs of different length of one scene pool:
    :func:`~cohesive_rheology.dem.pool_replicas` notes that mean and scatter error stay right).
    A group of M >= 2 becomes one row (index: its first row's) with the replica means of p,
    tau, eta, Z, I and the stress tensor, and as errors the scatter standard errors
    ``std(ddof=1) / sqrt(M)``; with M < ``min_scatter_replicas`` the larger of that and
    ``sqrt(mean(e_i^2) + (s x)^2) / sqrt(M)`` (``s``: ``s_p`` or ``s_eta`` of the group, 0 if
    not given).  Single rows are kept unchanged.

    Parameters
    ----------
    df : pandas.DataFrame
        Good rows (:func:`~cohesive_rheology.calibration.good_points`).
    min_scatter_replicas : int
        Replicas from which the scatter alone is the error (>= 2).
    s_p, s_eta : array-like, optional
        Seed-to-seed relative sd of p and eta per row of ``df`` (for the small-M rule).

    Returns
    -------
    pandas.DataFrame
        Columns added: ``n_replicas``, ``seeds`` ("1,2,3"), ``pooled_index`` (the index labels
        of the merged rows, "i;j;k"), ``pressure_err_run``, ``stress_ratio_err_run`` (the runs'
        own rms error / sqrt(M) for pooled rows).

    Raises
    ------
    ValueError
        Repeated index labels, two rows of a group with the same seed (the same packing
        twice: not independent), or a group that :func:`~cohesive_rheology.dem.pool_replicas`
        refuses (the message names the rows).

    Examples
    --------
    >>> import pandas as pd
    >>> from cohesive_rheology.calibration import pool_seed_replicas
    >>> df = pd.DataFrame({"phi": [0.6, 0.6, 0.58], "gamma_hat": [1e-3] * 3, "seed": [1, 2, 1],
    ...                    "pressure": [1e-3, 1.2e-3, 8e-4], "pressure_err": [1e-5] * 3,
    ...                    "shear_stress": [3e-4, 3.6e-4, 2.4e-4], "shear_stress_err": [1e-6] * 3,
    ...                    "stress_ratio": [0.3] * 3, "stress_ratio_err": [0.01] * 3})
    >>> out = pool_seed_replicas(df)
    >>> list(out["n_replicas"]), list(out["seeds"])
    ([2, 1], ['1,2', '1'])
    """
    import pandas as pd

    from ..dem import pool_replicas

    if isinstance(min_scatter_replicas, bool) or not isinstance(min_scatter_replicas, int) \
            or min_scatter_replicas < 2:
        raise ValueError(f"min_scatter_replicas must be an integer >= 2, got "
                         f"{min_scatter_replicas!r}")
    if not df.index.is_unique:
        dup = sorted(set(df.index[df.index.duplicated()]), key=str)[:5]
        raise ValueError(f"pool_seed_replicas: the row labels must be unique (they name the "
                         f"pooled rows), got repeated labels {dup}; pass "
                         "df.reset_index(drop=True) (load_dataset's frames are unique)")
    d = df.copy()
    n = len(d)
    sp = np.zeros(n) if s_p is None else np.asarray(s_p, dtype=float)
    se = np.zeros(n) if s_eta is None else np.asarray(s_eta, dtype=float)
    if sp.shape != (n,) or se.shape != (n,):
        raise ValueError(f"s_p and s_eta need one value per row ({n})")
    d["_s_p"], d["_s_eta"] = sp, se
    _single_run_columns(d)
    cols = [c for c in _scene_columns() if c in d] + (["engine"] if "engine" in d else [])
    if not n or "seed" not in d:
        return d.drop(columns=["_s_p", "_s_eta"])
    keyframe = d[cols].astype(str)
    groups = keyframe.groupby(cols, sort=False).groups
    out_rows = []
    drop = []
    for idx in groups.values():
        idx = list(idx)
        if len(idx) < 2:
            continue
        sub = d.loc[idx]
        seeds = sub["seed"].astype(int).tolist()
        if len(set(seeds)) != len(seeds):
            dup = sorted({s for s in seeds if seeds.count(s) > 1})
            raise ValueError(
                f"rows {idx} are the same scene with repeated seed(s) {dup}: the same packing "
                "twice, not independent replicas; drop the duplicate rows (e.g. a scene run in "
                "two sweeps) before calibrating")
        recs = sub.to_dict("records")
        try:
            pooled = pool_replicas([row_as_replica(r) for r in recs])
        except ValueError as exc:
            raise ValueError(f"rows {idx} cannot be pooled: {exc}") from exc
        m = pooled.n_replicas
        row = dict(recs[0])
        for q in ("pressure", "shear_stress", "stress_ratio", "coordination"):
            pq = pooled[q]
            row[q] = pq.mean
            row[q + "_err"] = pq.sem
        for q, s_rel in (("pressure", float(sub["_s_p"].mean())),
                         ("stress_ratio", float(sub["_s_eta"].mean()))):
            pq = pooled[q]
            row[q + "_err_run"] = pq.within_sem
            if m < min_scatter_replicas:
                model = math.sqrt(pq.within_err ** 2 + (s_rel * pq.mean) ** 2) / math.sqrt(m)
                row[q + "_err"] = max(pq.sem, model)
        for i, a in enumerate("xyz"):
            for j, b in enumerate("xyz"):
                if i <= j and f"sigma_{a}{b}" in row:
                    row[f"sigma_{a}{b}"] = float(pooled.stress[i, j])
                    row[f"sigma_{a}{b}_err"] = float(pooled.stress_err[i, j])
        for c in ("inertial_number", "strain", "average_strain", "z2", "z_ext", "z_com",
                  "mean_overlap", "granular_temperature", "wall_time", "cpu_time", "steps"):
            if c in sub:
                v = pd.to_numeric(sub[c], errors="coerce")
                row[c] = float(v.mean()) if c not in ("wall_time", "cpu_time", "steps") \
                    else float(v.sum())
        row["n_replicas"] = m
        row["seeds"] = ",".join(str(s) for s in seeds)
        row["pooled_index"] = ";".join(str(i) for i in idx)
        if "source_file" in sub:
            row["source_file"] = " + ".join(sorted(set(sub["source_file"].astype(str))))
        out_rows.append((idx[0], row))
        drop += idx
    if not out_rows:
        return d.drop(columns=["_s_p", "_s_eta"])
    keep = d.drop(index=drop)
    pooled_df = pd.DataFrame([r for _, r in out_rows], index=[i for i, _ in out_rows])
    res = pd.concat([keep, pooled_df[d.columns]])
    res = res.loc[[i for i in d.index if i in res.index]]
    res.attrs = dict(df.attrs)
    return res.drop(columns=["_s_p", "_s_eta"])


def replica_errors(df, ref: ParameterSet, *, pool_seeds: bool = True,
                   seed_error: Any = "measured", min_scatter_replicas: int = 8,
                   seed_scale_with_n: bool = True):
    """Honest errors for the fits: pool seed replicas, add the seed-to-seed part to single runs.

    Parameters
    ----------
    df : pandas.DataFrame
        Good rows (:func:`~cohesive_rheology.calibration.good_points`).
    ref : ParameterSet
        Reference set that classifies each row's regime for the seed-to-seed table.
    pool_seeds : bool
        Merge rows that differ only in the seed (:func:`pool_seed_replicas`).
    seed_error : "measured", path, mapping or None
        Seed-to-seed relative sd added in quadrature to the errors of single runs
        (:func:`seed_scatter`); None: off.
    min_scatter_replicas : int
        See :func:`pool_seed_replicas`.
    seed_scale_with_n : bool
        Scale the table's seed-to-seed variance to each row's number of particles (1/N;
        ``scale_with_n`` of :func:`seed_scatter`).

    Returns
    -------
    pandas.DataFrame
        Rows ready for the steps, with ``pressure_err`` and ``stress_ratio_err`` the errors the
        weights use, the runs' own in ``pressure_err_run`` and ``stress_ratio_err_run``, and
        ``n_replicas``, ``seeds``, ``pooled_index``, ``seed_regime``, ``seed_rel_p``,
        ``seed_rel_eta``.  ``attrs["pooled"]`` lists the merged groups.

    Examples
    --------
    >>> import pandas as pd, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import replica_errors
    >>> df = pd.DataFrame({"phi": [0.63], "gamma_hat": [1e-5], "bond": [0.0], "seed": [1],
    ...                    "pressure": [2e-3], "pressure_err": [0.0]})
    >>> out = replica_errors(df, cr.parameter_set("hookean-vdw", 0.1),
    ...                      seed_error={r: (0.01, 0.0) for r in ("quasistatic", "intermediate",
    ...                                                           "inertial", "cohesive")})
    >>> float(out["pressure_err"].iloc[0]), out["seed_regime"].iloc[0]
    (2e-05, 'quasistatic')
    """
    d = df.copy()
    if len(d) and "bond" not in d:
        d["bond"] = 0.0
    reg, sp, se = seed_scatter(d, ref, seed_error, scale_with_n=seed_scale_with_n)
    if pool_seeds:
        d = pool_seed_replicas(d, min_scatter_replicas=min_scatter_replicas, s_p=sp, s_eta=se)
        pos = {lab: k for k, lab in enumerate(df.index)}
        take = [pos[i] for i in d.index]
        reg, sp, se = reg[take], sp[take], se[take]
    else:
        _single_run_columns(d)
    d["seed_regime"] = reg
    d["seed_rel_p"] = sp
    d["seed_rel_eta"] = se
    single = d["n_replicas"].to_numpy(int) == 1
    p = d["pressure"].to_numpy(float)
    pe = d["pressure_err"].to_numpy(float)
    d["pressure_err"] = np.where(single, np.sqrt(pe ** 2 + (sp * p) ** 2), pe)
    if "stress_ratio" in d and "stress_ratio_err" in d:
        eta = d["stress_ratio"].to_numpy(float)
        ee = d["stress_ratio_err"].to_numpy(float)
        d["stress_ratio_err"] = np.where(single & np.isfinite(ee),
                                         np.sqrt(ee ** 2 + (se * eta) ** 2), ee)
    d.attrs = dict(df.attrs)
    d.attrs["pooled"] = [{"index": r["pooled_index"], "seeds": r["seeds"],
                          "n_replicas": int(r["n_replicas"])}
                         for _, r in d[d["n_replicas"] > 1].iterrows()]
    return d


def rel_sd_error(pooled: Mapping[str, Any]) -> float:
    """Standard error of the relative seed-to-seed sd ``excess_rel`` of pooled replica
    statistics: from the variance error, or for an unresolved (zero) excess the one-sigma upper
    value sqrt(excess_var_err) / abs(mean).

    Examples
    --------
    >>> from cohesive_rheology.calibration import rel_sd_error
    >>> rel_sd_error(dict(mean=2.0, excess=0.04, excess_var_err=0.0008))
    0.005
    >>> rel_sd_error(dict(mean=2.0, excess=0.0, excess_var_err=0.0004))
    0.01
    """
    if pooled["excess"] > 0:
        return pooled["excess_var_err"] / (2 * pooled["excess"] * abs(pooled["mean"]))
    return math.sqrt(pooled["excess_var_err"]) / abs(pooled["mean"])


def seed_table_row(pooled: Mapping[str, Any], *, contact: str, cohesion: str, regime: str,
                   quantity: str, state: str, scene: Mapping[str, Any], errors: str = "current",
                   **provenance: Any) -> dict[str, Any]:
    """One row of the seed-to-seed table from the replica statistics of one state.

    Parameters
    ----------
    pooled : mapping
        :meth:`cohesive_rheology.dem.replicas.PooledQuantity.to_dict` of the quantity over the
        replicas of the state (``mean``, ``excess_var_raw``, ``excess_var_err``, ``excess``,
        ``excess_rel``, ``ratio``, ``ratio_err``, ``n_replicas``).
    contact, cohesion, regime, quantity : str
        The table keys (``regime`` one of :data:`SEED_REGIMES`; cohesion "none" outside the
        cohesive regime; quantity "pressure", "shear_stress" or "stress_ratio").
    state : str
        Name of the measured state.
    scene : mapping
        Its scene (:meth:`~cohesive_rheology.dem.Scene.to_dict`).
    errors : str
        The estimator whose errors the scatter is compared with (:data:`ERROR_ESTIMATORS`).
    **provenance
        ``run_length``, ``status``, ``source``, ``code_version``.

    Returns
    -------
    dict
        ``rel_var`` = excess variance / mean^2 (unbiased, may be negative), ``rel_sd`` =
        sqrt(max(excess, 0)) / abs(mean), their errors (for an unresolved, zero excess the error
        of ``rel_sd`` is the one-sigma upper value sqrt(excess_var_err) / abs(mean)), ``ratio`` =
        scatter / own error, formatted as in the file.

    Examples
    --------
    >>> from cohesive_rheology.calibration import seed_table_row
    >>> a = dict(mean=2.0, excess_var_raw=0.0016, excess_var_err=0.0008, excess=0.04,
    ...          excess_rel=0.02, ratio=1.3, ratio_err=0.2, n_replicas=24)
    >>> r = seed_table_row(a, contact="hookean", cohesion="none", regime="quasistatic",
    ...                    quantity="pressure", state="qs", scene=dict(phi=0.64, gamma_hat=1e-3,
    ...                    bond=0.0, mu=0.1, n_particles=500))
    >>> r["rel_var"], r["rel_sd"], r["rel_sd_err"]
    ('0.0004', '0.02', '0.005')
    """
    if regime not in SEED_REGIMES:
        raise ValueError(f"regime must be one of {SEED_REGIMES}, got {regime!r}")
    if errors not in ERROR_ESTIMATORS:
        raise ValueError(f"errors must be one of {ERROR_ESTIMATORS}, got {errors!r}")
    mean = pooled["mean"]
    row = {"contact": contact, "cohesion": cohesion, "regime": regime, "quantity": quantity,
           "rel_var": f"{pooled['excess_var_raw'] / mean ** 2:.4g}",
           "rel_var_err": f"{pooled['excess_var_err'] / mean ** 2:.3g}",
           "rel_sd": f"{pooled['excess_rel']:.4g}", "rel_sd_err": f"{rel_sd_error(pooled):.3g}",
           "ratio": f"{pooled['ratio']:.3f}", "ratio_err": f"{pooled['ratio_err']:.3f}",
           "n_replicas": pooled["n_replicas"], "state": state, "phi": scene["phi"],
           "gamma_hat": scene["gamma_hat"], "bond": scene["bond"], "mu": scene["mu"],
           "n_particles": scene["n_particles"]}
    row.update(provenance)
    row["errors"] = errors
    return row


def write_seed_scatter(rows: Sequence[Mapping[str, Any]], path: str | Path | None = None, *,
                       intermediate_from: str | None = "quasistatic") -> list[dict[str, Any]]:
    """Write the seed-to-seed table (default :data:`SEED_SCATTER_FILE`) from measured rows.

    Parameters
    ----------
    rows : sequence of mapping
        :func:`seed_table_row` rows.
    path : path, optional
        Output CSV (default :data:`SEED_SCATTER_FILE`, the table the calibration reads).
    intermediate_from : str or None
        The intermediate regime is not measured: the rows of the state of this name are
        copied as its entries, with status "assumed: equal to the quasistatic state (not
        measured)".  None: no copy.

    Returns
    -------
    list of dict
        The rows written.

    Raises
    ------
    ValueError
        No rows, or a row without the columns :func:`load_seed_scatter` needs.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from cohesive_rheology.calibration import (load_seed_scatter, seed_table_row,
    ...                                            write_seed_scatter)
    >>> a = dict(mean=2.0, excess_var_raw=0.0016, excess_var_err=0.0008, excess=0.04,
    ...          excess_rel=0.02, ratio=1.3, ratio_err=0.2, n_replicas=24)
    >>> sc = dict(phi=0.64, gamma_hat=1e-3, bond=0.0, mu=0.1, n_particles=500)
    >>> r = seed_table_row(a, contact="hookean", cohesion="none", regime="quasistatic",
    ...                    quantity="pressure", state="quasistatic", scene=sc,
    ...                    run_length="strain 12", status="measured", source="test",
    ...                    code_version="0")
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "seed.csv"
    >>> len(write_seed_scatter([r], out))
    2
    >>> sorted(load_seed_scatter(out)["regime"])
    ['intermediate', 'quasistatic']
    """
    import csv

    rows = [dict(r) for r in rows]
    if not rows:
        raise ValueError("write_seed_scatter: no rows")
    missing = sorted({c for r in rows for c in _SEED_COLUMNS if c not in r})
    if missing:
        raise ValueError(f"write_seed_scatter: rows lack columns {missing}")
    if intermediate_from is not None:
        rows += [{**r, "regime": "intermediate",
                  "status": "assumed: equal to the quasistatic state (not measured)"}
                 for r in rows if r.get("state") == intermediate_from]
    path = Path(path) if path is not None else SEED_SCATTER_FILE
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return rows
