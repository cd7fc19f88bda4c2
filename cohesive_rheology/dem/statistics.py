"""Mean and standard error of correlated time series (the statistics both engines share).

* :func:`block_average` -- mean and standard error from the Flyvbjerg-Petersen blocking curve:
  its plateau (automatic choice of Jonsson 2018) for long series, a fit of its expected shape
  (:func:`model_sem`) for series only a few correlation times long.
* :func:`ratio_average` -- a ratio of means (e.g. ``eta = tau / p``) with its error by the
  delta method, correlations between numerator and denominator included.
* :func:`integrated_time` -- Sokal's windowed integrated autocorrelation time.
* :func:`blocking_plateau_sem` -- the plateau estimate alone (no correlation model), on the
  last ``2**d`` samples.

References
----------
H. Flyvbjerg and H. G. Petersen, J. Chem. Phys. 91, 461 (1989).
M. Jonsson, Phys. Rev. E 98, 043304 (2018).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "BlockAverage",
    "block_average",
    "blocking_levels",
    "blocking_plateau_sem",
    "integrated_time",
    "kww_var_of_means",
    "model_sem",
    "ratio_average",
]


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
        right on average (docs/validation/dem.md, "Standard errors"), but itself uncertain by about
        ``1 / sqrt(n_eff)``; run longer for a firm error.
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


def blocking_levels(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Flyvbjerg-Petersen blocking over the whole series.

    At each level neighbouring block means are averaged in pairs; when a level has an odd
    number of blocks its oldest block is dropped first.  Returns, per level with at least two
    blocks, the block length ``L``, the number of blocks ``b``, the second moment
    ``s2 = sum (B - mean_B)^2 / b`` and the lag-1 autocovariance ``gamma`` of the blocks.

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.dem.statistics import blocking_levels
    >>> ls, bs, s2, gam = blocking_levels(np.arange(8.0))
    >>> ls.tolist(), bs.tolist()
    ([1, 2, 4], [8.0, 4.0, 2.0])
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


def kww_var_of_means(t_rel: float, beta: float, lengths: np.ndarray, n: int,
                      omega: float = 0.0) -> np.ndarray:
    """``Var(mean of L consecutive samples) / sigma^2`` for
    ``rho(t) = exp(-(t/T)^beta) cos(omega t / T)``.

    ``(1/L) [1 + 2 sum_{t=1}^{L-1} (1 - t/L) rho(t)]`` for each ``L`` in ``lengths``
    (``lengths <= n``), with ``T = t_rel`` in samples.

    Examples
    --------
    Without correlation (``T`` much shorter than a sample) the variance of a mean of ``L`` is
    ``1 / L``:

    >>> import numpy as np
    >>> from cohesive_rheology.dem.statistics import kww_var_of_means
    >>> kww_var_of_means(1e-3, 1.0, np.array([1, 4, 16]), 16).round(4).tolist()
    [1.0, 0.25, 0.0625]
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
    :func:`blocking_levels` at that level)."""
    m = length * blocks
    return y[y.size - m:].reshape(blocks, length).mean(axis=1)


def model_sem(x: np.ndarray, ls: np.ndarray, bs: np.ndarray, s2: np.ndarray,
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

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> from cohesive_rheology.dem.statistics import blocking_levels, integrated_time, model_sem
    >>> x = lfilter([1.0], [1.0, -0.9], np.random.default_rng(4).normal(size=5000))
    >>> ls, bs, s2, _ = blocking_levels(x)
    >>> sem, tau, (t_rel, beta, omega) = model_sem(x, ls, bs, s2, integrated_time(x))
    >>> 12 < tau < 26, omega        # AR(1) with coefficient 0.9: tau_int = 19 samples
    (True, 0.0)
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
        v = kww_var_of_means(t_rel, beta, lm, n, om)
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
    vn = float(kww_var_of_means(t_rel, beta, np.array([n]), n, om)[0])
    sem2 = sig2 * vn
    return (math.sqrt(sem2), n * sem2 / var0 if var0 > 0 else 1.0,
            (float(t_rel), float(beta), float(om)))


def _plateau_level(bs: np.ndarray, s2: np.ndarray, gam: np.ndarray
                   ) -> tuple[int, bool, np.ndarray, np.ndarray]:
    """Jonsson's level choice on a blocking curve, with a plateau check.

    ``bs``, ``s2``, ``gam``: blocks, second moment and lag-1 autocovariance per level (as
    :func:`blocking_levels` returns them).  Returns ``(level, converged, sem_levels, usable)``:
    the first level whose statistic ``M_k = sum_{j >= k} b_j (gamma_j / s_j^2)^2`` lies below
    the 99 % chi-square quantile with ``k + 1`` degrees of freedom (as in Jonsson's reference
    implementation; -1 if none), whether that level has at least 8 blocks and no coarser level
    with at least 8 blocks exceeds its error by more than twice that level's own uncertainty
    ``sem / sqrt(2 (b - 1))``, the error ``sqrt(s2 / (b - 1))`` of each level and which levels
    have at least 8 blocks.
    """
    from scipy.stats import chi2

    d = bs.size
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
        for k in range(level + 1, d):
            if not usable[k]:
                break
            if sem_levels[k] > sem_levels[level] + 2.0 * sem_levels[k] / math.sqrt(2 * (bs[k] - 1)):
                converged = False
                break
    return level, converged, sem_levels, usable


def block_average(x: np.ndarray, *, oscillating: bool = False) -> BlockAverage:
    """Mean and standard error of a stationary, correlated time series.

    Two estimates from the blocking curve (Flyvbjerg & Petersen 1989: the series halved
    repeatedly by averaging neighbouring pairs):

    * long series: the plateau, at the level chosen by Jonsson's (2018) chi-square test on
      the lag-1 autocovariances, cross-checked with Sokal's windowed integrated time
      (:func:`integrated_time`; the larger is kept) -- model-free, used when the plateau is
      established and the series exceeds 50 integrated times (``converged``);
    * short series: the fit of the expected blocking curve of a stretched/compressed
      exponential correlation (:func:`model_sem`).  Plain blocking is biased low there by
      about ``tau_int (b + 1) / (2 n)`` at a level with ``b`` blocks (the size of that bias in
      the DEM's 2-strain windows: docs/validation/dem.md, "Standard errors").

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

    Examples
    --------
    Independent samples: the error is ``sd / sqrt(n)``, model-free.

    >>> import numpy as np
    >>> from cohesive_rheology.dem import block_average
    >>> b = block_average(np.random.default_rng(1).normal(size=4096))
    >>> b.method, b.converged, round(b.sem * 64, 1)
    ('blocking', True, 1.0)
    """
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
    ls, bs, s2, gam = blocking_levels(x)
    level, converged, sem_levels, usable = _plateau_level(bs, s2, gam)
    if not converged:
        level = int(np.flatnonzero(usable)[-1]) if usable.any() else 0
    # each level used its last b L samples: scale to the full series
    sem_block = float(sem_levels[level] * math.sqrt(bs[level] * ls[level] / n0))
    tau = integrated_time(x)
    sem_block = max(sem_block, math.sqrt(var0 * tau / n0))
    sem, tau_model, _ = model_sem(x, ls, bs, s2, tau, oscillating)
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

    Examples
    --------
    An AR(1) series with coefficient 0.9 has ``tau = (1 + 0.9) / (1 - 0.9) = 19``:

    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> from cohesive_rheology.dem.statistics import integrated_time
    >>> x = lfilter([1.0], [1.0, -0.9], np.random.default_rng(3).normal(size=100_000))
    >>> 17 < integrated_time(x) < 21
    True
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

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.dem import ratio_average
    >>> rng = np.random.default_rng(2)
    >>> p = 1.0 + 0.01 * rng.normal(size=2000)
    >>> r = ratio_average(0.4 * p + 0.001 * rng.normal(size=2000), p)
    >>> round(r.mean, 3), bool(r.sem < 1e-4)
    (0.4, True)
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


def blocking_plateau_sem(x: np.ndarray) -> float:
    """Standard error of the mean from the blocking plateau alone (no correlation model).

    Flyvbjerg-Petersen blocking of the last ``2**d`` samples (``d = floor(log2 n)``), the
    level chosen by Jonsson's test with the plateau check of :func:`block_average`; without a
    plateau the largest error of the levels with at least 8 blocks.  The larger of that and
    Sokal's windowed estimate ``sqrt(var tau_int / n)`` (:func:`integrated_time`) is returned.
    For series only a few correlation times long it is biased low (see
    :func:`block_average`, which corrects for that); ``validation/studies/dem_error_bars.py``
    compares the two on replica series.

    Parameters
    ----------
    x : array_like, shape (n,)
        Equally spaced samples.

    Returns
    -------
    float
        The standard error (nan for fewer than 2 samples).

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.dem.statistics import blocking_plateau_sem
    >>> x = np.random.default_rng(0).normal(size=4096)
    >>> round(float(blocking_plateau_sem(x)) * 64, 1)   # independent: sem = sd / sqrt(n)
    1.0
    """
    x = np.asarray(x, dtype=float).ravel()
    n0 = x.size
    if n0 < 4:
        return float(x.std(ddof=1) / math.sqrt(n0)) if n0 > 1 else math.nan
    d = int(math.floor(math.log2(n0)))
    n = 2**d
    y = x[n0 - n:].copy()
    s2, gam, nk = np.zeros(d), np.zeros(d), np.zeros(d)
    for k in range(d):
        m = y.size
        nk[k] = m
        dev = y - y.mean()
        s2[k] = dev @ dev / m
        gam[k] = (dev[:-1] @ dev[1:]) / m if m > 1 else 0.0
        y = 0.5 * (y[0::2] + y[1::2])
    var0 = float(x.var(ddof=1))
    if var0 == 0.0:
        return 0.0
    level, converged, sem_levels, usable = _plateau_level(nk, s2, gam)
    if not converged:
        cand = np.where(usable, sem_levels, -np.inf)
        level = int(np.argmax(cand)) if usable.any() else 0
    sem = float(sem_levels[level] * math.sqrt(n / n0))
    return max(sem, math.sqrt(var0 * integrated_time(x) / n0))
