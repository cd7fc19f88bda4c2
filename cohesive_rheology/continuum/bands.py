r"""Flow curve at fixed pressure, the equal-area (Maxwell) band state, and band measures.

Used by :mod:`.plane_shear`: :func:`flow_curve` (tau(gamma) at fixed p or phi),
:func:`equal_area_bands` (the stress and plateau rates selected by the gradient term), and
:func:`band_analysis` (bands of a computed profile: extremes, lever-rule widths).
"""

from __future__ import annotations

import numpy as np

from .. import closures
from ..parameters import ParameterSet
from ._local import TabulatedLaw, _call, _p_floor, tau_at_pressure

__all__ = ["flow_curve", "equal_area_bands", "band_analysis", "lever_rule"]


def flow_curve(params: ParameterSet, gamma_hat: np.ndarray, bond: float, *,
               p_hat: float | None = None, phi: float | None = None,
               gamma_reg: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Shear stress tau(gamma_hat) at fixed pressure (``p_hat``) or fixed volume fraction
    (``phi``); returns (tau_hat, phi_or_p). Points outside the model's domain (no volume fraction
    on the monotone branch of Eq. 10) are NaN."""
    g = np.asarray(gamma_hat, dtype=float)
    if (p_hat is None) == (phi is None):
        raise ValueError("give exactly one of p_hat (imposed load) or phi (fixed volume fraction)")
    if phi is not None:
        tau = _call(closures.shear_stress, phi, g, bond, params, check=False)
        p = _call(closures.pressure, phi, g, bond, params, check=False)
        return np.asarray(tau), np.asarray(p)
    ok = (_p_floor(g, bond, params) < p_hat) & (
        _call(closures.pressure, closures.PHI_MAX - 1e-9, g, bond, params, check=False) > p_hat)
    tau = np.full(g.shape, np.nan)
    ph = np.full(g.shape, np.nan)
    if np.any(ok):
        tau[ok] = tau_at_pressure(p_hat, g[ok], bond, params, gamma_reg)
        ge = g[ok] if gamma_reg is None else np.hypot(g[ok], gamma_reg)
        ph[ok] = _call(closures.volume_fraction, p_hat, ge, bond, params, check=False)
    return tau, ph


def equal_area_bands(params: ParameterSet, p_hat: float, bond: float, gamma_reg: float | None,
                     g_max: float) -> dict:
    r"""Band state selected by the gradient term: equal-area (Maxwell) construction.

    At steady state S = tau_r(gamma) - K xi^2 gamma'' is uniform; multiplying by gamma' and
    integrating across an interface between two plateaus gives
    int_{gamma_1}^{gamma_3} (tau_r - S) d gamma = 0, independent of K, xi and phi(z). Returns the
    selected stress ``S`` and the band rates ``gamma_low``, ``gamma_high`` (scaled), or raises
    ValueError if tau_r(gamma) at this pressure has no decreasing part below ``g_max``.
    """
    from scipy.integrate import quad
    from scipy.optimize import brentq, minimize_scalar

    g = np.concatenate([np.linspace(0.0, 50 * (gamma_reg or 0.0), 400)[1:],
                        np.geomspace(max(gamma_reg or 0.0, 1e-12 * g_max) * 50, g_max, 800)])
    tau, _ = flow_curve(params, g, bond, p_hat=p_hat, gamma_reg=gamma_reg)
    ok = np.isfinite(tau)
    g, tau = g[ok], tau[ok]
    d = np.diff(tau)
    dec = np.nonzero(d < 0)[0]
    if dec.size == 0:
        raise ValueError("the flow curve at this pressure is monotone: no bands")
    i_peak = dec[0]
    i_min = i_peak + int(np.argmin(tau[i_peak:]))
    if i_min >= tau.size - 1 or tau[i_min:].max() <= tau[i_min]:
        raise ValueError("the flow curve does not rise again within the model's domain")

    # the law at this pressure, tabulated (cubic Hermite in ln gamma_e, < 1e-8 relative): the
    # quadratures below call it ~1e4 times
    g_lo = gamma_reg if gamma_reg else 1e-3 * g[0]
    table = TabulatedLaw(p_hat, bond, params, gamma_reg, g_lo, float(g[-1]))
    two = np.empty(2)

    def T(x):
        two[:] = x
        return float(table.state(two).tau[0])

    gp = minimize_scalar(lambda x: -T(x), bracket=(g[max(i_peak - 1, 0)], g[i_peak],
                                                    g[i_peak + 1])).x if i_peak > 0 else g[0]
    gm = minimize_scalar(T, bracket=(g[i_min - 1], g[i_min], g[i_min + 1])).x
    t_peak, t_min = T(gp), T(gm)
    t_top = min(t_peak, float(tau[i_min:].max()))

    def roots(S):
        g1 = brentq(lambda x: T(x) - S, g[0] * 1e-3 if gamma_reg else g_lo, gp, xtol=1e-300,
                    rtol=1e-13)
        j = i_min + int(np.argmax(tau[i_min:] >= S))
        g3 = brentq(lambda x: T(x) - S, gm, g[j], xtol=1e-300, rtol=1e-13)
        return g1, g3

    def area(S):
        g1, g3 = roots(S)
        return quad(lambda x: T(x) - S, g1, g3, points=[gp, gm], limit=400,
                    epsabs=1e-14 * abs(S) * g3, epsrel=1e-10)[0]

    lo, hi = t_min * (1 + 1e-9), t_top * (1 - 1e-9)
    if area(lo) * area(hi) > 0:
        raise ValueError("no equal-area stress between the spinodal values")
    S = brentq(area, lo, hi, xtol=1e-300, rtol=1e-12)
    g1, g3 = roots(S)
    return dict(S=S, gamma_low=g1, gamma_high=g3, gamma_peak=gp, gamma_min=gm,
                tau_peak=t_peak, tau_min=t_min)


def band_analysis(z: np.ndarray, gamma: np.ndarray, dz: float) -> dict:
    """Bands of a shear-rate profile (scaled units), measured on the profile itself.

    The entries are the profile's extremes, not plateau values: in a gap only a few interface
    widths wide the bands never reach their plateaus, and :func:`lever_rule` with the
    equal-area rates gives the plateau description. ``gamma_low`` = ``gamma_low_extreme`` =
    min gamma, ``gamma_high`` = ``gamma_high_extreme`` = max gamma; with
    x = (gamma - gamma_low)/(gamma_high - gamma_low) the flowing-band width is
    ``width_high`` = ``width_high_profile`` = int x dz (smooth in the profile, so it converges
    under refinement instead of jumping by whole cells), ``width_low`` = H - width_high; the
    interface width is the 10-90 % distance (linear interpolation of the crossings, averaged
    over the interfaces); ``n_interfaces`` counts crossings of x = 1/2. Medians of gamma in each
    band are given too.
    """
    g = np.asarray(gamma, dtype=float)
    z = np.asarray(z, dtype=float)
    H = float(z.size * dz)
    lo, hi = float(np.min(g)), float(np.max(g))
    if hi - lo <= 1e-6 * max(abs(hi), 1e-300):
        return dict(banded=False, width_high=H, width_low=0.0, gamma_high=float(np.median(g)),
                    gamma_low=float(np.median(g)), gamma_high_median=float(np.median(g)),
                    gamma_low_median=float(np.median(g)), interface_width=0.0,
                    n_interfaces=0, high_at_top=None)
    x = (g - lo) / (hi - lo)
    high = x > 0.5
    n_int = int(np.count_nonzero(np.diff(high.astype(int))))

    def crossings(level):
        s = np.nonzero(np.diff((x > level).astype(int)))[0]
        return np.array([z[k] + (level - x[k]) / (x[k + 1] - x[k]) * dz for k in s])

    c1, c9 = crossings(0.1), crossings(0.9)
    if n_int >= 1 and c1.size == c9.size == n_int:
        iw = float(np.mean(np.abs(c9 - c1)))
    else:
        iw = float("nan")
    w_high = float(np.sum(x) * dz)
    return dict(banded=True, width_high=w_high, width_low=H - w_high, gamma_high=hi,
                gamma_low=lo, gamma_high_extreme=hi, gamma_low_extreme=lo,
                width_high_profile=w_high, gamma_high_median=float(np.median(g[high])),
                gamma_low_median=float(np.median(g[~high])), interface_width=iw,
                n_interfaces=n_int, high_at_top=bool(x[-1] > x[0]))


def lever_rule(gap_hat: float, gamma_mean: float, gamma_low: float,
               gamma_high: float) -> dict:
    r"""Band widths of two plateaus at ``gamma_low`` and ``gamma_high`` carrying the mean rate:

    .. math:: \gamma_m H = \gamma_{low} w_{low} + \gamma_{high} w_{high}, \qquad
              w_{low} + w_{high} = H .

    Returns ``width_high_lever_rule`` and ``width_low_lever_rule`` (scaled, d); raises
    ValueError when gamma_mean is not between the two rates."""
    if not gamma_low < gamma_mean < gamma_high:
        raise ValueError(f"lever rule: gamma_mean = {gamma_mean:g} is not between the plateau "
                         f"rates {gamma_low:g} and {gamma_high:g}")
    w_high = gap_hat * (gamma_mean - gamma_low) / (gamma_high - gamma_low)
    return dict(width_high_lever_rule=w_high, width_low_lever_rule=gap_hat - w_high)


