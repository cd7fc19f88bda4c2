r"""The steady chute balance tau_r(p, gamma) = tan(theta) p on the branch reached from rest.

At every depth of a steady chute the regularised stress ratio of :mod:`._local` equals
tan(theta). At fixed p the equation can have several roots in gamma when the stress ratio first
falls and then rises with the rate (Hookean sets with a small alpha_4: a creeping root on the
steep regularised branch, an unstable middle root and a flowing root). A layer started from rest
shears until the stress ratio first reaches tan(theta): the **smallest** root. That is the branch
the chute solvers hold everywhere; where the creeping root ceases to exist (a fold of the local
law) the rate jumps to the flowing root, which places a rate discontinuity at the yield surface.
"""

from __future__ import annotations

import math

import numpy as np

from ..parameters import ParameterSet
from ._local import _p_floor, tau_at_pressure

__all__ = ["RestBranch"]


class RestBranch:
    """Smallest root gamma(p) of tau_r(p, gamma) = tan_t p, vectorised, and its crossings.

    Parameters
    ----------
    tan_t : float
        tan(theta).
    bond : float
        Bo*.
    params : ParameterSet
        Closure constants.
    g_reg : float or None
        Regularising rate (scaled).
    g_lo, g_hi : float
        Scan range of the rate (scaled): a log-uniform scan of ``n_scan`` points finds the
        first sign change, a bracketing solver (``scipy.optimize.elementwise.find_root``,
        relative tolerance 1e-14) refines it.
    """

    def __init__(self, tan_t: float, bond: float, params: ParameterSet, g_reg, g_lo: float,
                 g_hi: float, n_scan: int = 120):
        self.tan_t, self.bond, self.params, self.g_reg = tan_t, bond, params, g_reg
        self.g_lo, self.g_hi = g_lo, g_hi
        self.gs = np.logspace(math.log10(g_lo), math.log10(g_hi), n_scan)

    def rate(self, p: np.ndarray) -> np.ndarray:
        """Smallest root at each pressure (scaled); NaN where there is none."""
        from scipy.optimize import elementwise

        bond, params, g_reg, tan_t, gs = self.bond, self.params, self.g_reg, self.tan_t, self.gs
        p = np.asarray(p, dtype=float)
        out = np.full(p.shape, np.nan)
        if p.size == 0:
            return out
        P, G = np.meshgrid(p, gs, indexing="ij")
        Ge = G if g_reg is None else np.hypot(G, g_reg)    # the closures see gamma_e
        ok = _p_floor(Ge, bond, params) < P
        ok &= np.cumprod(ok, axis=1).astype(bool)          # up to the first unreachable rate
        F = np.full(P.shape, np.nan)
        if np.any(ok):
            F[ok] = tau_at_pressure(P[ok], G[ok], bond, params, g_reg) - tan_t * P[ok]
        up = (F[:, :-1] < 0.0) & (F[:, 1:] >= 0.0)
        has = up.any(axis=1)
        i = np.argmax(up, axis=1)
        first_pos = F[:, 0] >= 0.0
        out[first_pos] = gs[0]
        todo = has & ~first_pos
        if np.any(todo):
            pp = p[todo]

            def f(x, pp):
                return tau_at_pressure(pp, x, bond, params, g_reg) - tan_t * pp

            res = elementwise.find_root(f, (gs[i[todo]], gs[i[todo] + 1]), args=(pp,),
                                        tolerances=dict(xatol=0.0, xrtol=1e-14))
            out[todo] = np.where(res.success, res.x, np.nan)
        return out

    def crossing(self, p_lo: float, p_hi: float, level: float, rtol: float = 1e-10,
                 n: int = 100) -> tuple[float, bool, tuple[float, float]]:
        """Pressure in (p_lo, p_hi) where the rate first reaches ``level``, whether the rate
        jumps there (a fold of the local law) rather than passing ``level`` continuously, and
        the final bracket.

        Assumes rate(p_lo) < level <= rate(p_hi). Vectorised bracketing with ``n`` points per
        round until the bracket is below ``rtol`` relative; the crossing is then interpolated
        linearly in the rate (the bracket midpoint for a jump). A jump is reported when the
        rates at the two ends of the final bracket still differ by more than a factor 1.5.
        """
        a, b = float(p_lo), float(p_hi)
        ga = gb = math.nan
        while b - a > rtol * max(abs(b), 1e-300):
            x = np.linspace(a, b, n + 2)[1:-1]
            g = self.rate(x)
            above = ~(g < level)          # NaN (no root) counts as above: no creeping root
            k = int(np.argmax(above)) if above.any() else n
            if k > 0:
                a, ga = float(x[k - 1]), float(g[k - 1])
            if k < n:
                b, gb = float(x[k]), float(g[k])
        if not np.isfinite(ga):
            ga = float(self.rate(np.array([a]))[0])
        if not np.isfinite(gb):
            gb = float(self.rate(np.array([b]))[0])
        jump = bool(np.isfinite(ga) and np.isfinite(gb) and gb > 1.5 * ga)
        if jump or not (np.isfinite(ga) and np.isfinite(gb)) or gb == ga:
            ps = 0.5 * (a + b)
        else:
            ps = a + (level - ga) / (gb - ga) * (b - a)
        return ps, jump, (a, b)
