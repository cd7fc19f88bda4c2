r"""Local constitutive law at an imposed pressure, shared by the continuum solvers.

Both solvers know the pressure p at every point (lithostatic in the chute, uniform in plane shear)
and the shear rate gamma_hat; the volume fraction follows from the pressure closure (Eq. 10)
through :func:`cohesive_rheology.closures.volume_fraction`, and the shear stress is
tau = eta(phi, gamma_hat, Bo*) p with eta from Eqs. (13)-(15), (19)/(25)/(26).

Regularisation for gamma_hat -> 0
---------------------------------
At rest the stress ratio is indeterminate (the closures require gamma_hat > 0) and the secant
viscosity tau / gamma_hat diverges. With a regularising rate gamma_r > 0 the solvers use

.. math:: \tau_r(\dot\gamma) = \tau(\gamma_e)\,\dot\gamma/\gamma_e, \qquad
          \gamma_e = \sqrt{\dot\gamma^2 + \gamma_r^2}

(Bercovier & Engelman 1980 type). It is odd in gamma_hat, smooth, equal to tau up to a relative
O((gamma_r / gamma_hat)^2) where the material flows, and a steep Newtonian branch of viscosity
tau(gamma_r) / gamma_r where it is (nearly) at rest (plugs, unsheared bands). ``gamma_r = None``
switches it off: the closure is then evaluated at |gamma_hat| and a zero shear rate raises.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import closures
from ..parameters import ParameterSet


def _call(fn, *args, **kw):
    """Call a closure on float64 arrays; pads size-1 inputs to size 2 and unpads the result.

    Broadcasts the three state inputs to one contiguous shape first (the closures' compiled fast
    path takes contiguous arrays of two or more entries).
    """
    bc = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in args[:3]))
    shape = bc[0].shape
    arrs = [np.array(a, dtype=float, copy=True) for a in bc]
    if int(np.prod(shape)) == 1:
        padded = [np.full(2, float(a.reshape(-1)[0])) for a in arrs]
        out = fn(*padded, *args[3:], **kw)
        if isinstance(out, tuple):
            return type(out)(*(np.asarray(x)[:1].reshape(shape) for x in out))
        return np.asarray(out)[:1].reshape(shape)
    return fn(*arrs, *args[3:], **kw)


class LocalState(NamedTuple):
    """Local state at imposed pressure (scaled units), arrays of one shape."""

    phi: np.ndarray        #: volume fraction from Eq. (10) inverted at (p, gamma_e)
    tau: np.ndarray        #: regularised shear stress tau_r (odd in gamma_hat)
    dtau: np.ndarray       #: d tau_r / d gamma_hat at fixed p (analytic, closures' derivatives)
    eta: np.ndarray        #: stress ratio at gamma_e
    dphi: np.ndarray | None = None   #: d phi / d gamma_hat at fixed p (None where not computed)


def local_state(p: np.ndarray, gamma: np.ndarray, bond: float, params: ParameterSet,
                gamma_reg: float | None) -> LocalState:
    """Volume fraction, regularised shear stress and its tangent at fixed pressure.

    Parameters
    ----------
    p : ndarray
        Scaled pressure (> 0).
    gamma : ndarray
        Scaled shear rate (any sign; the law is odd in it).
    bond : float
        Bo*.
    params : ParameterSet
        Closure constants.
    gamma_reg : float or None
        Regularising rate gamma_r (scaled), or None for none.

    Returns
    -------
    LocalState
    """
    p = np.asarray(p, dtype=float)
    g = np.asarray(gamma, dtype=float)
    p, g = np.broadcast_arrays(p, g)
    if gamma_reg is None:
        ge = np.abs(g)
        if np.any(ge <= 0.0):
            raise FloatingPointError(
                "zero shear rate met with the regularisation switched off (gamma_reg=None); "
                "the stress ratio of a static packing is indeterminate: set gamma_reg > 0")
    else:
        ge = np.sqrt(g * g + gamma_reg * gamma_reg)
    phi = _call(closures.volume_fraction, p, ge, bond, params, check=False)
    sd = _call(closures.stress_derivatives, phi, ge, bond, params, check=False)
    pd = _call(closures.pressure_derivatives, phi, ge, bond, params, check=False)
    eta = np.asarray(sd.eta, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        dphi_dg = -np.asarray(pd.dp_dgamma) / np.asarray(pd.dp_dphi)
        dT = p * (np.asarray(sd.deta_dgamma) + np.asarray(sd.deta_dphi) * dphi_dg)
    dphi_dg = np.where(np.isfinite(dphi_dg), dphi_dg, 0.0)
    bad = ~np.isfinite(dT)
    if np.any(bad):
        # dp/dphi vanishes at phi = phi_c (eps > 1 above, harmonic blend below), where phi(p, g)
        # has an infinite slope: fall back to a centred difference of tau at fixed p there.
        h = 1e-6 * ge[bad]
        tp = _tau_plain(p[bad], ge[bad] + h, bond, params)
        tm = _tau_plain(p[bad], ge[bad] - h, bond, params)
        dT = dT.copy()
        dT[bad] = (tp - tm) / (2.0 * h)
    T = eta * p
    if gamma_reg is None:
        s = np.sign(g)
        return LocalState(phi, s * T, dT, eta, s * dphi_dg)
    tau = T * g / ge
    dtau = dT * (g / ge) ** 2 + T * gamma_reg ** 2 / ge ** 3
    return LocalState(phi, tau, dtau, eta, dphi_dg * g / ge)


def _p_floor(g, bond, params):
    """Smallest pressure reachable on the monotone branch of Eq. (10) at rate g: at phi = phi_a
    with cohesion (where p_coh,1 of Eq. 11 vanishes and the branch ends), at phi = 1e-3 without
    (times 1 + 1e-9)."""
    phi_lo = params.phi_a if bond > 0 else 1e-3
    # relative margin: volume_fraction's inversion needs p a rounding error above the edge
    return _call(closures.pressure, phi_lo, g, bond, params, check=False) * (1.0 + 1e-9)


def _tau_plain(p, g, bond, params):
    phi = _call(closures.volume_fraction, p, g, bond, params, check=False)
    return _call(closures.stress_ratio, phi, g, bond, params, check=False) * p


def tau_at_pressure(p, gamma, bond, params, gamma_reg):
    """Regularised shear stress tau_r at fixed pressure (no derivatives)."""
    p = np.asarray(p, dtype=float)
    g = np.asarray(gamma, dtype=float)
    p, g = np.broadcast_arrays(p, g)
    ge = np.abs(g) if gamma_reg is None else np.sqrt(g * g + gamma_reg * gamma_reg)
    T = _tau_plain(p, ge, bond, params)
    return T * (np.sign(g) if gamma_reg is None else g / ge)


class TabulatedLaw:
    r"""The regularised local law at one fixed pressure, tabulated for speed.

    T(gamma_e) = eta p and phi(gamma_e) are evaluated with the closures (and the analytic
    tangent dT/d gamma_e) on ``n`` points uniform in ln gamma_e between ``g_lo`` and ``g_cap``,
    and interpolated with cubic Hermite polynomials in ln gamma_e (C^1, interpolation error
    O(h^4): below 1e-9 relative for the default 4000 points, checked in the tests). The
    regularisation tau_r = T(gamma_e) gamma / gamma_e is applied exactly on top. Beyond
    ``g_cap`` (the edge of the model's domain) T is continued as T_cap gamma_e / g_cap.
    """

    def __init__(self, p: float, bond: float, params: ParameterSet, gamma_reg: float | None,
                 g_lo: float, g_cap: float, n: int = 4000):
        from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

        self.p, self.gamma_reg, self.g_lo, self.g_cap = float(p), gamma_reg, g_lo, g_cap
        x = np.linspace(np.log(g_lo), np.log(g_cap), n)
        ge = np.exp(x)
        st = local_state(np.full(n, p), ge, bond, params, None)
        self._T = CubicHermiteSpline(x, st.tau, st.dtau * ge)        # dT/dx = dT/dg * g
        self._phi = PchipInterpolator(x, st.phi)
        # continuation beyond the domain edge: Newtonian with the secant slope T/g there
        # (positive: the tangent at the edge can be negative, which would be unbounded
        # anti-diffusion)
        self._T_cap = float(st.tau[-1])
        self._dT_cap = self._T_cap / g_cap
        self._phi_cap = float(st.phi[-1])

    def state(self, gamma: np.ndarray) -> LocalState:
        """LocalState at the rates ``gamma`` (any sign)."""
        g = np.asarray(gamma, dtype=float)
        gr = self.gamma_reg
        ge = np.abs(g) if gr is None else np.sqrt(g * g + gr * gr)
        if np.any(ge <= 0.0):
            raise FloatingPointError("zero shear rate with the regularisation switched off")
        gi = np.clip(ge, self.g_lo, self.g_cap)
        x = np.log(gi)
        T = self._T(x)
        dT = self._T(x, 1) / gi
        phi = self._phi(x)
        dphi = self._phi(x, 1) / gi
        over = ge > self.g_cap
        if np.any(over):
            T = np.where(over, self._T_cap + self._dT_cap * (ge - self.g_cap), T)
            dT = np.where(over, self._dT_cap, dT)
            phi = np.where(over, self._phi_cap, phi)
            dphi = np.where(over, 0.0, dphi)
        if np.any(ge < self.g_lo):
            raise ValueError(f"rate below the table (gamma_e < {self.g_lo:g})")
        eta = T / self.p
        if gr is None:
            return LocalState(phi, np.sign(g) * T, dT, eta, np.sign(g) * dphi)
        return LocalState(phi, T * g / ge, dT * (g / ge) ** 2 + T * gr * gr / ge ** 3, eta,
                          dphi * g / ge)
