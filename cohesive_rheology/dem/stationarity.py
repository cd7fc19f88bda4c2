"""Is an averaging window stationary, where should it start, and when may a run stop?

* :func:`drift_test` -- Geweke's comparison of the first and last parts of a window, with
  the error from the correlation model of :func:`.statistics.model_sem`.
* :func:`mser_truncation` -- the MSER-5 truncation point of a transient.
* :func:`choose_window` -- the averaging window of a run (fixed, or moved by MSER when it
  drifts); :func:`stop_check` and :func:`check_due` -- the stop rule both engines apply and
  the sample counts at which they apply it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .statistics import (BlockAverage, block_average, blocking_levels, integrated_time,
                         kww_var_of_means, model_sem)

__all__ = [
    "DRIFT_ALPHA",
    "DRIFT_DETREND",
    "DRIFT_ERR_LOGVAR",
    "DRIFT_FIRST",
    "DRIFT_LAST",
    "DRIFT_MIN_DOF",
    "MSER_BATCH",
    "TRANSIENT_MODES",
    "DriftTest",
    "WindowChoice",
    "check_due",
    "choose_window",
    "drift_test",
    "mser_truncation",
    "stop_check",
]

#: Two-sided level of :func:`drift_test`: a window whose drift exceeds the ``1 - alpha/2``
#: quantile of Student's t (``nu = max(n_eff / 6, 4)`` of the reference part) is not
#: stationary.  0.0027 is the 3-sigma level of a Gaussian (``z_crit`` 3.3 for windows 200
#: correlation times long, 4.2 for 50, 6.6 for 8-15).  False-alarm rates on stationary series:
#: docs/validation/dem.md, "Transients" (``validation/studies/dem_transient.py``).
DRIFT_ALPHA = 0.0027
#: Fractions of the window compared by :func:`drift_test` (Geweke 1992: first 10 %, last 50 %).
DRIFT_FIRST = 0.1
DRIFT_LAST = 0.5
#: Degree of the polynomial trend removed from the reference part before its error is fitted.
DRIFT_DETREND = 2
#: ``n_eff Var(ln delta_err / sd(delta))`` of :func:`drift_test`'s fitted error: its relative
#: scatter from window to window, set from stationary AR(1) series 4-200 correlation times long
#: (``n_eff_var_ln_err`` in ``data/dem_transient.json``; docs/validation/dem.md).  It sets the
#: degrees of freedom of the test, ``nu = n_eff / (2 DRIFT_ERR_LOGVAR)`` (Satterthwaite:
#: ``nu = 2 / Var(ln err^2)``).
DRIFT_ERR_LOGVAR = 3.0
#: Fewest degrees of freedom of :func:`drift_test` (critical z at most 6.6): the lower tail of
#: the fitted error, the one that makes false alarms, is taken no heavier than that of
#: Student's t with 4 degrees of freedom (the measured quantiles are in docs/validation/dem.md).
DRIFT_MIN_DOF = 4.0
#: Batch size (samples) of the MSER truncation rule (MSER-5, White et al. 2000).
MSER_BATCH = 5
#: Transient modes of ``run`` and :func:`choose_window`.
TRANSIENT_MODES = ("fixed", "auto")


@dataclass(frozen=True)
class DriftTest:
    """Geweke-type stationarity test of an averaging window (see :func:`drift_test`).

    Attributes
    ----------
    delta : float
        ``mean(last part) - mean(first part)`` (units of the series).
    delta_err : float
        Standard error of ``delta`` for a stationary series with the correlation fitted to the
        blocking curve of the detrended reference part (covariance of the two parts included).
    z : float
        ``delta / delta_err`` (nan when not tested).
    rel : float
        ``delta / |mean|`` of the whole window: the relative drift.
    p_value : float
        Two-sided p-value of ``z`` (Student's t with ``dof`` degrees of freedom).
    stationary : bool or None
        ``|z| <= z_crit``; None when the window cannot be tested (fewer than 16 samples, or
        non-finite ones).
    dof : float
        Degrees of freedom of the error, ``n_eff / (2 DRIFT_ERR_LOGVAR)`` (``n_eff / 6``; at
        least :data:`DRIFT_MIN_DOF`): how well the fitted error is itself determined.
    z_crit : float
        The critical value used, ``t_{1 - alpha/2}(dof)``.
    n_eff : float
        Independent samples of the reference under the fitted model, ``(n - a)^2 / S(n - a)``.
    """

    delta: float
    delta_err: float
    z: float
    rel: float
    p_value: float
    stationary: bool | None
    dof: float = math.nan
    z_crit: float = math.nan
    n_eff: float = math.nan


def _pair_sums(corr: tuple[float, float, float], lengths: np.ndarray, n: int) -> np.ndarray:
    """``S(m) = sum_{i,j < m} rho(|i - j|) = m^2 Var(mean of m) / sigma^2`` for each ``m`` in
    ``lengths`` (0 allowed), for the correlation ``corr = (T, beta, omega)``."""
    t_rel, beta, om = corr
    m = np.asarray(lengths, dtype=int)
    out = np.zeros(m.shape)
    pos = m > 0
    if pos.any():
        v = kww_var_of_means(t_rel, beta, m[pos], max(n, 2), om)
        out[pos] = m[pos].astype(float) ** 2 * v
    return out


def drift_test(x: np.ndarray, *, first: float = DRIFT_FIRST, last: float = DRIFT_LAST,
               alpha: float = DRIFT_ALPHA) -> DriftTest:
    """Is the window stationary?  Geweke's comparison of its first and last parts.

    Geweke's (1992) diagnostic compares the mean of the first ``first`` (10 %) of a series with
    that of the last ``last`` (50 %): ``z = (mean_B - mean_A) / sqrt(Var(mean_A) + Var(mean_B)
    - 2 Cov)``, standard normal for a stationary series.  Geweke estimates each variance from
    the spectral density at zero frequency of its own part, which needs parts many correlation
    times long; a 2-strain DEM window holds only a few.  Here the variances and the covariance
    come from the correlation model ``rho(t) = exp(-(t/T)^beta) cos(omega t/T)`` fitted to the
    blocking curve (:func:`.statistics.model_sem`) of the window after its first part, less
    its least-squares quadratic trend (:data:`DRIFT_DETREND`), with the exact expectation of
    the blocking curve of such a detrended stationary series: for contiguous parts
    ``A = [0, a)``, ``B = [b, n)``, with ``S(m) = sum_{i,j<m} rho(|i-j|)``,
    ``Cov(sum_A, sum_B) = sigma^2 [S(n) - S(b) - S(n - a) + S(b - a)] / 2``.  Leaving the
    first part and the trend out of the fit keeps a drift from inflating the error it is
    measured against (a fit reads a trend as a long correlation time).

    The z-score is compared with Student's t at the two-sided level ``alpha``, with degrees of
    freedom that say how well the error itself is determined: ``nu = max(n_eff / (2 k), 4)``
    with ``n_eff = (n - a)^2 / S(n - a)`` the independent samples of the reference under the
    fitted model and ``k =`` :data:`DRIFT_ERR_LOGVAR` ``= 3`` (Satterthwaite's
    ``nu = 2 / Var(ln err^2)`` for ``Var(ln err) = k / n_eff``), at least
    :data:`DRIFT_MIN_DOF`: the fitted error scatters from window to window as if estimated
    from ``n_eff / 6`` independent samples.  Windows that the fit reads as long-correlated (a
    large error) get the floor of 4 dof; a drift must then exceed 6.6 of its errors.  False
    alarms and power on synthetic series: docs/validation/dem.md, "Transients".

    Parameters
    ----------
    x : array_like, shape (n,)
        Equally spaced samples of the averaging window.
    first, last : float
        Fractions of the window at its start and end that are compared, ``first + last <= 1``.
    alpha : float
        Two-sided level, in (0, 1) (default :data:`DRIFT_ALPHA`).

    Returns
    -------
    DriftTest

    References
    ----------
    J. Geweke, in Bayesian Statistics 4, eds. J. M. Bernardo et al. (Oxford, 1992), p. 169.

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.dem import drift_test
    >>> x = np.random.default_rng(5).normal(size=400)
    >>> drift_test(x).stationary
    True
    >>> drift_test(x + np.linspace(3.0, 0.0, 400)).stationary      # a decay of 3 sd
    False
    """
    if not (0 < first < 1 and 0 < last < 1 and first + last <= 1 + 1e-12):
        raise ValueError(f"first and last must be in (0, 1) with first + last <= 1, got "
                         f"first={first}, last={last}")
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    x = np.asarray(x, dtype=float).ravel()
    n = x.size
    nan = math.nan
    if n < 16 or not np.isfinite(x).all():  # no verdict (a nan is not a drift)
        return DriftTest(nan, nan, nan, nan, nan, None)
    a = max(1, round(first * n))
    nb = max(1, round(last * n))
    b = n - nb
    if b < a:
        b = a
        nb = n - b
    delta = float(x[b:].mean() - x[:a].mean())
    mean = float(x.mean())
    rel = delta / abs(mean) if mean != 0 else nan
    # the reference for the error: the window after its first part, less its quadratic trend,
    # fitted with the blocking-curve expectation of a detrended stationary series
    r = x[a:]
    tt = np.linspace(-1.0, 1.0, r.size)
    r = r - np.polyval(np.polyfit(tt, r, DRIFT_DETREND), tt)
    var_r = float(r.var(ddof=1))
    if not var_r > 0 or not math.isfinite(var_r):
        exact = delta == 0.0
        return DriftTest(delta, 0.0, 0.0 if exact else math.inf, rel, 1.0 if exact else 0.0, exact)
    ls, bs, s2, _ = blocking_levels(r)
    sem_ref, _, corr = model_sem(r, ls, bs, s2, integrated_time(r), detrended=DRIFT_DETREND)
    # s_m = S(m) for the lengths m named
    s_n, s_a, s_nb, s_b, s_na, s_ba = _pair_sums(corr, np.array([n, a, nb, b, n - a, b - a]), n)
    # independent samples of the reference under the fitted model, (n - a)^2 / S(n - a): not
    # var_r / sem_ref^2, whose sample variance of a detrended short series is biased low
    n_eff = (n - a) ** 2 / s_na
    sig2 = sem_ref**2 * n_eff  # the model's variance (sem_ref of the reference)
    cov = 0.5 * (s_n - s_b - s_na + s_ba)
    var = sig2 * (s_a / a**2 + s_nb / nb**2 - 2.0 * cov / (a * nb))
    err = math.sqrt(max(var, 0.0))
    z = delta / err if err > 0 else (0.0 if delta == 0 else math.copysign(math.inf, delta))
    from scipy.stats import t as student_t

    # the error is itself fitted, and poorly determined in short windows: Satterthwaite's
    # nu = 2 / Var(ln err^2) with Var(ln err) = DRIFT_ERR_LOGVAR / n_eff, not n_eff - 1
    # (which would treat err as well determined as the variance of n_eff samples)
    dof = max(float(n_eff) / (2.0 * DRIFT_ERR_LOGVAR), DRIFT_MIN_DOF)
    z_crit = float(student_t.ppf(1.0 - 0.5 * alpha, dof))
    pval = float(2.0 * student_t.sf(abs(z), dof))
    return DriftTest(delta, err, float(z), rel, pval, bool(abs(z) <= z_crit), dof, z_crit,
                     float(n_eff))


def mser_truncation(x: np.ndarray, *, batch: int = MSER_BATCH, max_frac: float = 0.5) -> int:
    """Truncation point of the MSER rule: the number of initial samples to discard.

    White's (1997) marginal standard error rule chooses the truncation ``d`` that minimises
    ``MSER(d) = sum_{j >= d} (y_j - mean(y_d..))^2 / (k - d)^2``, the squared standard error of
    the mean of what remains if the remaining samples were independent; MSER-5 (White, Cobb &
    Spratt 2000) applies it to the means ``y_j`` of batches of 5 samples.  The bias of a
    transient raises the spread; discarding data raises ``1/(k - d)``: the minimum balances the
    two.  As usual, ``d`` is searched in the first ``max_frac`` (half) of the series only (the
    statistic is erratic near the end).

    Parameters
    ----------
    x : array_like, shape (n,)
        The series from the earliest admissible start.
    batch : int
        Batch size (samples), >= 1.
    max_frac : float
        Largest fraction of the series that may be discarded, in (0, 1).

    Returns
    -------
    int
        Samples to discard (a multiple of ``batch``; 0 for series shorter than 4 batches).

    References
    ----------
    K. P. White Jr., Simulation 69, 323 (1997); K. P. White Jr., M. J. Cobb and S. C. Spratt,
    Proc. 2000 Winter Simulation Conference, p. 755.

    Examples
    --------
    A transient decaying over the first 50 samples:

    >>> import numpy as np
    >>> from cohesive_rheology.dem.stationarity import mser_truncation
    >>> x = np.random.default_rng(6).normal(size=500) + 5.0 * np.exp(-np.arange(500) / 10.0)
    >>> 20 <= mser_truncation(x) <= 80
    True
    """
    if isinstance(batch, bool) or not isinstance(batch, (int, np.integer)) or batch < 1:
        raise ValueError(f"batch must be a positive integer, got {batch!r}")
    if not 0 < max_frac < 1:
        raise ValueError(f"max_frac must be in (0, 1), got {max_frac}")
    x = np.asarray(x, dtype=float).ravel()
    k = x.size // batch
    if k < 4:
        return 0
    y = x[: k * batch].reshape(k, batch).mean(axis=1)
    # tail sums from each d: S1(d) = sum_{j>=d} y_j, S2(d) = sum_{j>=d} y_j^2
    s1 = np.cumsum(y[::-1])[::-1]
    s2 = np.cumsum((y * y)[::-1])[::-1]
    m = k - np.arange(k)
    ss = np.maximum(s2 - s1 * s1 / m, 0.0)
    d_max = max(0, min(int(max_frac * k), k - 2))
    stat = ss[: d_max + 1] / m[: d_max + 1] ** 2
    return int(np.argmin(stat)) * batch


@dataclass(frozen=True)
class WindowChoice:
    """The averaging window chosen by :func:`choose_window`.

    Attributes
    ----------
    start : int
        Index of the first sample of the window.
    transient_strain : float
        Strain discarded before the window: the minimum transient, or with a truncation the
        strain of the last discarded sample.
    pressure, shear_stress : BlockAverage
        Averages of p and tau over the window.
    drift_pressure, drift_shear_stress : DriftTest
        Stationarity tests of p and tau over the window.
    truncated : bool
        Whether the automatic transient discarded more than the minimum transient.
    """

    start: int
    transient_strain: float
    pressure: BlockAverage
    shear_stress: BlockAverage
    drift_pressure: DriftTest
    drift_shear_stress: DriftTest
    truncated: bool

    @property
    def stationary(self) -> bool | None:
        """Both p and tau pass :func:`drift_test` (False if either fails; else None if either
        could not be tested)."""
        v = (self.drift_pressure.stationary, self.drift_shear_stress.stationary)
        if False in v:
            return False
        if None in v:
            return None
        return True

    @property
    def rel_err(self) -> float:
        """Larger of the relative errors of p and tau."""
        return max(self.pressure.rel_err, self.shear_stress.rel_err)


def choose_window(strain: np.ndarray, pressure: np.ndarray, shear_stress: np.ndarray, *,
                  transient_strain: float, transient: str = "fixed",
                  test: bool = True) -> WindowChoice:
    """Averaging window of a run: after a minimum transient, and with ``"auto"`` after the
    MSER truncation point when the window drifts.

    ``"fixed"``: the samples with ``strain >= transient_strain``, tested by :func:`drift_test`.
    ``"auto"``: the same; if p or tau drifts (:func:`drift_test`), the start moves on to the
    later of the MSER-5 truncation points (:func:`mser_truncation`) of p and tau in that
    window (at most half of it is discarded) and the shorter window is tested again.  Both
    engines' run loops (the stop decision) and :func:`result_from_samples` call this, so the
    window a run stops on is the window it reports.

    Parameters
    ----------
    strain : array_like, shape (n,)
        Strain of each sample.
    pressure, shear_stress : array_like, shape (n,)
        p and tau of each sample.
    transient_strain : float
        Minimum transient: strain discarded in any case.
    transient : {"fixed", "auto"}
        Window rule.
    test : bool
        Run :func:`drift_test` (always with ``"auto"``); without, the drift fields are
        untested (``stationary`` None) -- the stop rule of a fixed window needs only the errors.

    Returns
    -------
    WindowChoice

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.dem import choose_window
    >>> strain = np.linspace(0.01, 4.0, 400)
    >>> p = 1.0 + 0.01 * np.random.default_rng(7).normal(size=400)
    >>> w = choose_window(strain, p, 0.4 * p, transient_strain=2.0)
    >>> int(w.start), w.truncated, w.stationary
    (199, False, True)
    """
    if transient not in TRANSIENT_MODES:
        raise ValueError(f"transient must be one of {TRANSIENT_MODES}, got {transient!r}")
    strain = np.asarray(strain, dtype=float).ravel()
    p = np.asarray(pressure, dtype=float).ravel()
    tau = np.asarray(shear_stress, dtype=float).ravel()
    if not strain.size == p.size == tau.size:
        raise ValueError(f"strain, pressure and shear_stress must have the same length, got "
                         f"{strain.size}, {p.size}, {tau.size}")
    if strain.size == 0:
        raise ValueError("no samples to average")
    idx = np.flatnonzero(strain >= transient_strain - 1e-12)
    start = int(idx[0]) if idx.size else strain.size - 1

    untested = DriftTest(math.nan, math.nan, math.nan, math.nan, math.nan, None)
    run_test = test or transient == "auto"

    def test_at(i0: int) -> tuple[BlockAverage, BlockAverage, DriftTest, DriftTest]:
        bp = block_average(p[i0:])
        bt = block_average(tau[i0:])
        if not run_test:
            return bp, bt, untested, untested
        return bp, bt, drift_test(p[i0:]), drift_test(tau[i0:])

    bp, bt, dp, dt = test_at(start)
    truncated = False
    if transient == "auto" and (dp.stationary is False or dt.stationary is False):
        cut = max(mser_truncation(p[start:]), mser_truncation(tau[start:]))
        if cut > 0:
            start += cut
            truncated = True
            bp, bt, dp, dt = test_at(start)
    t_strain = float(strain[start - 1]) if truncated else float(max(transient_strain, 0.0))
    return WindowChoice(start, t_strain, bp, bt, dp, dt, truncated)


def check_due(n_rows: int, n_prev: int | None = None) -> bool:
    """Whether a run loop checks its stop rule (``target_rel_err``, ``transient="auto"``) now.

    Every 10 samples up to 200, then every 5-10 % of the samples (the interval ``k`` doubles
    with each doubling of the series), so that the error analysis (10-25 ms per call) costs a
    bounded fraction of a run, at the price of stopping up to 10 % (typically 4 %) later than
    needed.  Due when a multiple of ``k`` lies in ``(n_prev, n_rows]``: the built-in engine
    asks after every sample (``n_prev = n_rows - 1``, the default), the LAMMPS driver after
    every chunk of samples (``n_prev`` = the count at the previous chunk).  A function of the
    sample counts alone: a resumed run checks at the same samples as an uninterrupted one.
    Both engines call it, so they check on the same schedule.

    Examples
    --------
    >>> from cohesive_rheology.dem.stationarity import check_due
    >>> [n for n in range(1, 100) if check_due(n)]
    [10, 20, 30, 40, 50, 60, 70, 80, 90]
    >>> [n for n in range(400, 500) if check_due(n)]
    [400, 440, 480]
    """
    n_prev = n_rows - 1 if n_prev is None else n_prev
    if n_rows < 10 or n_rows <= n_prev:
        return False
    k = 10
    while n_rows >= 20 * k:
        k *= 2
    return n_rows // k > max(n_prev, 0) // k


def stop_check(strain: np.ndarray, pressure: np.ndarray, shear_stress: np.ndarray, *,
               transient_strain: float, target_rel_err: float | None,
               transient: str = "fixed") -> tuple[bool, str, WindowChoice]:
    """The stop rule both engines apply once the minimum strain is run.

    Stop when the window of :func:`choose_window` has relative errors of p and tau below
    ``target_rel_err`` (if given) and, with ``transient="auto"``, passes the stationarity test
    (:attr:`WindowChoice.stationary` not False).  A window that drifted and whose MSER cut left
    too few samples to test (``truncated`` and ``stationary`` None) does not stop an auto run:
    it goes on until the cut window can be tested (or to ``max_strain``).  Returns ``(stop,
    reason, window)`` with ``reason`` ``"target_rel_err"`` or ``"stationary"`` (empty when not
    stopping).

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.dem.stationarity import stop_check
    >>> strain = np.linspace(0.01, 4.0, 400)
    >>> p = 1.0 + 0.01 * np.random.default_rng(7).normal(size=400)
    >>> stop_check(strain, p, 0.4 * p, transient_strain=2.0, target_rel_err=0.01)[:2]
    (True, 'target_rel_err')
    """
    w = choose_window(strain, pressure, shear_stress, transient_strain=transient_strain,
                      transient=transient, test=transient == "auto")
    err_ok = target_rel_err is None or w.rel_err < target_rel_err
    stat_ok = transient != "auto" or w.stationary is True or (
        w.stationary is None and not w.truncated)
    if err_ok and stat_ok:
        return True, ("target_rel_err" if target_rel_err is not None else "stationary"), w
    return False, "", w

