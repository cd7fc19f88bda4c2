r"""The inverse of the blended pressure in phi: the volume fraction at a given pressure."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..parameters import ParameterSet
from .domain import PHI_MAX, as_f64, check_bond, check_params, check_range, check_rate
from .equations import p_cohesive_2, p_intermediate

__all__ = ["volume_fraction"]


def volume_fraction(p_hat: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet,
                    *, check: bool = True):
    r"""Volume fraction at which the blended pressure (Eq. 10) equals ``p_hat``.

    The inverse of :func:`~cohesive_rheology.pressure` in phi on the branch where p is monotone
    increasing in phi: the whole range 0 < phi < pi/sqrt(18) without cohesion, and phi_a < phi
    with cohesion (below phi_a the ``|phi - phi_a|`` of Eq. (11) makes p decrease with phi).
    Above phi_c and for Bo* = 0 the inverse is closed form; cohesive points below phi_c are solved
    by a vectorised bracketing root finder (``scipy.optimize.elementwise.find_root``).

    Parameters
    ----------
    p_hat : array_like
        Scaled pressure (p d/k Hookean, p/k Hertz), > 0.
    gamma_hat : array_like
        Scaled shear rate: 0 (at rest, where the inverse of the static pressure is returned) or
        1e-100 <= gamma_hat <= 100.
    bond : array_like
        Bo*, 0 <= Bo* <= 1.
    params : ParameterSet
        Model constants.

    Returns
    -------
    float or ndarray
        Volume fraction.

    Raises
    ------
    ValueError
        Bad input, or a pressure outside the range the model reaches on the monotone branch
        (the message says how many points and the reachable range).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> p = cr.pressure(0.60, 1e-3, 5e-5, ps)
    >>> round(cr.volume_fraction(p, 1e-3, 5e-5, ps), 12)
    0.6
    >>> round(cr.volume_fraction(cr.pressure(0.63, 0.0, 0.0, ps), 0.0, 0.0, ps), 12)   # at rest
    0.63
    """
    from scipy.optimize import elementwise

    check_params(params)
    scalar = np.ndim(p_hat) == 0 and np.ndim(gamma_hat) == 0 and np.ndim(bond) == 0
    ph = as_f64(p_hat, "p_hat")
    g = as_f64(gamma_hat, "gamma_hat")
    b = as_f64(bond, "bond")
    if check:
        with np.errstate(invalid="ignore"):
            check_range("p_hat", ph, ~((ph > 0.0) & np.isfinite(ph)), "0 < p_hat < inf")
        check_rate("gamma_hat", g, all_rates=False)
        check_bond(b)
    ph, g, b = (np.atleast_1d(x) for x in np.broadcast_arrays(ph, g, b))
    phi_c, chi, eps, a_qs, a_int = params.require("phi_c", "chi", "eps", "alpha_qs",
                                                  "alpha_int")
    cohesive = b > 0.0
    bb = p_intermediate(g, eps, chi, a_int)
    if np.any(cohesive):
        (a_coh2,) = params.require("alpha_coh2")
        bb = bb + p_cohesive_2(b, eps, chi, a_coh2)
    above = ph >= bb
    out = np.full(ph.shape, np.nan)
    # above phi_c: p = a_qs (phi - phi_c)^eps + bb
    with np.errstate(invalid="ignore"):
        out = np.where(above, phi_c + (np.maximum(ph - bb, 0.0) / a_qs) ** (1.0 / eps), out)
    below = ~above
    if np.any(below):
        (a_inert,) = params.require("alpha_inert")
        # 1/p = 1/a + 1/b  ->  a = p b / (b - p)
        with np.errstate(divide="ignore", invalid="ignore"):
            a_target = np.where(below, ph * bb / (bb - ph), 1.0)
        nonc = below & ~cohesive
        if np.any(nonc):
            s = (a_inert * g * g / a_target) ** (1.0 / chi)
            out = np.where(nonc, phi_c - s, out)
        coh = below & cohesive
        if np.any(coh):
            phi_a, a_coh1 = params.require("phi_a", "alpha_coh1")
            idx = np.nonzero(coh)
            at, gg, bo = a_target[idx], g[idx], b[idx]
            smax = phi_c - phi_a

            def resid(s, at, gg, bo):
                # log a(s) - log a_target; a(s) = p_inert + p_coh1 decreases in s on (0, phi_c - phi_a)
                a = a_inert * gg * gg / s ** chi + a_coh1 * bo * (smax - s) / s
                with np.errstate(divide="ignore"):   # a(s_max) = 0 at rest: log 0 = -inf
                    return np.log(a) - np.log(at)

            lo = np.full(at.shape, smax * 1e-15)
            hi = np.full(at.shape, smax)
            ok = resid(hi, at, gg, bo) <= 0.0
            sol = np.full(at.shape, np.nan)
            if np.any(ok):
                res = elementwise.find_root(resid, (lo[ok], hi[ok]), args=(at[ok], gg[ok],
                                                                             bo[ok]),
                                            tolerances=dict(xatol=1e-15, xrtol=1e-14))
                sol[ok] = np.where(res.success, phi_c - res.x, np.nan)
            out[idx] = sol
    bad = ~((out > 0.0) & (out < PHI_MAX) & np.isfinite(out))
    if np.any(bad):
        n = int(np.count_nonzero(bad))
        raise ValueError(
            f"p_hat: {n} of {ph.size} entries have no volume fraction on the monotone branch of "
            f"Eq. (10) within 0 < phi < {PHI_MAX!r} (phi > phi_a = {params.phi_a} when "
            f"Bo* > 0); first such p_hat = {float(ph[bad].flat[0])!r} at gamma_hat = "
            f"{float(g[bad].flat[0])!r}, bond = {float(b[bad].flat[0])!r}")
    return float(out[0]) if scalar else out
