"""Results of a shear run, and the statistics both engines share.

* :func:`block_average` — mean and standard error of a correlated time series from the
  Flyvbjerg-Petersen blocking curve: its plateau (automatic choice of Jonsson 2018) for long
  series, a fit of its expected shape for series only a few correlation times long.
* :func:`ratio_average` — a ratio of means (e.g. ``eta = tau / p``) with its error by the
  delta method, correlations between numerator and denominator included.
* :func:`homogeneity` — the Appendix A verdict from velocity and volume-fraction profiles.
* :func:`result_from_samples` — builds a :class:`ShearResult` from sampled time series; the
  built-in engine and the LAMMPS backend both call it, so the two report identical statistics.

References
----------
H. Flyvbjerg and H. G. Petersen, J. Chem. Phys. 91, 461 (1989).
M. Jonsson, Phys. Rev. E 98, 043304 (2018).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..provenance import code_version
from .scene import Scene

__all__ = [
    "DRIFT_ALPHA",
    "HOMOGENEITY_PHI_TOL",
    "HOMOGENEITY_VELOCITY_TOL",
    "SAMPLE_KEYS",
    "TRANSIENT_MODES",
    "BlockAverage",
    "DriftTest",
    "ShearResult",
    "WindowChoice",
    "block_average",
    "check_due",
    "choose_window",
    "code_version",
    "drift_test",
    "homogeneity",
    "integrated_time",
    "mser_truncation",
    "ratio_average",
    "result_from_samples",
    "stop_check",
]

#: Appendix A verdict: the run is inhomogeneous when, in any averaging window, the rms deviation
#: of the binned mean streaming velocity from the imposed linear profile exceeds this fraction of
#: ``gdot L_z`` (a fully localised band gives about 0.29).
HOMOGENEITY_VELOCITY_TOL = 0.08
#: ... or when the rms deviation of the binned volume fraction from its mean exceeds this
#: fraction of phi (agglomerates, density bands).
HOMOGENEITY_PHI_TOL = 0.08

#: Keys of the sample dict accepted by :func:`result_from_samples` (all arrays over samples).
SAMPLE_KEYS = (
    "strain",  # (n,) accumulated shear strain gdot t at each sample
    "stress",  # (n, 3, 3) stress (pressure) tensor of Eq. (5), compression positive, scaled units
    "coordination",  # (n,) Z = 2 * contacts / N (contacts with overlap)
    "z2",  # (n,) Z_2: mean coordination of particles with >= 2 contacts
    "z_ext",  # (n,) contacts in the extension quadrants (n_x n_z > 0), per particle, x2
    "z_com",  # (n,) contacts in the compression quadrants (n_x n_z < 0), per particle, x2
    "overlap",  # (n,) mean overlap delta/d over contacts
    "temperature",  # (n,) granular temperature <|v'|^2>/3 (scaled)
    "velocity_profile",  # (n, nbins) mean x-velocity minus the linear profile / (gdot L_z)
    "phi_profile",  # (n, nbins) volume fraction in z bins
)


# ---------------------------------------------------------------------------- blocking
@dataclass(frozen=True)
class BlockAverage:
    """Mean and standard error of a correlated series.

    Attributes
    ----------
    mean : float
        Sample mean.
    sem : float
        Standard error of the mean, correlations accounted for (see :func:`block_average`).
    n_samples : int
        Samples used.
    level : int
        Blocking level of the plateau (block length ``2**level`` samples), or of the coarsest
        level with at least 8 blocks when there is no plateau.
    n_eff : float
        Effective number of independent samples, ``var / sem^2`` (about ``n / tau_int``).
    converged : bool
        Whether the series is long enough for a model-free error: Jonsson's test passed, no
        coarser level (with at least 8 blocks) gives a significantly larger error, and the
        series is longer than 50 integrated autocorrelation times.  False means the error
        comes from the correlation model fitted to the blocking curve (``method = "model"``):
        unbiased on average for the series measured in this project, but itself uncertain by
        about ``1 / sqrt(n_eff)``; run longer for a firm error.
    method : str
        ``"blocking"`` (plateau of the blocking curve, long series) or ``"model"`` (fit of the
        expected blocking curve, short series), ``"naive"`` for fewer than 8 samples.
    """

    mean: float
    sem: float
    n_samples: int
    level: int
    n_eff: float
    converged: bool
    method: str = "blocking"

    @property
    def rel_err(self) -> float:
        """``sem / |mean|`` (inf for a zero mean)."""
        return self.sem / abs(self.mean) if self.mean != 0 else math.inf


def _blocking_levels(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Flyvbjerg-Petersen blocking over the whole series.

    At each level neighbouring block means are averaged in pairs; when a level has an odd
    number of blocks its oldest block is dropped first.  Returns, per level with at least two
    blocks, the block length ``L``, the number of blocks ``b``, the second moment
    ``s2 = sum (B - mean_B)^2 / b`` and the lag-1 autocovariance ``gamma`` of the blocks.
    """
    y = np.asarray(x, dtype=float)
    ls, bs, s2s, gs = [], [], [], []
    length = 1
    while y.size >= 2:
        m = y.size
        dev = y - y.mean()
        ls.append(length)
        bs.append(m)
        s2s.append(float(dev @ dev) / m)
        gs.append(float(dev[:-1] @ dev[1:]) / m)
        if m % 2:
            y = y[1:]
        y = 0.5 * (y[0::2] + y[1::2])
        length *= 2
    return np.array(ls), np.array(bs, dtype=float), np.array(s2s), np.array(gs)


def _kww_var_of_means(t_rel: float, beta: float, lengths: np.ndarray, n: int,
                      omega: float = 0.0) -> np.ndarray:
    """``Var(mean of L consecutive samples) / sigma^2`` for
    ``rho(t) = exp(-(t/T)^beta) cos(omega t / T)``.

    ``(1/L) [1 + 2 sum_{t=1}^{L-1} (1 - t/L) rho(t)]`` for each ``L`` in ``lengths``
    (``lengths <= n``), with ``T = t_rel`` in samples.
    """
    t = np.arange(1, n, dtype=float)
    with np.errstate(over="ignore", under="ignore"):
        rho = np.exp(-((t / t_rel) ** beta))
        if omega:
            rho = rho * np.cos(omega * t / t_rel)
    a = np.concatenate(([0.0], np.cumsum(rho)))
    b = np.concatenate(([0.0], np.cumsum(t * rho)))
    lengths = np.asarray(lengths, dtype=int)
    lf = lengths.astype(float)
    v = (1.0 + 2.0 * a[lengths - 1] - 2.0 * b[lengths - 1] / lf) / lf
    return np.maximum(v, 1e-300)


def _block_means(y: np.ndarray, length: int, blocks: int) -> np.ndarray:
    """Means of the last ``blocks`` blocks of ``length`` samples (the blocks of
    :func:`_blocking_levels` at that level)."""
    m = length * blocks
    return y[y.size - m:].reshape(blocks, length).mean(axis=1)


def _model_sem(x: np.ndarray, ls: np.ndarray, bs: np.ndarray, s2: np.ndarray,
               integrated: float, oscillating: bool = False, detrended: int = 0
               ) -> tuple[float, float, tuple[float, float, float]]:
    """Standard error from a correlation model fitted to the blocking curve.

    For a stationary series with autocovariance ``c(t) = sigma^2 rho(t)`` the blocking
    estimate at block length ``L`` (``b`` blocks, ``m = b L`` samples) has the exact
    expectation ``E[s2_L / (b - 1)] = [Var(B_L) - Var(mean_m)] / (b - 1)`` -- below the
    target ``Var(mean_n)`` by about ``tau_int (b + 1) / (2 n)`` relative, which is what makes
    plain blocking too small for series only a few correlation times long.  The model
    ``rho(t) = exp(-(t/T)^beta)`` (``0.3 <= beta <= 2``: stretched to compressed exponential;
    ``beta = 1`` is AR(1)) is fitted to the observed curve by weighted least squares in
    ``log`` (weights ``(b - 1)/2``, the inverse variance of ``log s2_L``), with ``T <= n / 4``
    (longer correlations cannot be resolved), and the error is the model's ``Var(mean_n)``.
    With ``oscillating`` the model has a factor ``cos(omega t / T)`` (``0 <= omega <= 3``)
    for series with an anticorrelated lobe, such as the linearised stress ratio.

    With ``detrended = k > 0``, ``x`` is the residual ``P y`` of a stationary series ``y``
    after its least-squares polynomial of degree ``k`` (``P = I - U U^T`` with ``U`` the
    orthonormal polynomials of degree 1..k, besides the mean), and the expectation includes
    the trend removal: with ``R = A P y`` the block means (operator ``A``) and ``C`` the
    correlation matrix, ``E[sum (R - mean R)^2] = b [v(L) - v(m)]
    - 2 sum_j [G_j.K_j - sum G_j sum K_j / b] + sum_jl Q_jl [G_j.G_l - sum G_j sum G_l / b]``
    (units of sigma^2), ``G_j = A u_j``, ``K_j = A C u_j``, ``Q = U^T C U``.  The error
    returned is still that of the mean of the stationary ``y``.

    Returns ``(sem, tau_int, (T, beta, omega))`` with ``tau_int = n sem^2 / sigma^2`` in
    samples and the fitted shape of ``rho``.
    """
    from scipy.optimize import least_squares

    n = x.size
    keep = bs >= 2
    ls, bs, s2 = ls[keep], bs[keep], s2[keep]
    v_obs = s2 / (bs - 1.0)  # sum (B - mean_B)^2 / (b (b - 1)): the blocking estimate
    ok = v_obs > 0
    ls, bs, v_obs = ls[ok], bs[ok], v_obs[ok]
    ms = (ls * bs).astype(int)
    w = np.sqrt((bs - 1.0) / 2.0)
    var0 = float(x.var(ddof=1))
    t_max = max(n / 4.0, 1.0)
    free_beta = ls.size >= 5
    osc = oscillating and ls.size >= 6

    def shape(p: np.ndarray) -> tuple[float, float, float]:
        return (math.exp(p[1]), p[2] if free_beta else 1.0,
                p[-1] if osc else 0.0)

    lm = np.concatenate((ls, ms))  # both length sets in one pass over the correlation sums
    nl = ls.size
    if detrended:
        from scipy.fft import irfft, next_fast_len, rfft

        tt = np.linspace(-1.0, 1.0, n)
        basis, _ = np.linalg.qr(np.vander(tt, detrended + 1, increasing=True))
        u_cols = basis[:, 1:]  # orthonormal polynomials of degree 1..k (orthogonal to 1)
        nk = u_cols.shape[1]
        # per level: block means of the basis (b, k), their sums and Gram matrices
        g_lv = [np.stack([_block_means(u_cols[:, j], int(L), int(b)) for j in range(nk)], 1)
                for L, b in zip(ls, bs)]
        g_sum = [g.sum(axis=0) for g in g_lv]
        g_gram = [g.T @ g - np.outer(gs, gs) / b for g, gs, b in zip(g_lv, g_sum, bs)]
        lags = np.arange(n, dtype=float)
        nfft = next_fast_len(3 * n - 2, real=True)
        u_hat = rfft(u_cols, n=nfft, axis=0)  # C u = rho-kernel * u, by FFT

    def model(p: np.ndarray) -> np.ndarray:
        t_rel, beta, om = shape(p)
        v = _kww_var_of_means(t_rel, beta, lm, n, om)
        e = np.maximum(v[:nl] - v[nl:], 1e-300)
        if detrended:
            with np.errstate(over="ignore", under="ignore"):
                rho = np.exp(-((lags / t_rel) ** beta))
                if om:
                    rho = rho * np.cos(om * lags / t_rel)
            kern_hat = rfft(np.concatenate((rho[:0:-1], rho)), n=nfft)
            cu = irfft(kern_hat[:, None] * u_hat, n=nfft, axis=0)[n - 1:2 * n - 1]
            q = u_cols.T @ cu
            corr = np.empty(nl)
            for i, (L, b) in enumerate(zip(ls, bs)):
                m = int(L) * int(b)
                kb = cu[n - m:].reshape(int(b), int(L), nk).mean(axis=1)
                cross = float(np.sum(g_lv[i] * kb) - g_sum[i] @ kb.sum(axis=0) / b)
                corr[i] = (-2.0 * cross + float(np.sum(q * g_gram[i]))) / b
            e = np.maximum(e + corr, 1e-300)
        return math.exp(p[0]) * e / (bs - 1.0)

    def resid(p: np.ndarray) -> np.ndarray:
        return w * (np.log(v_obs) - np.log(model(p)))

    lo = [-np.inf, math.log(1e-2)] + ([0.3] if free_beta else []) + ([0.0] if osc else [])
    hi = [np.inf, math.log(t_max)] + ([2.0] if free_beta else []) + ([3.0] if osc else [])
    best = None
    for t0 in (max(0.5 * integrated, 0.05), 0.2 * t_max):
        t0 = min(max(t0, 1.1e-2), 0.99 * t_max)
        for om0 in ((0.0, 1.0) if osc else (None,)):
            p0 = ([math.log(var0), math.log(t0)] + ([1.0] if free_beta else [])
                  + ([om0] if osc else []))
            fit = least_squares(resid, p0, bounds=(lo, hi))
            if best is None or fit.cost < best.cost:
                best = fit
    p = best.x
    t_rel, beta, om = shape(p)
    sig2 = math.exp(p[0])
    vn = float(_kww_var_of_means(t_rel, beta, np.array([n]), n, om)[0])
    sem2 = sig2 * vn
    return (math.sqrt(sem2), n * sem2 / var0 if var0 > 0 else 1.0,
            (float(t_rel), float(beta), float(om)))


def block_average(x: np.ndarray, *, oscillating: bool = False) -> BlockAverage:
    """Mean and standard error of a stationary, correlated time series.

    Two estimates from the blocking curve (Flyvbjerg & Petersen 1989: the series halved
    repeatedly by averaging neighbouring pairs):

    * long series: the plateau, at the level chosen by Jonsson's (2018) chi-square test on
      the lag-1 autocovariances, cross-checked with Sokal's windowed integrated time
      (:func:`integrated_time`; the larger is kept) -- model-free, used when the plateau is
      established and the series exceeds 50 integrated times (``converged``);
    * short series: the fit of the expected blocking curve of a stretched/compressed
      exponential correlation (:func:`_model_sem`).  Plain blocking is biased low there by
      about ``tau_int (b + 1) / (2 n)`` at a level with ``b`` blocks: with the 5-10
      correlation times of a 2-strain DEM average, by 1.4-2x in p and tau
      (``validation/dem_error_bars.py``, replicas against reported errors).

    Parameters
    ----------
    x : array_like, shape (n,)
        Equally spaced samples after the transient.
    oscillating : bool
        Let the correlation model of short series have an anticorrelated lobe
        (``cos(omega t / T)`` factor); :func:`ratio_average` sets it for the linearised
        ratio, whose autocorrelation dips to about -0.1 near 0.2 strain in the DEM.

    Returns
    -------
    BlockAverage
    """
    from scipy.stats import chi2

    x = np.asarray(x, dtype=float).ravel()
    n0 = x.size
    if n0 == 0:
        return BlockAverage(math.nan, math.nan, 0, 0, 0.0, False, "naive")
    mean = float(x.mean())
    if n0 < 8:
        sem = float(x.std(ddof=1) / math.sqrt(n0)) if n0 > 1 else math.nan
        return BlockAverage(mean, sem, n0, 0, float(n0), False, "naive")
    var0 = float(x.var(ddof=1))
    if var0 == 0.0 or not math.isfinite(var0):
        return BlockAverage(mean, 0.0 if var0 == 0.0 else math.nan, n0, 0, float(n0),
                            var0 == 0.0, "blocking")
    ls, bs, s2, gam = _blocking_levels(x)
    d = ls.size
    # Jonsson's test statistic M_k = sum_{j >= k} b_j (gamma_j / s_j^2)^2 against the 99 %
    # chi-square quantiles (k + 1 degrees of freedom, as in his reference implementation)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = bs * (gam / np.where(s2 > 0, s2, np.inf)) ** 2
    m_stat = np.cumsum(terms[::-1])[::-1]
    q = chi2.ppf(0.99, np.arange(1, d + 1))
    level = -1
    for k in range(d):
        if m_stat[k] < q[k]:
            level = k
            break
    sem_levels = np.sqrt(s2 / np.maximum(bs - 1, 1))
    usable = bs >= 8
    converged = 0 <= level < d and bool(usable[level])
    if converged:
        # plateau check: no coarser level (with >= 8 blocks) may exceed the chosen estimate by
        # more than twice its own uncertainty sem / sqrt(2 (b - 1))
        for k in range(level + 1, d):
            if not usable[k]:
                break
            if sem_levels[k] > sem_levels[level] + 2.0 * sem_levels[k] / math.sqrt(2 * (bs[k] - 1)):
                converged = False
                break
    if not converged:
        level = int(np.flatnonzero(usable)[-1]) if usable.any() else 0
    # each level used its last b L samples: scale to the full series
    sem_block = float(sem_levels[level] * math.sqrt(bs[level] * ls[level] / n0))
    tau = integrated_time(x)
    sem_block = max(sem_block, math.sqrt(var0 * tau / n0))
    sem, tau_model, _ = _model_sem(x, ls, bs, s2, tau, oscillating)
    converged = converged and n0 >= 50 * max(tau, tau_model)
    if converged:  # long enough after all: the plateau, model-free
        sem = sem_block
    n_eff = var0 / sem**2 if sem > 0 else float(n0)
    return BlockAverage(mean, float(sem), n0, int(level), float(n_eff), bool(converged),
                        "blocking" if converged else "model")


def integrated_time(x: np.ndarray, c: float = 5.0) -> float:
    """Integrated autocorrelation time (in samples) by Sokal's automatic windowing.

    ``tau = 1 + 2 sum_{t=1}^{M} rho(t)`` with the smallest window ``M >= c tau(M)``; the
    autocorrelation ``rho`` from an FFT.  ``tau = 1`` for uncorrelated samples.

    References
    ----------
    A. Sokal, in Functional Integration (Springer, 1997); D. Foreman-Mackey et al., emcee.
    """
    x = np.asarray(x, dtype=float).ravel()
    n = x.size
    if n < 4:
        return 1.0
    dev = x - x.mean()
    f = np.fft.rfft(dev, n=2 * n)
    acf = np.fft.irfft(f * np.conjugate(f))[:n]
    if acf[0] <= 0:
        return 1.0
    rho = acf / acf[0]
    taus = 2.0 * np.cumsum(rho) - 1.0
    m = np.arange(n)
    ok = m >= c * taus
    w = int(np.argmax(ok)) if ok.any() else n - 1
    return float(max(taus[w], 1.0))


def ratio_average(num: np.ndarray, den: np.ndarray) -> BlockAverage:
    """Ratio of means ``<num>/<den>`` with its standard error (delta method plus blocking).

    The error is that of the linearised series ``(num - r den) / <den>``, which carries the
    covariance of numerator and denominator and their time correlation; for short series its
    correlation model may have an anticorrelated lobe (``oscillating`` in
    :func:`block_average`): the DEM's stress ratio relaxes faster than p and tau and
    overshoots.

    Parameters
    ----------
    num, den : array_like, shape (n,)
        Simultaneous samples, e.g. shear stress and pressure.
    """
    num = np.asarray(num, dtype=float).ravel()
    den = np.asarray(den, dtype=float).ravel()
    if num.shape != den.shape:
        raise ValueError(f"num and den must have the same shape, got {num.shape} and {den.shape}")
    if num.size == 0:
        return BlockAverage(math.nan, math.nan, 0, 0, 0.0, False, "naive")
    dm = den.mean()
    r = float(num.mean() / dm) if dm != 0 else math.nan
    lin = (block_average((num - r * den) / dm, oscillating=True) if dm != 0
           else block_average(num))
    return BlockAverage(r, lin.sem, lin.n_samples, lin.level, lin.n_eff, lin.converged, lin.method)


# ---------------------------------------------------------------------------- stationarity
#: Two-sided level of :func:`drift_test`: a window whose drift exceeds the ``1 - alpha/2``
#: quantile of Student's t (``nu = max(n_eff / 6, 4)`` of the reference part) is not
#: stationary.  0.0027 is the 3-sigma level of a Gaussian (``z_crit`` 3.3 for windows 200
#: correlation times long, 4.2 for 50, 6.6 for 8-15).  Measured false-alarm rates per quantity
#: on stationary AR(1) series: 0.3-0.5 % for 8-200 correlation times (3.2-0.6 % with the
#: earlier ``nu = n_eff - 1``; ``validation/dem_transient.py``, docs/dem.md).
DRIFT_ALPHA = 0.0027
#: Fractions of the window compared by :func:`drift_test` (Geweke 1992: first 10 %, last 50 %).
DRIFT_FIRST = 0.1
DRIFT_LAST = 0.5
#: Degree of the polynomial trend removed from the reference part before its error is fitted.
DRIFT_DETREND = 2
#: ``n_eff Var(ln delta_err / sd(delta))`` of :func:`drift_test`'s fitted error: its relative
#: scatter from window to window.  Measured on stationary AR(1) series 4-200 correlation times
#: long (1000 seeds each): 2.9-3.8, median 3.0 (``n_eff_var_ln_err`` in
#: ``data/dem_transient.json``, from ``validation/dem_transient.py``); on a damped oscillation
#: (AR(2), not used to set it) 1.2-2.4.  It sets the degrees of freedom of the test,
#: ``nu = n_eff / (2 DRIFT_ERR_LOGVAR)`` (Satterthwaite: ``nu = 2 / Var(ln err^2)``).
DRIFT_ERR_LOGVAR = 3.0
#: Fewest degrees of freedom of :func:`drift_test` (critical z at most 6.6): in the measured
#: cases the lower tail of the fitted error, the one that makes false alarms, is no heavier
#: than that of Student's t with 4 degrees of freedom (1 % quantile of
#: ``delta_err / sd(delta)``: 0.26-0.34 for AR(1) windows 4-8 correlation times long, 0.28-0.33
#: for AR(2); 0.27 for ``sqrt(chi2_4 / 4)``).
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
        v = _kww_var_of_means(t_rel, beta, m[pos], max(n, 2), om)
        out[pos] = m[pos].astype(float) ** 2 * v
    return out


def drift_test(x: np.ndarray, *, first: float = DRIFT_FIRST, last: float = DRIFT_LAST,
               alpha: float = DRIFT_ALPHA) -> DriftTest:
    """Is the window stationary?  Geweke's comparison of its first and last parts.

    Geweke's (1992) diagnostic compares the mean of the first ``first`` (10 %) of a series with
    that of the last ``last`` (50 %): ``z = (mean_B - mean_A) / sqrt(Var(mean_A) + Var(mean_B)
    - 2 Cov)``, standard normal for a stationary series.  Geweke estimates each variance from
    the spectral density at zero frequency of its own part, which needs parts many correlation
    times long; the DEM's 2-strain windows hold only 7-16.  Here the variances and the
    covariance come from the correlation model ``rho(t) = exp(-(t/T)^beta) cos(omega t/T)``
    fitted to the blocking curve (:func:`_model_sem`) of the window after its first part, less
    its least-squares quadratic trend (:data:`DRIFT_DETREND`), with the exact expectation of
    the blocking curve of such a detrended stationary series: for contiguous parts
    ``A = [0, a)``, ``B = [b, n)``, with ``S(m) = sum_{i,j<m} rho(|i-j|)``,
    ``Cov(sum_A, sum_B) = sigma^2 [S(n) - S(b) - S(n - a) + S(b - a)] / 2``.  Without these
    precautions the drift inflates the error it is measured against (the fit reads a trend as
    a long correlation time: a smooth 20 % drift over the window on 2 % noise gave
    ``|z| = 2-3`` and passed; now ``|z| = 15-30``), and without the detrended expectation the
    error is 20 % too small for windows 15 correlation times long.

    The z-score is compared with Student's t at the two-sided level ``alpha``, with degrees of
    freedom that say how well the error itself is determined: ``nu = max(n_eff / (2 k), 4)``
    with ``n_eff = (n - a)^2 / S(n - a)`` the independent samples of the reference under the
    fitted model and ``k =`` :data:`DRIFT_ERR_LOGVAR` ``= 3`` (Satterthwaite's
    ``nu = 2 / Var(ln err^2)`` for the measured ``Var(ln err) = k / n_eff``), at least
    :data:`DRIFT_MIN_DOF`.  The fitted error scatters from window to window as if estimated
    from ``n_eff / 6`` independent samples, not ``n_eff``: with ``nu = n_eff - 1``, as before,
    the false alarms were windows whose error came out 0.3-0.7 of the exact one (fitted
    correlation time 2-6 samples against 15, compressed ``beta`` 1.3-2), not large deviations
    (``|delta|`` 1.1-2.7 exact sd), and the rate was 3.2 % at 8 correlation times, 2.7 % at 15,
    1.2 % at 50 and 0.6 % at 200 (nominal 0.27 %).

    Measured in ``validation/dem_transient.py`` (``data/dem_transient.json``, docs/dem.md),
    1000 seeds per case: false alarms per quantity on stationary AR(1) series 0.5 % for windows
    8 correlation times long, 0.3 % for 15, 0.5 % for 50, 0.4 % for 200 (0.9 % for 4); on a
    damped oscillation (AR(2), not used to set the constants) 0-0.2 %.  The price is power
    where the error is uncertain: an exponential decay by 30 % of the mean over 5 correlation
    times, on noise of 5 %, 100 correlation times, is still flagged in every seed, over 2
    correlation times in 53 % (67 % before); by 10 % in 29 % (44 % before), by 5 % over 10
    correlation times in 6 % (15 %).  Windows that the fit reads as long-correlated (a large
    error) get the floor of 4 dof; a drift must then exceed 6.6 of its errors.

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
    ls, bs, s2, _ = _blocking_levels(r)
    sem_ref, _, corr = _model_sem(r, ls, bs, s2, integrated_time(r), detrended=DRIFT_DETREND)
    # s_m = S(m) for the lengths m named
    s_n, s_a, s_nb, s_b, s_na, s_ba = _pair_sums(corr, np.array([n, a, nb, b, n - a, b - a]), n)
    # independent samples of the reference under the fitted model, (n - a)^2 / S(n - a): not
    # var_r / sem_ref^2, whose sample variance of a detrended short series is biased low (it hit
    # the dof floor of 1, critical z ~ 236, in 13-24 % of stationary windows 8-15 correlation
    # times long, so that those windows could not fail)
    n_eff = (n - a) ** 2 / s_na
    sig2 = sem_ref**2 * n_eff  # the model's variance (sem_ref of the reference)
    cov = 0.5 * (s_n - s_b - s_na + s_ba)
    var = sig2 * (s_a / a**2 + s_nb / nb**2 - 2.0 * cov / (a * nb))
    err = math.sqrt(max(var, 0.0))
    z = delta / err if err > 0 else (0.0 if delta == 0 else math.copysign(math.inf, delta))
    from scipy.stats import t as student_t

    # the error is itself fitted, and poorly determined in short windows: Satterthwaite's
    # nu = 2 / Var(ln err^2) with the measured Var(ln err) = DRIFT_ERR_LOGVAR / n_eff, not
    # n_eff - 1 (which treats err as well determined as the variance of n_eff samples)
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
    """
    w = choose_window(strain, pressure, shear_stress, transient_strain=transient_strain,
                      transient=transient, test=transient == "auto")
    err_ok = target_rel_err is None or w.rel_err < target_rel_err
    stat_ok = transient != "auto" or w.stationary is True or (
        w.stationary is None and not w.truncated)
    if err_ok and stat_ok:
        return True, ("target_rel_err" if target_rel_err is not None else "stationary"), w
    return False, "", w


# ---------------------------------------------------------------------------- homogeneity
def homogeneity(
    velocity_profile: np.ndarray,
    phi_profile: np.ndarray,
    phi: float,
    n_windows: int = 4,
) -> tuple[bool, float, float]:
    """Appendix A verdict: linear mean velocity and uniform volume fraction across z.

    The averaging part of the run is cut into ``n_windows`` windows (a band that wanders is
    still seen), the profiles are time-averaged in each window, and the largest rms
    deviations are compared with :data:`HOMOGENEITY_VELOCITY_TOL` and
    :data:`HOMOGENEITY_PHI_TOL`.

    Parameters
    ----------
    velocity_profile : ndarray, shape (n, nbins)
        Binned mean x-velocity minus the imposed linear profile, in units of ``gdot L_z``.
    phi_profile : ndarray, shape (n, nbins)
        Binned volume fraction.
    phi : float
        Mean volume fraction of the box.
    n_windows : int
        Number of time windows.

    Returns
    -------
    homogeneous : bool
    velocity_measure : float
        Largest windowed rms deviation of the velocity profile (units of ``gdot L_z``).
    phi_measure : float
        Largest windowed rms relative deviation of the volume-fraction profile.
    """
    vp = np.asarray(velocity_profile, dtype=float)
    pp = np.asarray(phi_profile, dtype=float)
    n = vp.shape[0]
    n_windows = max(1, min(n_windows, n))
    vmax = 0.0
    pmax = 0.0
    for w in np.array_split(np.arange(n), n_windows):
        if w.size == 0:
            continue
        v = vp[w].mean(axis=0)
        v = v - v.mean()  # a uniform drift of the whole box is not a band
        vmax = max(vmax, float(np.sqrt(np.mean(v**2))))
        p = pp[w].mean(axis=0)
        pmax = max(pmax, float(np.sqrt(np.mean((p - p.mean()) ** 2)) / phi))
    ok = vmax <= HOMOGENEITY_VELOCITY_TOL and pmax <= HOMOGENEITY_PHI_TOL
    return bool(ok), vmax, pmax


# ---------------------------------------------------------------------------- result
@dataclass
class ShearResult:
    """Averages of one homogeneous-shear run (scaled units: stress in k/d Hookean, k Hertz).

    Attributes
    ----------
    scene : Scene
        The inputs.
    pressure, pressure_err : float
        p = tr(sigma)/3 of Eq. (5) and its standard error (blocking).
    shear_stress, shear_stress_err : float
        tau and its standard error.  The tensor is kept compression-positive (the pressure
        tensor, as LAMMPS's ``compute pressure``), so for shear ``u_x = gdot z``
        ``tau = -stress[0, 2] > 0``: the paper's tau = sigma_xz with tension-positive sign.
    stress_ratio, stress_ratio_err : float
        eta = tau / p (ratio of means) and its standard error.
    stress, stress_err : ndarray, shape (3, 3)
        Full mean stress tensor of Eq. (5), compression positive (x flow, y vorticity,
        z gradient), and its errors; ``pressure = trace / 3``.
    coordination, coordination_err : float
        Z, contacts with overlap per particle.
    z2, z_ext, z_com : float
        Z_2 (particles with 0 or 1 contact excluded); Z split by extension (n_x n_z > 0) and
        compression (n_x n_z < 0) quadrants, ``z_ext + z_com = Z`` (Fig. 5).
    mean_overlap : float
        Mean overlap delta/d over contacts.
    granular_temperature : float
        ``<|v'|^2>/3`` with the streaming profile removed.
    inertial_number : float
        ``gamma_hat / sqrt(p)`` (scaled), I = gdot d / sqrt(p / rho_s).
    homogeneous : bool or None
        Appendix A verdict (None when the engine gave no profiles).
    homogeneity_velocity, homogeneity_phi : float
        The measures behind the verdict (see :func:`homogeneity`).
    profiles : dict
        ``z`` (bin centres / L_z), ``velocity`` (mean x-velocity / (gdot L_z), linear part
        included), ``phi`` (volume fraction), time-averaged over the averaging window.
    steps : int
        Time steps integrated (shear part, preparation excluded).
    strain : float
        Total shear strain run.
    average_strain : float
        Strain over which the averages were taken (the end of the run).
    n_samples : int
        Samples in the averages.
    wall_time : float
        Wall-clock seconds of the whole run (preparation included).
    particle_steps_per_s : float
        ``n_particles * steps / shear_wall_time``.
    engine : str
        "builtin" or "lammps".
    code_version : str
        Package version and git describe.
    converged : bool
        Whether the error of p is model-free (blocking plateau, series > 50 integrated
        times).  False: it comes from the correlation model fitted to the blocking curve --
        right on average (``validation/dem_error_bars.py``) but itself uncertain by about
        ``1/sqrt(n_eff)``; z-scores of such runs have heavier tails than a Gaussian.
    stationary : bool or None
        Whether the averaging window passed the stationarity test (:func:`drift_test`,
        Geweke's first-10 % against last-50 % comparison at the 3-sigma level) for both
        p and tau; None when the window could not be tested (too short, or not finite).
        False means the averages still drift: a longer transient (``transient="auto"``) or a
        longer run is needed.
    drift_pressure, drift_pressure_z : float
        Relative change of p from the first 10 % to the last 50 % of the window,
        ``(p_last - p_first) / p``, and its z-score in units of its standard error.
    drift_shear_stress, drift_shear_stress_z : float
        The same for tau.
    transient : str
        Window rule of the run: ``"fixed"`` (the last ``average_strain``, or with
        ``target_rel_err`` all after ``strain - average_strain``) or ``"auto"`` (the start
        moved by the MSER rule when the window drifts; see :func:`choose_window`).
    transient_strain : float
        Strain discarded before the averaging window.
    extra : dict
        Engine-specific details (rebuild counts, preparation time, LAMMPS version, ...).
    """

    scene: Scene
    pressure: float
    pressure_err: float
    shear_stress: float
    shear_stress_err: float
    stress_ratio: float
    stress_ratio_err: float
    stress: np.ndarray
    stress_err: np.ndarray
    coordination: float
    coordination_err: float
    z2: float
    z_ext: float
    z_com: float
    mean_overlap: float
    granular_temperature: float
    inertial_number: float
    homogeneous: bool | None
    homogeneity_velocity: float
    homogeneity_phi: float
    profiles: dict[str, np.ndarray]
    steps: int
    strain: float
    average_strain: float
    n_samples: int
    wall_time: float
    particle_steps_per_s: float
    engine: str
    code_version: str
    converged: bool = True
    stationary: bool | None = None
    drift_pressure: float = math.nan
    drift_pressure_z: float = math.nan
    drift_shear_stress: float = math.nan
    drift_shear_stress_z: float = math.nan
    transient: str = "fixed"
    transient_strain: float = math.nan
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def eta(self) -> float:
        """Alias of :attr:`stress_ratio` (tau / p)."""
        return self.stress_ratio

    @property
    def rel_err(self) -> float:
        """Larger of the relative errors of p and tau."""
        return max(abs(self.pressure_err / self.pressure) if self.pressure else math.inf,
                   abs(self.shear_stress_err / self.shear_stress) if self.shear_stress else math.inf)

    def to_dict(self) -> dict[str, Any]:
        """All fields as plain Python types (arrays to lists, scene to a dict)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "scene":
                v = v.to_dict()
            elif isinstance(v, np.ndarray):
                v = v.tolist()
            elif f.name == "profiles":
                v = {k: np.asarray(a).tolist() for k, a in v.items()}
            elif isinstance(v, np.generic):
                v = v.item()
            out[f.name] = v
        return out

    def to_row(self) -> dict[str, Any]:
        """One flat row of scalars (scene inputs first) for ``pandas.DataFrame([...])``."""
        row: dict[str, Any] = dict(self.scene.to_dict())
        for f in dataclasses.fields(self):
            if f.name in ("scene", "profiles", "extra", "stress", "stress_err"):
                continue
            v = getattr(self, f.name)
            row[f.name] = v.item() if isinstance(v, np.generic) else v
        for a, i in (("x", 0), ("y", 1), ("z", 2)):
            for b, j in (("x", 0), ("y", 1), ("z", 2)):
                if j < i:
                    continue
                row[f"sigma_{a}{b}"] = float(self.stress[i, j])
                row[f"sigma_{a}{b}_err"] = float(self.stress_err[i, j])
        for k, v in self.extra.items():
            if isinstance(v, (int, float, str, bool)) or v is None:
                row[f"extra_{k}"] = v
        return row

    def summary(self) -> str:
        """A one-line human summary."""
        s = self.scene
        return (
            f"phi={s.phi:.3f} gamma_hat={s.gamma_hat:.3g} Bo*={s.bond:.3g} mu={s.mu:g} "
            f"{s.contact}/{s.cohesion}: p={self.pressure:.4g}±{self.pressure_err:.2g} "
            f"tau={self.shear_stress:.4g}±{self.shear_stress_err:.2g} "
            f"eta={self.stress_ratio:.3f}±{self.stress_ratio_err:.3f} Z={self.coordination:.2f} "
            f"homogeneous={self.homogeneous} stationary={self.stationary} [{self.engine}, {self.steps} steps, "
            f"{self.wall_time:.1f} s, {self.particle_steps_per_s:.3g} particle-steps/s]"
        )


def _avg(samples: Mapping[str, np.ndarray], key: str, sel: np.ndarray) -> BlockAverage:
    if key not in samples or samples[key] is None:
        return BlockAverage(math.nan, math.nan, 0, 0, 0.0, False, "naive")
    return block_average(np.asarray(samples[key], dtype=float)[sel])


def _mean(samples: Mapping[str, np.ndarray], key: str, sel: np.ndarray) -> float:
    """Mean of a sampled series after the transient (nan if missing or empty): the value of
    ``_avg(...).mean`` without the error analysis, for quantities reported without an error."""
    if key not in samples or samples[key] is None:
        return math.nan
    x = np.asarray(samples[key], dtype=float)[sel].ravel()
    return float(x.mean()) if x.size else math.nan


def result_from_samples(
    scene: Scene,
    samples: Mapping[str, np.ndarray],
    *,
    average_strain: float,
    steps: int,
    wall_time: float,
    shear_wall_time: float | None = None,
    engine: str = "builtin",
    extra: dict[str, Any] | None = None,
    transient: str = "fixed",
) -> ShearResult:
    """Build a :class:`ShearResult` from sampled time series (shared by both engines).

    Parameters
    ----------
    scene : Scene
        The inputs.
    samples : mapping
        Arrays over equally spaced samples, keys from :data:`SAMPLE_KEYS`.  ``strain`` and
        ``stress`` (shape (n, 3, 3), or (n, 6) as xx, yy, zz, xy, xz, yz; compression positive,
        i.e. the pressure tensor ``(sum m v'v' + sum r_ij F_ij) / V`` that LAMMPS's
        ``compute pressure`` returns, so ``tau = -stress_xz``) are required; the
        others may be missing (reported as nan; ``homogeneous`` None without profiles).
    average_strain : float
        Averages use the samples with ``strain >= strain[-1] - average_strain`` (with
        ``transient="auto"`` possibly fewer: see :func:`choose_window`).
    steps : int
        Time steps of the shear part.
    wall_time : float
        Wall-clock seconds of the whole run.
    shear_wall_time : float, optional
        Seconds of the shear part alone, for ``particle_steps_per_s`` (default ``wall_time``).
    engine : str
        Engine name.
    extra : dict, optional
        Engine details carried into :attr:`ShearResult.extra`.
    transient : {"fixed", "auto"}
        Window rule (:func:`choose_window`); the window is tested for stationarity in both
        cases (:attr:`ShearResult.stationary`).
    """
    if transient not in TRANSIENT_MODES:
        raise ValueError(f"transient must be one of {TRANSIENT_MODES}, got {transient!r}")
    strain = np.asarray(samples["strain"], dtype=float)
    stress = np.asarray(samples["stress"], dtype=float)
    if stress.ndim == 2 and stress.shape[1] == 6:
        full = np.empty((stress.shape[0], 3, 3))
        for (i, j), c in zip(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)), range(6)):
            full[:, i, j] = stress[:, c]
            full[:, j, i] = stress[:, c]
        stress = full
    if stress.ndim != 3 or stress.shape[1:] != (3, 3) or stress.shape[0] != strain.size:
        raise ValueError(f"stress must have shape (n, 3, 3) with n = len(strain), got {stress.shape}")
    if strain.size == 0:
        raise ValueError("no samples: the run was shorter than one sampling interval")
    if average_strain <= 0:
        raise ValueError(f"average_strain must be > 0, got {average_strain}")
    p_all = np.trace(stress, axis1=1, axis2=2) / 3.0
    tau_all = -stress[:, 0, 2]  # compression-positive tensor: tau = -sigma_xz > 0 for u_x = gdot z
    win = choose_window(strain, p_all, tau_all, transient_strain=strain[-1] - average_strain,
                        transient=transient)
    sel = np.zeros(strain.size, dtype=bool)
    sel[win.start:] = True
    pt = p_all[sel]
    tau = tau_all[sel]
    p_avg = win.pressure
    t_avg = win.shear_stress
    eta = ratio_average(tau, pt)
    mean_t = stress[sel].mean(axis=0)
    err_t = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            err_t[i, j] = block_average(stress[sel, i, j]).sem
    z = _avg(samples, "coordination", sel)
    prof: dict[str, np.ndarray] = {}
    homog: bool | None = None
    hv = hp = math.nan
    vp = samples.get("velocity_profile")
    pp = samples.get("phi_profile")
    if vp is not None and pp is not None and np.size(vp) and np.size(pp):
        vp = np.asarray(vp, dtype=float)[sel]
        pp = np.asarray(pp, dtype=float)[sel]
        nb = vp.shape[1]
        zc = (np.arange(nb) + 0.5) / nb
        prof = {"z": zc, "velocity": vp.mean(axis=0) + (zc - 0.5), "phi": pp.mean(axis=0)}
        homog, hv, hp = homogeneity(vp, pp, scene.phi)
    sw = wall_time if shear_wall_time is None else shear_wall_time
    p = p_avg.mean
    return ShearResult(
        scene=scene,
        pressure=p,
        pressure_err=p_avg.sem,
        shear_stress=t_avg.mean,
        shear_stress_err=t_avg.sem,
        stress_ratio=eta.mean,
        stress_ratio_err=eta.sem,
        stress=mean_t,
        stress_err=err_t,
        coordination=z.mean,
        coordination_err=z.sem,
        z2=_mean(samples, "z2", sel),
        z_ext=_mean(samples, "z_ext", sel),
        z_com=_mean(samples, "z_com", sel),
        mean_overlap=_mean(samples, "overlap", sel),
        granular_temperature=_mean(samples, "temperature", sel),
        inertial_number=scene.gamma_hat / math.sqrt(p) if p > 0 else math.inf,
        homogeneous=homog,
        homogeneity_velocity=hv,
        homogeneity_phi=hp,
        profiles=prof,
        steps=int(steps),
        strain=float(strain[-1]),
        average_strain=float(strain[-1] - strain[sel][0]) if sel.any() else 0.0,
        n_samples=int(sel.sum()),
        wall_time=float(wall_time),
        particle_steps_per_s=scene.n_particles * steps / sw if sw > 0 else math.nan,
        engine=engine,
        code_version=code_version(),
        converged=p_avg.converged,
        stationary=win.stationary,
        drift_pressure=win.drift_pressure.rel,
        drift_pressure_z=win.drift_pressure.z,
        drift_shear_stress=win.drift_shear_stress.rel,
        drift_shear_stress_z=win.drift_shear_stress.z,
        transient=transient,
        transient_strain=win.transient_strain,
        extra=dict(extra or {}),
    )
