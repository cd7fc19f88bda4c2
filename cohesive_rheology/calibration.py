r"""Calibration of the model constants from DEM data: the Appendix B procedure with lmfit.

Gu, Chialvo & Sundaresan (2014) fit the constants of the pressure model (Eqs. 7-12) regime by
regime with the Levenberg-Marquardt method (Appendix B), then the stress-ratio constants
(Eqs. 13-19).  This module does the same with :mod:`lmfit` ``Model`` objects that wrap the
per-equation closure functions of :mod:`cohesive_rheology.closures` directly (state variables
first, constants after, so lmfit reads the parameter names from the signature).

The procedure (:func:`calibrate`), step by step
-----------------------------------------------
1. ``inertial`` -- Eq. (9): phi_c, chi (and alpha_inert) from noncohesive points below phi_c
   in the inertial regime.  Fitted as log p (the data span decades).
2. ``quasistatic`` -- Eq. (7): eps and alpha_QS from noncohesive points above phi_c in the
   quasistatic regime, with phi_c fixed from step 1.  A fit with phi_c free is reported as the
   consistency check Appendix B describes ("found to be close").
3. ``cohesive`` -- Eq. (11): phi_a and alpha_coh,1 from cohesive points below phi_c in the
   cohesive regime, phi_c fixed (free-phi_c check reported).
4. ``critical`` -- Eqs. (8) and (12) at phi = phi_c (Fig. 10): alpha_int and alpha_coh,2, fitted
   with the blended pressure of Eq. (10) (which at phi_c is p_int + p_coh,2; the blend absorbs a
   small offset between the simulated phi and the fitted phi_c).
5. ``stress`` -- Eqs. (13)-(15): eta_s, alpha_1, I_0, alpha_2 (others fixed unless asked) from
   noncohesive stress ratios against the measured I and gamma_hat (Fig. 12).
6. ``stress_cohesive`` -- Eq. (19): alpha_3 and alpha_4 from cohesive stress ratios, eta* from
   step 5 and the measured p and I.

Which points belong to which regime (the selection rule)
---------------------------------------------------------
Points are first filtered by :func:`good_points`: sweep status ``ok``, homogeneous shear
(Appendix A), finite positive pressure with a finite error.  A failed or inhomogeneous run never
enters a fit.

Then each point is given the *share* of each regime term in the blended pressure of Eq. (10)
under the current reference parameters (:func:`regime_shares`): above phi_c (additive blend) the
share of a term is its fraction of p; below phi_c (harmonic blend, p = a b/(a + b) with
a = p_inert + p_coh,1, b = p_int + p_coh,2) branch a controls p with weight b/(a+b) and branch b
with weight a/(a+b), split inside each branch in proportion to its terms.  The shares are in
[0, 1] and sum to 1; :func:`cohesive_rheology.closures.regime` is their arg-max.  A point enters
the fit of a term when its share is at least ``min_share`` (default 0.8), so the neglected terms
bias the fitted pressure by at most 1 - min_share.  Note what this implies for Eq. (11): a
cohesive point is dominated by p_coh,1 only where p_coh,1 << p_int + p_coh,2, and since
p_coh,1 ~ Bo* while p_coh,2 ~ Bo*^(eps/(eps+chi)) ~ Bo*^0.33, large Bo* (1e-2) pushes the cohesive
points into the p_coh,2 branch; phi_a and alpha_coh,1 need moderate Bo* and low phi.

The reference starts from ``base`` (e.g. Table I).  A constant the base lacks (alpha_inert,
alpha_coh,2 of the transcribed Table I) is not guessed: for step 1 the first selection is the
paper's threshold rule (noncohesive, phi <= phi_c - 0.005, gamma_hat <= ``inertial_max_rate``),
the fit is repeated with the shares of the fitted values until the selection no longer changes;
a missing alpha_coh,2 counts as 0 in the selections of steps 2-3 (conservative: it only lowers
the cohesive share).  Step 4 selects points within ``phi_c_tol`` of the fitted phi_c, and
for alpha_coh,2 cohesive points with gamma_hat <= alpha_4 sqrt(Bo*) (the rate-independent
plateau of Fig. 10).  With ``n_passes=2`` the whole procedure is repeated once with the
shares of the fitted set.

Pure terms or the blend
-----------------------
Appendix B fits each pure term (Eq. 9, 7, 11) to the points of its regime.  A point with share
0.8 still carries 20 % of other terms, which biases the pure-term fit (the recovery test shows
alpha_coh,1 low by 15 %, six standard errors, on synthetic data).  By default (``blend=True``)
steps 1-3 therefore fit the blended Eq. (10) to the same selected points with only the step's
constants free and the others held at the current values; with ``n_passes=2`` (default) the held
values are the fitted ones of the first pass.  ``blend=False`` is the literal Appendix B fit.

Errors and uncertainties
------------------------
Weights are 1/sigma with sigma the DEM standard error (in log fits the relative error), floored
at ``rel_floor`` (default 2 %) so that no single long run dominates.  lmfit scales the covariance
by the reduced chi-square (``scale_covar=True``), so the reported standard errors reflect the
actual scatter of the data about the model.  A step with too few points or too few distinct phi,
a fit that does not converge, no covariance, or a standard error larger than the value ends in a
:class:`CalibrationError` that names the constants and the DEM data that would constrain them.

Seed replicas and the seed-to-seed error (:func:`replica_errors`)
------------------------------------------------------------------
One run's blocking error sees only the time fluctuations of its own packing; packings of the
same state differ by a further seed-to-seed part (``docs/dem.md``: 1.1 % of p and 1.7 % of tau
at N = 500 in the quasistatic regime).  Before the steps, :func:`calibrate` therefore

* pools the good runs that differ only in ``seed`` (every :class:`~cohesive_rheology.dem.Scene`
  field but the seed equal, same engine; ``pool_seeds=True``) into one point with
  :func:`~cohesive_rheology.dem.replicas.pool_replicas`: the mean of the replicas, and as its
  error the standard error from their scatter, ``std(ddof=1)/sqrt(M)``, which contains the
  seed-to-seed part.  With fewer than ``min_scatter_replicas`` (default 8) replicas the scatter
  error, with M - 1 degrees of freedom, is too noisy to weight a fit: points whose replicas
  happen to agree get too much weight and the fit errors come out too small (on synthetic data
  with a 2 % seed part, 8 phi, the setup of ``tests/test_calibration_replicas.py``
  ``test_synthetic_seed_scatter_coverage`` with 1000 fits each, +-1.5 %: 48 % of the true eps
  within 1 sigma at M = 3, 56 % at M = 5, 61 % at M = 8, 64 % at M = 16, against the nominal
  64 % of Student-t with 6 degrees of freedom).  There the error is the larger of it and the
  model error ``sqrt(mean(e_i^2) + (s x)^2) / sqrt(M)`` (64 % at M = 3 and at M = 5);
* for a point with a single run adds the measured seed-to-seed relative standard deviation
  ``s`` of its regime in quadrature (``seed_error="measured"``, the default): ``pressure_err ->
  sqrt(pressure_err^2 + (s_p p)^2)`` and ``stress_ratio_err -> sqrt(e^2 + (s_eta eta)^2)``, so
  that the log-p weight is ``1 / sqrt((e_p/p)^2 + s_p^2 + rel_floor^2)``.  The values ``s``
  come from :data:`SEED_SCATTER_FILE` (``cohesive_rheology/data/seed_scatter.csv``, written by
  ``validation/dem_replica_pooling.py`` from seed replicas, with provenance), per contact law,
  cohesion model and regime (the arg-max regime of Eq. 10 under the reference set,
  :func:`cohesive_rheology.closures.regime`); ``seed_error=None`` switches it off, a mapping
  ``{regime: (s_p, s_eta)}`` or another CSV replaces the table.  The table was measured at
  N = 500; the variance of its ``current`` entries is scaled to each run's N as 1/N
  (``seed_scale_with_n=True``, the default), as replicas at N = 2000 showed
  (:func:`seed_scatter`); its ``v0`` entries and a mapping are used as they are.

Runs whose errors come from the estimator before commit b433889 (the first run of the
project's campaign, kept in ``data/dem_v0``; their errors of campaign-length runs fall 1.3-1.6x
short; the campaign in ``data/dem`` was rerun with the current one) are marked
by a dataset column ``error_estimator = "v0"`` (``validation/calibrate_campaign.py`` sets it
from each row's code version); for them the table's ``v0`` rows give what such an error misses
in all, measured on the same replicas with the old estimator re-applied.

The run's own errors stay in ``pressure_err_run`` and ``stress_ratio_err_run``; the columns
``n_replicas``, ``seeds``, ``pooled_index``, ``seed_regime``, ``seed_rel_p`` and
``seed_rel_eta`` say what was done to each point.

Examples
--------
>>> from cohesive_rheology.calibration import calibrate, load_dataset   # doctest: +SKIP
>>> df = load_dataset("data/dem/campaign-hookean-mu0.1.csv")              # doctest: +SKIP
>>> fit = calibrate(df, base=parameter_set("hookean-vdw", 0.1), dataset="data/dem/...")
>>> fit.save("data/fits/hookean-vdw-mu0.1.json"); ps = fit.parameter_set()  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from . import closures as cl
from .parameters import MODEL_CONSTANTS, ParameterSet, parameter_set
from .provenance import code_version

__all__ = [
    "CalibrationError",
    "StepFit",
    "CalibrationResult",
    "STEPS",
    "inertial_model",
    "quasistatic_model",
    "cohesive_model",
    "blended_model",
    "eta_star_model",
    "eta_cohesive_model",
    "blended_log_pressure",
    "load_dataset",
    "good_points",
    "SEED_SCATTER_FILE",
    "ERROR_ESTIMATORS",
    "load_seed_scatter",
    "seed_scatter",
    "pool_seed_replicas",
    "replica_errors",
    "regime_shares",
    "fit_inertial",
    "fit_quasistatic",
    "fit_cohesive",
    "fit_critical",
    "fit_stress_ratio",
    "fit_stress_ratio_cohesive",
    "calibrate",
    "fitted_parameter_set",
    "parameter_rows",
    "comparison_table_markdown",
    "comparison_table_multi",
    "write_parameter_rows",
]

#: The steps of :func:`calibrate`, in the order of Appendix B.
STEPS: tuple[str, ...] = ("inertial", "quasistatic", "cohesive", "critical", "stress",
                          "stress_cohesive")

_STEP_LABEL = {
    "inertial": "Appendix B step 1, Eq. (9) inertial fit",
    "quasistatic": "Appendix B step 2, Eq. (7) quasistatic fit",
    "cohesive": "Appendix B step 3, Eq. (11) cohesive fit",
    "critical": "step 4, Eqs. (8)+(12) at phi_c (Fig. 10)",
    "stress": "step 5, Eqs. (13)-(15) stress-ratio fit",
    "stress_cohesive": "step 6, Eq. (19) cohesive stress-ratio fit",
}

_PRESSURE_CONSTANTS = ("phi_c", "chi", "eps", "alpha_qs", "alpha_int", "alpha_inert", "phi_a",
                       "alpha_coh1", "alpha_coh2")


class CalibrationError(ValueError):
    """The data cannot constrain a constant, or a fit did not converge.

    The message names the constants, the step, and the DEM data that would constrain them.
    """


# ---------------------------------------------------------------------------------------------
# lmfit models wrapping the closure functions
# ---------------------------------------------------------------------------------------------

def _lmfit():
    try:
        import lmfit
    except ImportError as exc:  # pragma: no cover - environment
        raise ImportError("calibration needs lmfit: pip install 'cohesive-rheology[calibration]'"
                          ) from exc
    return lmfit


def _log_of(func: Callable) -> Callable:
    """log(func(...)) with func's signature (lmfit reads parameter names through __wrapped__)."""

    @functools.wraps(func)
    def logf(*args, **kwargs):
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            out = np.log(func(*args, **kwargs))
        return np.where(np.isfinite(out), out, -700.0)   # keeps LM away from invalid regions

    logf.__name__ = "log_" + func.__name__
    return logf


def inertial_model():
    """lmfit Model of log p_inert, Eq. (9), wrapping :func:`~cohesive_rheology.closures.p_inertial`.

    Independent variables ``phi``, ``gamma_hat``; parameters ``phi_c``, ``chi``, ``alpha_inert``.
    Appendix B fits p_inert / gamma_hat^2 against phi; the log of p at known gamma_hat is the same
    fit with the decades weighted evenly.
    """
    return _lmfit().Model(_log_of(cl.p_inertial), independent_vars=["phi", "gamma_hat"])


def quasistatic_model():
    """lmfit Model of log p_QS, Eq. (7), wrapping :func:`~cohesive_rheology.closures.p_quasistatic`.

    Independent variable ``phi``; parameters ``phi_c``, ``eps``, ``alpha_qs``.
    """
    return _lmfit().Model(_log_of(cl.p_quasistatic), independent_vars=["phi"])


def cohesive_model():
    """lmfit Model of log p_coh,1, Eq. (11), wrapping :func:`~cohesive_rheology.closures.p_cohesive_1`.

    Independent variables ``phi``, ``bond``; parameters ``phi_c``, ``phi_a``, ``alpha_coh1``.
    """
    return _lmfit().Model(_log_of(cl.p_cohesive_1), independent_vars=["phi", "bond"])


def blended_log_pressure(phi, gamma_hat, bond, phi_c, chi, eps, alpha_qs, alpha_int, alpha_inert,
                         phi_a, alpha_coh1, alpha_coh2):
    """log of the blended pressure, Eq. (10), with every constant an explicit argument."""
    ps = ParameterSet(name="fit", mu=0.0, phi_c=phi_c, chi=chi, eps=eps, alpha_qs=alpha_qs,
                      alpha_int=alpha_int, alpha_inert=alpha_inert, phi_a=phi_a,
                      alpha_coh1=alpha_coh1, alpha_coh2=alpha_coh2)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = np.log(cl.pressure(phi, gamma_hat, bond, ps, check=False))
    return np.where(np.isfinite(out), out, -700.0)


def blended_model():
    """lmfit Model of log p of the blend, Eq. (10), wrapping :func:`~cohesive_rheology.closures.pressure`.

    Independent variables ``phi``, ``gamma_hat``, ``bond``; all nine pressure constants are
    parameters (a step fixes all but its own).  Used in step 4 (at phi = phi_c Eq. (10) is
    p_int + p_coh,2 = Eq. (8) + Eq. (12)) and, with ``blend=True``, in steps 1-3.
    """
    return _lmfit().Model(blended_log_pressure, independent_vars=["phi", "gamma_hat", "bond"])


def eta_star_model():
    """lmfit Model of eta* = eta_hard(I) - eta_soft(gamma_hat), Eqs. (13)-(15).

    The difference of two Models wrapping :func:`~cohesive_rheology.closures.eta_hard` and
    :func:`~cohesive_rheology.closures.eta_soft`; independent variables ``inertial`` and
    ``gamma_hat``.
    """
    lm = _lmfit()
    return (lm.Model(cl.eta_hard, independent_vars=["inertial"])
            - lm.Model(cl.eta_soft, independent_vars=["gamma_hat"]))


def eta_cohesive_model():
    """lmfit Model of the cohesive stress ratio, Eq. (19), wrapping
    :func:`~cohesive_rheology.closures.eta_cohesive`.

    Independent variables ``eta_star``, ``phi``, ``gamma_hat``, ``bond``, ``p``; parameters
    ``alpha_3``, ``alpha_4``.
    """
    return _lmfit().Model(cl.eta_cohesive,
                          independent_vars=["eta_star", "phi", "gamma_hat", "bond", "p"])


# ---------------------------------------------------------------------------------------------
# data
# ---------------------------------------------------------------------------------------------

def load_dataset(paths: str | Path | Iterable[str | Path]):
    """Read one or more sweep CSVs (``data/dem/*.csv``) into one pandas DataFrame.

    A column ``source_file`` records where each row came from.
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


def good_points(df, *, mu: float | None = None, contact: str | None = None,
                cohesion: str | None = None, n_particles: int | None = None):
    """Rows usable in a fit: status ok, homogeneous, finite positive p with finite error; of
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
    (:func:`pool_seed_replicas` refuses them)."""
    import pandas as pd

    from .dem import Scene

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


def _sigma_log(df, rel_floor: float) -> np.ndarray:
    p = df["pressure"].to_numpy(float)
    pe = df["pressure_err"].to_numpy(float) if "pressure_err" in df else np.zeros_like(p)
    return np.sqrt((pe / p) ** 2 + rel_floor ** 2)


# ---------------------------------------------------------------------------------------------
# seed replicas and the seed-to-seed error
# ---------------------------------------------------------------------------------------------

#: Measured seed-to-seed relative standard deviations (one row per contact law, cohesion model,
#: regime, quantity and measured state), written by ``validation/dem_replica_pooling.py``.
SEED_SCATTER_FILE = Path(__file__).resolve().parent / "data" / "seed_scatter.csv"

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
    """
    import pandas as pd

    path = Path(path) if path is not None else SEED_SCATTER_FILE
    if not path.exists():
        raise FileNotFoundError(f"seed-to-seed table {path} not found (written by "
                                "validation/dem_replica_pooling.py); pass seed_error=None to "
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
#: estimator since commit b433889 (model fit of the blocking curve for short series);
#: ``v0`` -- the one before it, whose errors of campaign-length runs fall short by 1.3-1.6x
#: (``docs/dem.md``).  A dataset column ``error_estimator`` says which made each row's errors.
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
    r = _reference(ref)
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
        fluctuation of the whole packing, so its variance falls as 1/N: 24 replicas of the vdW
        state (0.59, 1e-3, 1e-3) gave 4.91 +- 1.02 % of p at N = 500 and 2.91 +- 0.70 % at
        N = 2000, against 2.46 +- 0.51 % from 1/sqrt(N) (``validation/dem_seed_scatter_n.py``,
        ``data/replicas_n2000``).  ``v0`` entries hold the old estimator's deficit as well,
        whose dependence on N was not measured: they are never scaled (at N > N_t this errs on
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
    from .dem import Scene

    return tuple(f.name for f in dataclasses.fields(Scene) if f.name != "seed")


def _row_scene(row: Mapping[str, Any]):
    from .dem import Scene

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


def _as_replica(row: Mapping[str, Any]):
    """A ShearResult-like record of one sweep row (:meth:`ShearResult.to_row` columns), for
    :func:`pool_replicas`; ``homogeneous`` is False where the row says so (bool or its CSV
    text, as :func:`good_points` reads it), else None, so ``on_bad`` keeps banded runs out."""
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
    ``engine`` (runs of different length of one scene pool: :func:`pool_replicas` notes that
    mean and scatter error stay right).  A group of M >= 2 becomes one row (index: its first
    row's) with the replica means of p, tau, eta, Z, I and the stress tensor, and as errors
    the scatter standard errors ``std(ddof=1) / sqrt(M)``; with M < ``min_scatter_replicas``
    the larger of that and ``sqrt(mean(e_i^2) + (s x)^2) / sqrt(M)`` (``s``: ``s_p`` or
    ``s_eta`` of the group, 0 if not given).  Single rows are kept unchanged.

    Parameters
    ----------
    df : pandas.DataFrame
        Good rows (:func:`good_points`).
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
        twice: not independent), or a group that :func:`pool_replicas` refuses (the message
        names the rows).
    """
    import pandas as pd

    from .dem.replicas import pool_replicas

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
            pooled = pool_replicas([_as_replica(r) for r in recs])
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
        Good rows (:func:`good_points`).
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


# ---------------------------------------------------------------------------------------------
# regime shares (the selection rule)
# ---------------------------------------------------------------------------------------------

def _reference(ps: ParameterSet, **override) -> ParameterSet:
    """ParameterSet for the selection: missing alpha_coh2 counted as 0 (documented rule)."""
    values = {}
    if ps.alpha_coh2 is None:
        values["alpha_coh2"] = 0.0
    values.update(override)
    return dataclasses.replace(ps, **values) if values else ps


def regime_shares(phi, gamma_hat, bond, params: ParameterSet) -> dict[str, np.ndarray]:
    """Share of each regime term in the blended pressure of Eq. (10) at each point.

    Above phi_c (additive blend): term / p.  Below phi_c (harmonic blend p = a b / (a + b),
    a = p_inert + p_coh,1, b = p_int + p_coh,2): branch a carries weight b / (a + b) and branch b
    weight a / (a + b), split within a branch in proportion to its terms.  The shares lie in
    [0, 1] and sum to 1 at every point; :func:`cohesive_rheology.closures.regime` is the
    largest one.

    Returns
    -------
    dict
        Arrays ``quasistatic``, ``inertial``, ``intermediate``, ``cohesive_1``, ``cohesive_2``.
    """
    phi, g, b, _ = cl._inputs(phi, gamma_hat, bond, check=True, allow_zero_rate=True)
    above, p_qs, p_int, p_inert, p_coh1, p_coh2 = cl._pressure_terms(phi, g, b, params)
    with np.errstate(divide="ignore", invalid="ignore"):
        br_a = p_inert + p_coh1
        br_b = p_int + p_coh2
        tot_up = p_qs + br_b
        wa = np.where(np.isinf(br_a), 0.0, br_b / (br_a + br_b))
        wb = 1.0 - wa
        fa_inert = np.where(np.isinf(br_a), 1.0, np.where(br_a > 0, p_inert / br_a, 0.0))
        fb_int = np.where(br_b > 0, p_int / br_b, 1.0)
        out = {
            "quasistatic": np.where(above, p_qs / tot_up, 0.0),
            "intermediate": np.where(above, p_int / tot_up, wb * fb_int),
            "cohesive_2": np.where(above, p_coh2 / tot_up, wb * (1.0 - fb_int)),
            "inertial": np.where(above, 0.0, wa * fa_inert),
            "cohesive_1": np.where(above, 0.0, wa * (1.0 - fa_inert)),
        }
    return {k: np.nan_to_num(v, nan=0.0) for k, v in out.items()}


# ---------------------------------------------------------------------------------------------
# fit results
# ---------------------------------------------------------------------------------------------

@dataclass
class StepFit:
    """Result of one calibration step.

    Attributes
    ----------
    step : str
        One of :data:`STEPS`.
    label : str
        Human description with the equation numbers.
    values, stderr : dict
        Best-fit value and standard error of every parameter of the step's model (fixed ones
        have stderr None).
    varied : tuple of str
        Parameters that were fitted.
    correl : dict
        Correlations between varied parameters, ``correl[a][b]``.
    n_points : int
        Points in the fit; ``points`` their row labels in the dataset.
    selection : str
        The rule that chose the points, in words.
    chisqr, redchi : float
        Weighted chi-square and its reduced value.
    success : bool
        lmfit's convergence flag.
    message : str
        lmfit's message.
    checks : dict
        Consistency checks (e.g. phi_c fitted free in the quasistatic step).
    model_result : lmfit.model.ModelResult or None
        The full lmfit result (not saved to JSON).
    """

    step: str
    label: str
    values: dict[str, float]
    stderr: dict[str, float | None]
    varied: tuple[str, ...]
    correl: dict[str, dict[str, float]]
    n_points: int
    points: list
    selection: str
    chisqr: float
    redchi: float
    success: bool
    message: str
    checks: dict[str, Any] = field(default_factory=dict)
    model_result: Any = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(dataclasses.replace(self, model_result=None))
        d.pop("model_result")
        d["varied"] = list(self.varied)
        d["points"] = [_jsonable(p) for p in self.points]
        return _jsonable(d)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "StepFit":
        d = dict(d)
        d["varied"] = tuple(d["varied"])
        return cls(**d)

    def summary(self) -> str:
        parts = []
        for n in self.varied:
            e = self.stderr.get(n)
            parts.append(f"{n} = {self.values[n]:.5g} ± {e:.2g}" if e is not None else
                         f"{n} = {self.values[n]:.5g}")
        return f"{self.label}: " + ", ".join(parts) + f" ({self.n_points} points, " \
            f"reduced chi^2 {self.redchi:.3g})"


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _step_from_lmfit(step: str, res, varied: Sequence[str], data_index, selection: str,
                     checks: dict | None = None) -> StepFit:
    values = {n: float(p.value) for n, p in res.params.items()}
    stderr = {n: (float(p.stderr) if (p.stderr is not None and n in varied) else None)
              for n, p in res.params.items()}
    correl = {}
    for n in varied:
        c = res.params[n].correl or {}
        correl[n] = {m: float(v) for m, v in c.items() if m in varied}
    return StepFit(step=step, label=_STEP_LABEL[step], values=values, stderr=stderr,
                   varied=tuple(varied), correl=correl, n_points=int(res.ndata),
                   points=list(data_index), selection=selection, chisqr=float(res.chisqr),
                   redchi=float(res.redchi), success=bool(res.success),
                   message=str(res.message), checks=dict(checks or {}), model_result=res)


def _require_points(step: str, names: Sequence[str], n: int, n_min: int, n_phi: int | None,
                    n_phi_min: int, needs: str) -> None:
    if n < n_min or (n_phi is not None and n_phi < n_phi_min):
        have = f"{n} point{'s' if n != 1 else ''}"
        if n_phi is not None:
            have += f" at {n_phi} distinct phi"
        want = f"at least {n_min} points" + (f" at {n_phi_min} or more distinct phi"
                                              if n_phi is not None else "")
        raise CalibrationError(
            f"{', '.join(names)} ({_STEP_LABEL[step]}): the data have {have} in this regime, "
            f"{want} are needed. Needed data: {needs}.")


def _check_fit(step: str, res, varied: Sequence[str], needs: str) -> None:
    bad_conv = not res.success
    if bad_conv:
        raise CalibrationError(
            f"{', '.join(varied)} ({_STEP_LABEL[step]}): the Levenberg-Marquardt fit did not "
            f"converge ({res.message}). Check the starting values or add data: {needs}.")
    if not res.errorbars:
        raise CalibrationError(
            f"{', '.join(varied)} ({_STEP_LABEL[step]}): no covariance could be estimated (the "
            f"data do not constrain every parameter; a parameter may sit at a bound). "
            f"Needed data: {needs}.")
    loose = [n for n in varied
             if res.params[n].stderr is None or not np.isfinite(res.params[n].stderr)
             or res.params[n].stderr > abs(res.params[n].value)]
    if loose:
        raise CalibrationError(
            f"{', '.join(loose)} ({_STEP_LABEL[step]}): the data cannot constrain "
            + ", ".join(f"{n} (fit {res.params[n].value:.3g} ± {res.params[n].stderr})"
                        for n in loose)
            + f": standard error larger than the value. Needed data: {needs}. "
            "Or fix the parameter (fixed=...).")


def _make_params(model, values: Mapping[str, float], vary: Iterable[str],
                 bounds: Mapping[str, tuple[float, float]] | None = None):
    vary = set(vary)
    params = model.make_params()
    for n in params:
        if n not in values or values[n] is None:
            if n in vary:
                raise CalibrationError(f"no starting value for {n}")
            raise CalibrationError(f"{n} is needed as a fixed value but is missing")
        params[n].set(value=float(values[n]), vary=n in vary)
        if bounds and n in bounds:
            lo, hi = bounds[n]
            params[n].set(min=lo, max=hi)
    return params


# ---------------------------------------------------------------------------------------------
# the steps
# ---------------------------------------------------------------------------------------------

def _sel_text(rule: str, min_share: float) -> str:
    return rule.replace("{min_share}", f"{min_share:g}")


def _blend_start(ref: ParameterSet, override: Mapping[str, float]) -> dict[str, float]:
    """Values of the nine pressure constants for the blended model.

    Constants the reference lacks and the step does not fit are filled with values that switch
    their term off (alpha_coh2 = 0, alpha_coh1 = 0): they do not enter Bo* = 0 points at all,
    and for cohesive points the next pass (``n_passes >= 2``) replaces them by fitted values.
    """
    v = {n: getattr(ref, n) for n in _PRESSURE_CONSTANTS}
    v.update(override)
    fill = {"alpha_coh2": 0.0, "alpha_coh1": 0.0, "phi_a": 0.45, "alpha_inert": 1.0}
    for n, f in fill.items():
        if v.get(n) is None:
            v[n] = f
    return v


def _fit_log_p(step: str, sel, ref: ParameterSet, vary: Sequence[str],
               start: Mapping[str, float], bounds: Mapping[str, tuple[float, float]],
               blend: bool, pure_model, pure_vars: Mapping[str, np.ndarray],
               rel_floor: float, needs: str):
    """Fit log p of the selected points, with the pure term or the blended Eq. (10)."""
    y = np.log(sel["pressure"].to_numpy(float))
    w = 1.0 / _sigma_log(sel, rel_floor)
    if blend:
        model = blended_model()
        params = _make_params(model, _blend_start(ref, start), vary, bounds)
        res = model.fit(y, params, phi=sel["phi"].to_numpy(float),
                        gamma_hat=sel["gamma_hat"].to_numpy(float),
                        bond=sel["bond"].to_numpy(float), weights=w, scale_covar=True)
    else:
        model = pure_model
        vals = {n: (start[n] if n in start else getattr(ref, n)) for n in model.param_names}
        params = _make_params(model, vals, vary, bounds)
        res = model.fit(y, params, weights=w, scale_covar=True, **pure_vars)
    _check_fit(step, res, vary, needs)
    return res, model, y, w


def fit_inertial(df, ref: ParameterSet, *, min_share: float = 0.8, rel_floor: float = 0.02,
                 inertial_max_rate: float = 1e-2, max_iter: int = 6, blend: bool = True,
                 fixed: Sequence[str] = ()) -> StepFit:
    """Step 1: phi_c, chi, alpha_inert from noncohesive inertial points, Eq. (9).

    Parameters
    ----------
    df : pandas.DataFrame
        Good points (:func:`good_points`).
    ref : ParameterSet
        Reference set: starting values of phi_c and chi, and the constants of the other terms
        used in the shares.  A missing alpha_inert starts the threshold selection.
    min_share : float
        Minimum inertial share of a point (:func:`regime_shares`).
    rel_floor : float
        Floor of the relative error of p.
    inertial_max_rate : float
        gamma_hat limit of the first (threshold) selection when ref lacks alpha_inert.
    blend : bool
        True: fit Eq. (10) with only these constants free (the intermediate term of ``ref``
        held), so the share of the other terms does not bias them.  False: fit the pure term
        Eq. (9) to the selected points, literally as Appendix B.
    fixed : sequence of str
        Names among phi_c, chi, alpha_inert to hold at the ref value.
    """
    names = ("phi_c", "chi", "alpha_inert")
    needs = ("noncohesive (Bo* = 0) homogeneous DEM runs below phi_c (e.g. phi = 0.55-0.60) at "
             "gamma_hat 1e-4..1e-2, where Bagnold scaling p ~ gamma_hat^2 holds")
    nc = df[df["bond"].astype(float) == 0.0]
    phi_all = nc["phi"].to_numpy(float)
    g_all = nc["gamma_hat"].to_numpy(float)
    phi_c, chi, a_inert = ref.phi_c, ref.chi, ref.alpha_inert
    if a_inert is None:
        mask = (phi_all <= phi_c - 0.005) & (g_all <= inertial_max_rate)
        rule = (f"first pass by threshold (reference lacks alpha_inert): Bo* = 0, phi <= phi_c "
                f"- 0.005, gamma_hat <= {inertial_max_rate:g}; then")
    else:
        mask = None
        rule = ""
    rule += " Bo* = 0, phi < phi_c and inertial share >= {min_share} under the current parameters"
    vary = [n for n in names if n not in fixed]
    prev = None
    res = sel = None
    for _ in range(max_iter):
        if mask is None or prev is not None:
            cur = dataclasses.replace(ref, phi_c=phi_c, chi=chi, alpha_inert=a_inert)
            below = phi_all < phi_c
            sh = np.zeros(phi_all.size)
            if below.any():
                sh[below] = regime_shares(phi_all[below], g_all[below], 0.0,
                                          _reference(cur))["inertial"]
            mask = below & (sh >= min_share)
        key = tuple(np.flatnonzero(mask))
        if key == prev:
            break
        prev = key
        sel = nc[mask]
        n_phi = int(np.unique(np.round(sel["phi"].to_numpy(float), 6)).size)
        _require_points("inertial", vary, len(sel), len(vary) + 2, n_phi, 3, needs)
        phi = sel["phi"].to_numpy(float)
        g = sel["gamma_hat"].to_numpy(float)
        a0 = a_inert if a_inert is not None else float(np.median(
            sel["pressure"].to_numpy(float) * np.abs(phi_c - phi) ** chi / g ** 2))
        start = {"phi_c": max(phi_c, phi.max() + 2e-3), "chi": chi, "alpha_inert": a0}
        bounds = {"phi_c": (phi.max() + 1e-4, cl.PHI_MAX), "chi": (0.1, 10.0),
                  "alpha_inert": (1e-12, 1e6)}
        res, *_ = _fit_log_p("inertial", sel, ref, vary, start, bounds, blend, inertial_model(),
                             {"phi": phi, "gamma_hat": g}, rel_floor, needs)
        phi_c, chi, a_inert = (float(res.params[n].value) for n in names)
    assert res is not None and sel is not None
    return _step_from_lmfit("inertial", res, vary, list(sel.index),
                            _sel_text(rule, min_share) + _blend_note(blend))


def _blend_note(blend: bool) -> str:
    return ("; fitted through the blend of Eq. (10), other constants held" if blend
            else "; pure term fitted (Appendix B)")


def _phi_c_free_check(model, params, y, w, **indep) -> dict[str, Any]:
    """The pure-term fit with phi_c free (Appendix B's consistency check) as a JSON-able dict.

    A failing check records its error instead: a check must not end the calibration.
    """
    try:
        r2 = model.fit(y, params, weights=w, scale_covar=True, **indep)
    except Exception as exc:
        return {"error": str(exc)}
    return {"phi_c": float(r2.params["phi_c"].value),
            "stderr": _jsonable(r2.params["phi_c"].stderr), "success": bool(r2.success)}

def fit_quasistatic(df, ref: ParameterSet, *, min_share: float = 0.8, rel_floor: float = 0.02,
                    blend: bool = True, fixed: Sequence[str] = ()) -> StepFit:
    """Step 2: eps and alpha_QS from noncohesive quasistatic points, Eq. (7), phi_c fixed.

    The pure-term fit with phi_c free is stored in ``checks["phi_c_free"]`` (Appendix B: "close
    to the ones previously determined in the inertial regime").  ``blend`` as in
    :func:`fit_inertial`.
    """
    needs = ("noncohesive homogeneous DEM runs above phi_c (e.g. phi = 0.62-0.64) at low "
             "gamma_hat (1e-5..1e-4) where p is rate independent")
    names = ("eps", "alpha_qs")
    vary = [n for n in names if n not in fixed]
    nc = df[df["bond"].astype(float) == 0.0]
    phi_all = nc["phi"].to_numpy(float)
    g_all = nc["gamma_hat"].to_numpy(float)
    above = phi_all > ref.phi_c
    sh = np.zeros(phi_all.size)
    if above.any():
        sh[above] = regime_shares(phi_all[above], g_all[above], 0.0,
                                  _reference(ref))["quasistatic"]
    sel = nc[above & (sh >= min_share)]
    n_phi = int(np.unique(np.round(sel["phi"].to_numpy(float), 6)).size)
    _require_points("quasistatic", vary, len(sel), len(vary) + 1, n_phi, 2, needs)
    phi = sel["phi"].to_numpy(float)
    res, _, y, w = _fit_log_p(
        "quasistatic", sel, ref, vary, {"phi_c": ref.phi_c, "eps": ref.eps,
                                        "alpha_qs": ref.alpha_qs},
        {"eps": (0.05, 5.0), "alpha_qs": (1e-12, 1e6)}, blend, quasistatic_model(),
        {"phi": phi}, rel_floor, needs)
    checks: dict[str, Any] = {}
    if n_phi >= 3 and len(sel) >= 4:
        model = quasistatic_model()
        p2 = model.make_params(phi_c=ref.phi_c, eps=float(res.params["eps"].value),
                               alpha_qs=float(res.params["alpha_qs"].value))
        p2["phi_c"].set(min=0.4, max=phi.min() - 1e-4)
        checks["phi_c_free"] = _phi_c_free_check(model, p2, y, w, phi=phi)
    return _step_from_lmfit(
        "quasistatic", res, vary, list(sel.index),
        _sel_text("Bo* = 0, phi > phi_c and quasistatic share >= {min_share}", min_share)
        + _blend_note(blend), checks)


def fit_cohesive(df, ref: ParameterSet, *, min_share: float = 0.8, rel_floor: float = 0.02,
                 blend: bool = True, fixed: Sequence[str] = ()) -> StepFit:
    """Step 3: phi_a and alpha_coh,1 from cohesive-regime points, Eq. (11), phi_c fixed.

    The pure-term fit with phi_c free is stored in ``checks["phi_c_free"]``.  ``blend`` as in
    :func:`fit_inertial`.
    """
    needs = ("cohesive (Bo* > 0) homogeneous DEM runs below phi_c at several phi (e.g. "
             "0.50-0.60) and gamma_hat well below alpha_4 sqrt(Bo*), the rate-independent "
             "cohesive regime (Fig. 9)")
    names = ("phi_a", "alpha_coh1")
    vary = [n for n in names if n not in fixed]
    co = df[df["bond"].astype(float) > 0.0]
    phi_all = co["phi"].to_numpy(float)
    below = phi_all < ref.phi_c
    sh = np.zeros(phi_all.size)
    if below.any():
        sh[below] = regime_shares(phi_all[below], co["gamma_hat"].to_numpy(float)[below],
                                  co["bond"].to_numpy(float)[below],
                                  _reference(ref))["cohesive_1"]
    sel = co[below & (sh >= min_share)]
    n_phi = int(np.unique(np.round(sel["phi"].to_numpy(float), 6)).size)
    _require_points("cohesive", vary, len(sel), len(vary) + 1, n_phi, 3, needs)
    phi = sel["phi"].to_numpy(float)
    bo = sel["bond"].to_numpy(float)
    phi_a0 = ref.phi_a if (ref.phi_a is not None and ref.phi_a < phi.min() - 1e-3) else \
        phi.min() - 0.05
    res, _, y, w = _fit_log_p(
        "cohesive", sel, ref, vary, {"phi_c": ref.phi_c, "phi_a": phi_a0,
                                     "alpha_coh1": ref.alpha_coh1 or 0.1},
        {"phi_a": (0.0, phi.min() - 1e-3), "alpha_coh1": (1e-12, 1e6)}, blend,
        cohesive_model(), {"phi": phi, "bond": bo}, rel_floor, needs)
    checks: dict[str, Any] = {}
    if n_phi >= 4:
        model = cohesive_model()
        p2 = model.make_params(phi_c=ref.phi_c, phi_a=float(res.params["phi_a"].value),
                               alpha_coh1=float(res.params["alpha_coh1"].value))
        p2["phi_c"].set(min=phi.max() + 1e-4, max=cl.PHI_MAX)
        p2["phi_a"].set(min=0.0, max=phi.min() - 1e-3)
        checks["phi_c_free"] = _phi_c_free_check(model, p2, y, w, phi=phi, bond=bo)
    return _step_from_lmfit(
        "cohesive", res, vary, list(sel.index),
        _sel_text("Bo* > 0, phi < phi_c and cohesive (Eq. 11) share >= {min_share}", min_share)
        + _blend_note(blend), checks)


def fit_critical(df, ref: ParameterSet, *, phi_c_tol: float = 0.005, rel_floor: float = 0.02,
                 fixed: Sequence[str] = ()) -> StepFit:
    """Step 4: alpha_int and alpha_coh,2 from points at phi ~ phi_c (Fig. 10), Eqs. (8), (12).

    The blended pressure of Eq. (10) is fitted (log p) with all other constants fixed at ``ref``;
    at phi = phi_c it is p_int + p_coh,2, and the blend takes care of a small offset of the
    simulated phi from the fitted phi_c.  alpha_coh,2 is fitted when the selection holds at least
    two cohesive points on the rate-independent plateau gamma_hat <= alpha_4 sqrt(Bo*).
    """
    needs_int = ("DEM runs at phi = phi_c (within phi_c_tol) over gamma_hat 1e-4..1e-1, "
                 "noncohesive or above the cohesive plateau (gamma_hat >> alpha_4 sqrt(Bo*))")
    needs_coh = ("cohesive DEM runs at phi = phi_c with gamma_hat <= alpha_4 sqrt(Bo*) (the "
                 "rate-independent plateau of Fig. 10) at two or more Bo*")
    a4 = ref.alpha_4 if ref.alpha_4 is not None else 0.1
    near = df[np.abs(df["phi"].to_numpy(float) - ref.phi_c) <= phi_c_tol]
    bo = near["bond"].to_numpy(float)
    g = near["gamma_hat"].to_numpy(float)
    plateau = (bo > 0) & (g <= a4 * np.sqrt(bo))
    int_pts = (bo == 0) | (g >= a4 * np.sqrt(np.maximum(bo, 0.0)))
    vary = []
    if "alpha_int" not in fixed:
        vary.append("alpha_int")
        _require_points("critical", ["alpha_int"], int(int_pts.sum()), 3, None, 0, needs_int)
    fit_coh2 = "alpha_coh2" not in fixed and bool((bo > 0).any())
    if fit_coh2:
        _require_points("critical", ["alpha_coh2"], int(plateau.sum()), 2, None, 0, needs_coh)
        vary.append("alpha_coh2")
    if not vary:
        raise CalibrationError("critical step: nothing to fit (alpha_int and alpha_coh2 fixed)")
    if ref.alpha_inert is None:
        raise CalibrationError("alpha_int, alpha_coh2 (critical step): alpha_inert is needed "
                               "as a fixed value; run the inertial step first")
    start: dict[str, float] = {}
    if ref.alpha_coh2 is None and plateau.any():
        # start from the plateau: p ~ alpha_coh2 Bo^(eps/(eps+chi))
        m = cl.cohesive_exponent(ref.eps, ref.chi)
        start["alpha_coh2"] = float(np.median(near["pressure"].to_numpy(float)[plateau]
                                              / bo[plateau] ** m))
    model = blended_model()
    params = _make_params(model, _blend_start(ref, start), vary,
                          {"alpha_int": (1e-12, 1e6), "alpha_coh2": (0.0, 1e6)})
    y = np.log(near["pressure"].to_numpy(float))
    res = model.fit(y, params, phi=near["phi"].to_numpy(float), gamma_hat=g, bond=bo,
                    weights=1.0 / _sigma_log(near, rel_floor), scale_covar=True)
    _check_fit("critical", res, vary, needs_coh if fit_coh2 else needs_int)
    return _step_from_lmfit(
        "critical", res, vary, list(near.index),
        f"|phi - phi_c| <= {phi_c_tol:g} (all Bo*); alpha_coh2 needs >= 2 cohesive points with "
        f"gamma_hat <= alpha_4 sqrt(Bo*), alpha_int >= 3 points with Bo* = 0 or gamma_hat >= "
        f"alpha_4 sqrt(Bo*); fitted through the blend of Eq. (10), other constants held")


def _eta_sigma(df, abs_floor: float) -> np.ndarray:
    e = df["stress_ratio_err"].to_numpy(float) if "stress_ratio_err" in df else \
        np.zeros(len(df))
    e = np.where(np.isfinite(e), e, 0.0)
    return np.sqrt(e ** 2 + abs_floor ** 2)


def _inertial_number(df) -> np.ndarray:
    if "inertial_number" in df:
        i = df["inertial_number"].to_numpy(float)
        if np.all(np.isfinite(i)):
            return i
    return df["gamma_hat"].to_numpy(float) / np.sqrt(df["pressure"].to_numpy(float))


#: Default varied stress-ratio constants (Eqs. 14-15); the rest are held at the base values.
STRESS_VARY = ("eta_s", "alpha_1", "I_0", "alpha_2")


def fit_stress_ratio(df, ref: ParameterSet, *, vary: Sequence[str] = STRESS_VARY,
                     abs_floor: float = 0.005) -> StepFit:
    """Step 5: constants of eta* = eta_hard(I) - eta_soft(gamma_hat), Eqs. (13)-(15).

    Fitted to the measured stress ratio of noncohesive points against the measured inertial
    number I = gamma_hat / sqrt(p) (Fig. 12).  ``vary`` chooses the fitted constants; the others
    are held at ``ref``.  Weights: 1/sigma_eta floored at ``abs_floor``.
    """
    needs = ("noncohesive homogeneous DEM runs across the three regimes: I from ~1e-3 to ~0.3 "
             "(low and high gamma_hat below phi_c) and gamma_hat up to ~0.1 (softness, Eq. 15)")
    vary = list(vary)
    nc = df[(df["bond"].astype(float) == 0.0)]
    if "stress_ratio" not in nc:
        raise ValueError("dataset has no stress_ratio column")
    nc = nc[np.isfinite(nc["stress_ratio"].to_numpy(float))]
    _require_points("stress", vary, len(nc), len(vary) + 2, None, 0, needs)
    model = eta_star_model()
    start = {n: getattr(ref, n) for n in ("eta_s", "alpha_1", "I_0", "beta_1", "alpha_2",
                                         "gamma_hat_0", "beta_2")}
    params = _make_params(model, start, vary, {
        "eta_s": (0.0, 2.0), "alpha_1": (0.0, 5.0), "I_0": (1e-4, 10.0), "beta_1": (0.1, 5.0),
        "alpha_2": (0.0, 2.0), "gamma_hat_0": (1e-5, 10.0), "beta_2": (0.1, 5.0)})
    y = nc["stress_ratio"].to_numpy(float)
    res = model.fit(y, params, inertial=_inertial_number(nc),
                    gamma_hat=nc["gamma_hat"].to_numpy(float),
                    weights=1.0 / _eta_sigma(nc, abs_floor), scale_covar=True)
    _check_fit("stress", res, vary, needs)
    return _step_from_lmfit("stress", res, vary, list(nc.index),
                            "all good noncohesive points (Bo* = 0), all regimes (Fig. 12)")


def fit_stress_ratio_cohesive(df, ref: ParameterSet, *, vary: Sequence[str] = ("alpha_3",
                                                                                "alpha_4"),
                              abs_floor: float = 0.005) -> StepFit:
    """Step 6: alpha_3 and alpha_4 of the cohesive stress ratio, Eq. (19).

    eta* is evaluated with ``ref`` (the result of step 5) at the measured I and gamma_hat;
    p is the measured pressure.  alpha_4 needs cohesive points on both sides of
    gamma_hat ~ alpha_4 sqrt(Bo*).
    """
    needs = ("cohesive homogeneous DEM runs in the cohesive and quasistatic regimes (gamma_hat "
             "<< alpha_4 sqrt(Bo*)) for alpha_3, and across gamma_hat ~ alpha_4 sqrt(Bo*) for "
             "alpha_4")
    vary = list(vary)
    co = df[(df["bond"].astype(float) > 0.0)]
    co = co[np.isfinite(co["stress_ratio"].to_numpy(float))] if "stress_ratio" in co else co
    _require_points("stress_cohesive", vary, len(co), len(vary) + 2, None, 0, needs)
    if "alpha_4" in vary:
        a4 = ref.alpha_4 if ref.alpha_4 is not None else 0.1
        x = co["gamma_hat"].to_numpy(float) / (a4 * np.sqrt(co["bond"].to_numpy(float)))
        n_tr = int(((x >= 0.1) & (x <= 10.0)).sum())
        _require_points("stress_cohesive", ["alpha_4"], n_tr, 3, None, 0,
                        "cohesive runs in the transition 0.1 <= gamma_hat / (alpha_4 sqrt(Bo*)) "
                        f"<= 10 (alpha_4 = {a4:g} of the reference)")
    inert = _inertial_number(co)
    g = co["gamma_hat"].to_numpy(float)
    eta_s, a1, i0, b1, a2, g0, b2 = ref.require("eta_s", "alpha_1", "I_0", "beta_1", "alpha_2",
                                                "gamma_hat_0", "beta_2")
    eta_star = cl.eta_hard(inert, eta_s, a1, i0, b1) - cl.eta_soft(g, a2, g0, b2)
    model = eta_cohesive_model()
    params = _make_params(model, {"alpha_3": ref.alpha_3, "alpha_4": ref.alpha_4}, vary,
                          {"alpha_3": (0.0, 100.0), "alpha_4": (1e-4, 1e3)})
    res = model.fit(co["stress_ratio"].to_numpy(float), params, eta_star=eta_star,
                    phi=co["phi"].to_numpy(float), gamma_hat=g, bond=co["bond"].to_numpy(float),
                    p=co["pressure"].to_numpy(float), weights=1.0 / _eta_sigma(co, abs_floor),
                    scale_covar=True)
    _check_fit("stress_cohesive", res, vary, needs)
    return _step_from_lmfit("stress_cohesive", res, vary, list(co.index),
                            "all good cohesive points (Bo* > 0), all regimes")


# ---------------------------------------------------------------------------------------------
# the whole procedure
# ---------------------------------------------------------------------------------------------

@dataclass
class CalibrationResult:
    """Outcome of :func:`calibrate`: the step fits, the skipped steps and the provenance."""

    dataset: str
    base_name: str
    base_mu: float
    steps: dict[str, StepFit]
    skipped: dict[str, str]
    excluded: dict[str, int]
    n_rows: int
    code_version: str
    created: str
    options: dict[str, Any] = field(default_factory=dict)

    # -- access ---------------------------------------------------------------------------
    @property
    def fitted(self) -> dict[str, tuple[float, float | None, str]]:
        """name -> (value, stderr, step) for every fitted constant (the last step wins)."""
        out: dict[str, tuple[float, float | None, str]] = {}
        for s in STEPS:
            if s in self.steps:
                st = self.steps[s]
                for n in st.varied:
                    out[n] = (st.values[n], st.stderr.get(n), s)
        return out

    def source(self, step: str) -> str:
        """Provenance string of a constant fitted in ``step``."""
        return f"fitted: {self.dataset}, {_STEP_LABEL[step]}"

    def parameter_set(self, base: ParameterSet | None = None) -> ParameterSet:
        """The base set with the fitted constants replaced (see :func:`fitted_parameter_set`)."""
        return fitted_parameter_set(self, base=base)

    def summary(self) -> str:
        lines = [f"calibration of {self.base_name} mu={self.base_mu:g} from {self.dataset} "
                 f"({self.n_rows} rows; excluded: {self.excluded or 'none'})"]
        for s in STEPS:
            if s in self.steps:
                lines.append("  " + self.steps[s].summary())
            elif s in self.skipped:
                lines.append(f"  {_STEP_LABEL[s]}: skipped: {self.skipped[s]}")
        return "\n".join(lines)

    # -- persistence ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return _jsonable({
            "dataset": self.dataset, "base_name": self.base_name, "base_mu": self.base_mu,
            "code_version": self.code_version, "created": self.created, "n_rows": self.n_rows,
            "excluded": self.excluded, "options": self.options, "skipped": self.skipped,
            "fitted": {n: {"value": v, "stderr": e, "step": s, "source": self.source(s)}
                       for n, (v, e, s) in self.fitted.items()},
            "steps": {k: v.to_dict() for k, v in self.steps.items()},
        })

    def save(self, path: str | Path) -> Path:
        """Write the fit as JSON (values, errors, correlations, selections, provenance)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n")
        return path

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "CalibrationResult":
        return cls(dataset=d["dataset"], base_name=d["base_name"], base_mu=float(d["base_mu"]),
                   steps={k: StepFit.from_dict(v) for k, v in d["steps"].items()},
                   skipped=dict(d.get("skipped", {})), excluded=dict(d.get("excluded", {})),
                   n_rows=int(d.get("n_rows", 0)), code_version=d.get("code_version", ""),
                   created=d.get("created", ""), options=dict(d.get("options", {})))

    @classmethod
    def load(cls, path: str | Path) -> "CalibrationResult":
        """Read a fit written by :meth:`save`."""
        return cls.from_dict(json.loads(Path(path).read_text()))


def calibrate(df, base: ParameterSet, *, dataset: str = "<in memory>",
              steps: Sequence[str] = STEPS, on_missing: str = "raise", min_share: float = 0.8,
              rel_floor: float = 0.02, phi_c_tol: float = 0.005, n_passes: int = 2,
              blend: bool = True, stress_vary: Sequence[str] = STRESS_VARY,
              fixed: Sequence[str] = (), n_particles: int | None = None,
              pool_seeds: bool = True, seed_error: Any = "measured",
              min_scatter_replicas: int = 8,
              seed_scale_with_n: bool = True) -> CalibrationResult:
    """Run the Appendix B procedure on a DEM dataset.

    Parameters
    ----------
    df : pandas.DataFrame
        Sweep rows (:func:`load_dataset`); filtered with :func:`good_points` for ``base.mu``,
        ``base.contact`` and ``base.cohesion`` (Bo* = 0 rows of any cohesion model are kept).
    base : ParameterSet
        Starting values and the constants not fitted (e.g. Table I).
    dataset : str
        Name recorded in the provenance (``data/dem/<file>``).
    steps : sequence of str
        Subset of :data:`STEPS` to run, in that order.
    on_missing : {"raise", "skip"}
        What a step with too few points or an unconstrained parameter does: raise
        :class:`CalibrationError`, or record the reason in ``result.skipped`` and keep the base
        values.  A fit that fails to converge is treated the same way.
    min_share : float
        Regime share a point needs to enter a regime fit (see the module docstring).
    rel_floor : float
        Floor of the relative pressure error in the weights.
    phi_c_tol : float
        Half-width in phi of the step-4 selection around the fitted phi_c.
    n_passes : int
        Passes of the whole procedure (1-3).  Each later pass starts from the fitted set of the
        one before: the selections use fitted shares and the held constants of the blended
        fits are the fitted ones.  Default 2.
    blend : bool
        True (default): steps 1-3 fit Eq. (10) with only the step's constants free, so the
        other terms' share (up to 1 - min_share) does not bias them.  False: the pure terms
        Eqs. (9), (7), (11) are fitted to the selected points, literally as in Appendix B.
    stress_vary : sequence of str
        Constants of Eqs. (14)-(15) fitted in step 5.
    fixed : sequence of str
        Pressure constants to hold at the base values in every step.
    n_particles : int, optional
        Use only runs of this system size (see :func:`good_points`).
    pool_seeds : bool
        Pool runs that differ only in the seed before fitting, with the replica-scatter error
        (:func:`pool_seed_replicas`; default True).
    seed_error : "measured", path, mapping or None
        Seed-to-seed relative error added in quadrature to single runs (:func:`seed_scatter`):
        "measured" (default) reads :data:`SEED_SCATTER_FILE`; None switches it off.
    min_scatter_replicas : int
        Fewer pooled replicas than this: the error is the larger of the scatter error and the
        model error (:func:`pool_seed_replicas`; default 8).
    seed_scale_with_n : bool
        Scale the table's seed-to-seed variance (measured at N = 500) to each run's number of
        particles as 1/N (:func:`seed_scatter`; default True).

    Returns
    -------
    CalibrationResult
    """
    bad = [s for s in steps if s not in STEPS]
    if bad:
        raise ValueError(f"steps: unknown {bad}; valid steps are {STEPS}")
    if on_missing not in ("raise", "skip"):
        raise ValueError(f"on_missing must be 'raise' or 'skip', got {on_missing!r}")
    if not 0.5 <= min_share < 1.0:
        raise ValueError(f"min_share must be in [0.5, 1), got {min_share}")
    if n_passes not in (1, 2, 3):
        raise ValueError(f"n_passes must be 1, 2 or 3, got {n_passes}")
    for n in ("phi_c", "chi", "eps", "alpha_qs", "alpha_int"):
        if getattr(base, n) is None:
            raise ValueError(f"base set {base.name!r} lacks {n}: a starting value is needed")
    good = good_points(df, mu=base.mu, contact=base.contact, cohesion=base.cohesion,
                       n_particles=n_particles)
    good = replica_errors(good, base, pool_seeds=pool_seeds, seed_error=seed_error,
                          min_scatter_replicas=min_scatter_replicas,
                          seed_scale_with_n=seed_scale_with_n)
    ref = base
    result = None
    for _pass in range(n_passes):
        fits: dict[str, StepFit] = {}
        skipped: dict[str, str] = {}
        for s in STEPS:
            if s not in steps:
                continue
            try:
                if s == "inertial":
                    st = fit_inertial(good, ref, min_share=min_share, rel_floor=rel_floor,
                                      blend=blend, fixed=fixed)
                elif s == "quasistatic":
                    st = fit_quasistatic(good, ref, min_share=min_share, rel_floor=rel_floor,
                                         blend=blend, fixed=fixed)
                elif s == "cohesive":
                    st = fit_cohesive(good, ref, min_share=min_share, rel_floor=rel_floor,
                                      blend=blend, fixed=fixed)
                elif s == "critical":
                    st = fit_critical(good, ref, phi_c_tol=phi_c_tol, rel_floor=rel_floor,
                                      fixed=fixed)
                elif s == "stress":
                    st = fit_stress_ratio(good, ref, vary=stress_vary)
                else:
                    st = fit_stress_ratio_cohesive(good, ref)
            except CalibrationError as exc:
                if on_missing == "raise":
                    raise
                skipped[s] = str(exc)
                continue
            fits[s] = st
            ref = dataclasses.replace(ref, **{n: st.values[n] for n in st.varied})
        result = CalibrationResult(
            dataset=str(dataset), base_name=base.name, base_mu=base.mu, steps=fits,
            skipped=skipped, excluded=dict(good.attrs.get("excluded", {})), n_rows=len(df),
            code_version=code_version(),
            created=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            options={"min_share": min_share, "rel_floor": rel_floor, "phi_c_tol": phi_c_tol,
                     "n_passes": n_passes, "blend": blend, "stress_vary": list(stress_vary),
                     "fixed": list(fixed), "steps": list(steps),
                     "n_particles": n_particles, "pool_seeds": pool_seeds,
                     "seed_error": (seed_error if seed_error is None or isinstance(
                         seed_error, Mapping) else str(seed_error)),
                     "min_scatter_replicas": min_scatter_replicas,
                     "seed_scale_with_n": seed_scale_with_n,
                     "pooled": good.attrs.get("pooled", []),
                     "seed_rel_by_regime": _seed_summary(good, min_scatter_replicas)})
    assert result is not None
    return result


def _seed_summary(good, min_scatter_replicas: int) -> dict[str, list[float]]:
    """regime -> [s_p, s_eta]: the largest used in each regime, i.e. over the single runs and
    the points pooled from fewer than ``min_scatter_replicas`` replicas (the scatter error of
    the others contains the seed part; one value per regime unless contact laws, cohesion
    models or error estimators are mixed)."""
    out: dict[str, list[float]] = {}
    if "seed_regime" not in good:
        return out
    n = good["n_replicas"].to_numpy(int)
    used = good[(n == 1) | (n < min_scatter_replicas)]
    for r, g in used.groupby("seed_regime"):
        out[str(r)] = [float(g["seed_rel_p"].max()), float(g["seed_rel_eta"].max())]
    return out
    for r, g in good.groupby("seed_regime"):
        out[str(r)] = [float(g["seed_rel_p"].max()), float(g["seed_rel_eta"].max())]
    return out


# ---------------------------------------------------------------------------------------------
# output: ParameterSet, data-file rows, comparison table
# ---------------------------------------------------------------------------------------------

def _as_result(fit: CalibrationResult | str | Path) -> CalibrationResult:
    if isinstance(fit, CalibrationResult):
        return fit
    return CalibrationResult.load(fit)


def fitted_parameter_set(fit_file_or_result: CalibrationResult | str | Path,
                         base: ParameterSet | None = None, *,
                         name: str | None = None) -> ParameterSet:
    """A ParameterSet with the fitted constants of a saved fit (``dataclasses.replace``).

    Parameters
    ----------
    fit_file_or_result : CalibrationResult or path
        The result of :func:`calibrate` or the JSON written by :meth:`CalibrationResult.save`.
    base : ParameterSet, optional
        Set whose other constants are kept (default: ``parameter_set(fit.base_name,
        fit.base_mu)``).
    name : str, optional
        Name of the new set (default: the base name).

    Returns
    -------
    ParameterSet
        Fitted constants replaced, with their standard errors in ``uncertainties`` and
        ``"fitted: <dataset>, <step>"`` in ``sources``; they are removed from ``missing``.
    """
    fit = _as_result(fit_file_or_result)
    if base is None:
        base = parameter_set(fit.base_name, fit.base_mu)
    values = {}
    unc = dict(base.uncertainties)
    src = dict(base.sources)
    missing = dict(base.missing)
    for n, (v, e, s) in fit.fitted.items():
        if n not in MODEL_CONSTANTS:
            continue
        values[n] = v
        if e is not None:
            unc[n] = e
        else:
            unc.pop(n, None)
        src[n] = fit.source(s)
        missing.pop(n, None)
    return dataclasses.replace(base, name=name or base.name, uncertainties=unc, sources=src,
                               missing=missing, **values)


def _fmt(v: float, e: float | None) -> tuple[str, str]:
    if e is None or not np.isfinite(e) or e <= 0:
        return f"{v:.4g}", ""
    digits = max(0, -int(math.floor(math.log10(e))) + 1)
    return f"{v:.{digits}f}", f"{e:.{digits}f}"


def parameter_rows(fit_file_or_result: CalibrationResult | str | Path,
                   base: ParameterSet | None = None, *, names: Iterable[str] | None = None
                   ) -> list[dict[str, str]]:
    """Rows for ``cohesive_rheology/data/parameter_sets.csv`` from a fit.

    One row per fitted constant (or per ``names``), columns set, mu, name, value, uncertainty,
    source ("fitted: data/dem/<file>, <step>"), note.
    """
    fit = _as_result(fit_file_or_result)
    if base is None:
        base = parameter_set(fit.base_name, fit.base_mu)
    fitted = fit.fitted
    rows = []
    for n in (names or [m for m in MODEL_CONSTANTS if m in fitted]):
        if n not in fitted:
            continue
        v, e, s = fitted[n]
        val, unc = _fmt(v, e)
        st = fit.steps[s]
        note = (f"{st.n_points} DEM points; reduced chi^2 {st.redchi:.2g}; selection: "
                f"{st.selection}")
        rows.append({"set": base.name, "mu": f"{base.mu:g}", "name": n, "value": val,
                     "uncertainty": unc, "source": fit.source(s),
                     "note": note})
    return rows


def write_parameter_rows(rows: Sequence[Mapping[str, str]], path: str | Path) -> Path:
    """Write :func:`parameter_rows` as CSV with the header of the package data file."""
    import csv

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=["set", "mu", "name", "value", "uncertainty", "source",
                                           "note"])
        w.writeheader()
        for r in rows:
            w.writerow(r)
    return path


def comparison_table_multi(fits: Mapping[str, CalibrationResult | str | Path],
                           reference: ParameterSet) -> str:
    """Markdown table of several fits (e.g. two system sizes) against the reference (Table I).

    For each fit a column "value ± error" and a column "difference / combined error".
    """
    res = {k: _as_result(v) for k, v in fits.items()}
    head = "| constant | " + " | ".join(f"{k} | {k}: diff / err" for k in res) + " | Table I |"
    lines = [head, "|" + "---|" * (2 + 2 * len(res))]
    names = [n for n in MODEL_CONSTANTS if any(n in r.fitted for r in res.values())]
    for n in names:
        rv = getattr(reference, n)
        re_ = reference.uncertainties.get(n)
        cells = []
        for r in res.values():
            if n not in r.fitted:
                cells += ["-", "-"]
                continue
            v, e, _ = r.fitted[n]
            val, unc = _fmt(v, e)
            cells.append(f"{val} ± {unc}" if unc else val)
            if rv is None:
                cells.append("-")
            else:
                comb = math.sqrt((e or 0.0) ** 2 + (re_ or 0.0) ** 2)
                cells.append(f"{(v - rv) / comb:+.1f}" + ("" if re_ else "*") if comb > 0
                             else "-")
        ref_s = ("missing (illegible)" if rv is None else
                 (f"{rv:g} ± {re_:g}" if re_ else f"{rv:g}"))
        lines.append(f"| `{n}` | " + " | ".join(cells) + f" | {ref_s} |")
    lines.append("")
    lines.append("\\* Table I prints no uncertainty for this constant: difference in units of "
                 "our standard error alone.")
    return "\n".join(lines)


def comparison_table_markdown(fit_file_or_result: CalibrationResult | str | Path,
                              reference: ParameterSet | None = None) -> str:
    """Markdown table: our fitted constants against the reference (Table I).

    Columns: constant, ours (value ± standard error), Table I (value ± uncertainty where printed),
    difference, and the difference in units of the combined error sqrt(e_ours^2 + e_ref^2)
    (ours alone where Table I prints no uncertainty; '-' where the reference lacks the value).
    """
    fit = _as_result(fit_file_or_result)
    if reference is None:
        reference = parameter_set(fit.base_name, fit.base_mu).published()
    lines = ["| constant | ours | Table I | ours - Table I | difference / combined error | "
             "step (points) |", "|---|---|---|---|---|---|"]
    for n in MODEL_CONSTANTS:
        if n not in fit.fitted:
            continue
        v, e, s = fit.fitted[n]
        val, unc = _fmt(v, e)
        ours = f"{val} ± {unc}" if unc else val
        rv = getattr(reference, n)
        re_ = reference.uncertainties.get(n)
        if rv is None:
            ref_s, diff, nsig = "missing (illegible)", "-", "-"
        else:
            ref_s = f"{rv:g} ± {re_:g}" if re_ else f"{rv:g} (no error printed)"
            d = v - rv
            comb = math.sqrt((e or 0.0) ** 2 + (re_ or 0.0) ** 2)
            diff = f"{d:+.3g}"
            nsig = f"{d / comb:+.1f}" + ("" if re_ else " (ours only)") if comb > 0 else "-"
        st = fit.steps[s]
        lines.append(f"| `{n}` | {ours} | {ref_s} | {diff} | {nsig} | {s} ({st.n_points}) |")
    return "\n".join(lines)
