r"""Reference solutions of the steady chute: exact (Bagnold), yield estimate, and quadrature.

:func:`chute_quadrature` integrates the same regularised model as
:func:`cohesive_rheology.continuum.solve_chute` without a mesh in z: at each pressure the rate
is the root of tau_r(p, gamma) = tan(theta) p on the branch reached from rest (:mod:`._branch`),
and with dz = dp / (g_hat cos(theta) phi(p)) (depth from the free surface)

.. math:: \delta(p) = \int_0^p \frac{dp'}{\hat g\cos\theta\,\phi(p')}, \qquad
          u_s - u(p) = \int_0^p \frac{\gamma(p')\,dp'}{\hat g\cos\theta\,\phi(p')} .
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import closures
from ..parameters import ParameterSet
from ._common import ConvergenceError, NoSteadyStateError, check_integer, code_version
from ._local import _call
from .chute import ChuteResult, chute_setup, existence

__all__ = ["chute_quadrature", "bagnold_parameter_set", "bagnold_velocity", "yield_plug_depth"]


def bagnold_parameter_set(params: ParameterSet) -> ParameterSet:
    """A copy of ``params`` whose pressure is purely inertial and whose stress ratio depends on I
    only: alpha_int = 1e12 (p_int -> infinity in the harmonic blend of Eq. 10, so p = p_inert to
    a relative 1e-12 and lower) and alpha_2 = 0 (no softness correction, Eq. 15). For this set the
    noncohesive chute solution is exactly Bagnold's profile (:func:`bagnold_velocity`)."""
    return dataclasses.replace(params, name=params.name + " (pure inertial test set)",
                               alpha_int=1e12, alpha_2=0.0)


def bagnold_velocity(params: ParameterSet, theta_deg: float, depth_hat: float, g_hat: float,
                     z_hat: np.ndarray) -> np.ndarray:
    r"""Exact scaled velocity for a purely inertial, noncohesive closure (Bagnold profile).

    With p = alpha_inert gamma^2 / (phi_c - phi)^chi and eta = eta_hard(I) (Eq. 14),
    tau/p = tan(theta) fixes I_theta; phi = phi_c - (alpha_inert I^2)^(1/chi) is uniform,
    p = g_hat cos(theta) phi (H - z), gamma = I sqrt(p), hence

    .. math:: u(z) = \tfrac{2}{3} I_\theta \sqrt{\hat g \cos\theta\, \phi}
              \left[H^{3/2} - (H - z)^{3/2}\right].
    """
    eta_s, a1, i0, b1, phi_c, chi, a_in = params.require(
        "eta_s", "alpha_1", "I_0", "beta_1", "phi_c", "chi", "alpha_inert")
    t = math.tan(math.radians(theta_deg))
    if not eta_s < t < eta_s + a1:
        raise ValueError(f"tan(theta) = {t:.4g} outside (eta_s, eta_s + alpha_1) = "
                         f"({eta_s}, {eta_s + a1}): no Bagnold flow")
    x = (t - eta_s) / (eta_s + a1 - t)           # (I / I_0)^beta_1
    inert = i0 * x ** (1.0 / b1)
    phi = phi_c - (a_in * inert ** 2) ** (1.0 / chi)
    c = math.radians(theta_deg)
    z = np.asarray(z_hat, dtype=float)
    return (2.0 / 3.0) * inert * math.sqrt(g_hat * math.cos(c) * phi) * (
        depth_hat ** 1.5 - np.clip(depth_hat - z, 0.0, None) ** 1.5)


def yield_plug_depth(params: ParameterSet, theta_deg: float, g_hat: float, bond: float) -> float:
    r"""Plug depth (scaled, from the free surface) predicted by the yield criterion.

    In the plug gamma -> 0 and eta -> eta_s + alpha_3 phi Bo*/p (Eqs. 14, 19/25 with W = 1). It
    yields where that equals tan(theta); with p = g_hat cos(theta) phi delta (phi uniform in the
    plug) the depth is delta = alpha_3 Bo* / (g_hat cos(theta) (tan(theta) - eta_s)): linear in
    Bo*. vdW cohesion only.
    """
    eta_s, a3 = params.require("eta_s", "alpha_3")
    c = math.radians(theta_deg)
    return a3 * bond / (g_hat * math.cos(c) * (math.tan(c) - eta_s))


def _breaks(branch, s_hi: float, n_scan: int) -> list[tuple[float, float]]:
    """Brackets (s_a, s_b) of s = sqrt(p) in (0, s_hi), 1e-13 wide, where the rate from rest
    jumps or turns from creep to flow (ratio > 30 between scan points), located by
    :meth:`RestBranch.crossing`."""
    s = np.linspace(0.0, s_hi, n_scan + 1)[1:]
    g = branch.rate(s * s)
    out = []
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = g[1:] / g[:-1]
    for k in np.nonzero(ratio > 30.0)[0]:
        _, _, (pa, pb) = branch.crossing(s[k] ** 2, s[k + 1] ** 2, math.sqrt(g[k] * g[k + 1]),
                                         rtol=1e-13)
        out.append((math.sqrt(pa), math.sqrt(pb)))
    return out


def chute_quadrature(params: ParameterSet, *, theta_deg: float, depth: float, diameter: float,
                     density: float, stiffness: float, bond: float = 0.0, gravity: float = 9.81,
                     regularization: float | None = 1e-6, n_out: int = 200,
                     n_nodes: int = 1200, z_out: np.ndarray | None = None) -> ChuteResult:
    """Semi-analytic steady chute profile of the same (regularised) model, by quadrature.

    The pressure range is cut at the rate jumps and creep-to-flow transitions of the branch
    reached from rest (located to 1e-14 in p); on each piece the integrals of the module
    docstring are taken in s = sqrt(p) on ``n_nodes`` points clustered at both ends
    (s = s_a + (s_b - s_a)(1 - cos(pi x))/2, x uniform), cumulative Simpson rule. The depth
    delta(p) is interpolated by cubic Hermite polynomials with its exact derivative
    1 / (g cos(theta) phi) and inverted at the ``n_out`` output heights (cell centres of a
    uniform grid, as :func:`solve_chute` with ``n_cells = n_out``), or at the heights ``z_out``
    [m] (increasing, inside the layer) when given. Same other arguments as :func:`solve_chute`.

    Returns
    -------
    ChuteResult
        Point values at the output heights; ``info['p_start_hat']`` is the smallest pressure at
        which the closure has a state on the branch from rest (0 when it has one down to the
        surface: above it rate and phi are held at their values there).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> q = chute_quadrature(ps, theta_deg=24, depth=0.01, diameter=1e-3, density=2500,
    ...                      stiffness=1e7, n_out=16, n_nodes=200)
    >>> q.z.size, bool(0 < q.velocity[0] < q.velocity[-1] < q.surface_velocity)
    (16, True)
    """
    from scipy.integrate import cumulative_simpson
    from scipy.interpolate import CubicHermiteSpline
    from scipy.optimize import brentq

    n_out = check_integer("n_out", n_out, 2, 10 ** 6)
    n_nodes = check_integer("n_nodes", n_nodes, 16, 10 ** 6)
    cfg = chute_setup(params, theta_deg, depth, diameter, density, stiffness, bond, gravity,
                      regularization)
    th, sc, h, g_reg, branch = cfg.th, cfg.sc, cfg.h, cfg.g_reg, cfg.branch
    gc = cfg.g_hat * cfg.c
    existence(params, cfg.tan_t, cfg.bond, cfg.p_max, g_reg, cfg.g_hi, th, gc)
    s_hi = math.sqrt(cfg.p_max)
    brk = _breaks(branch, s_hi, 400)
    lows = [0.0] + [b for _, b in brk]
    highs = [a for a, _ in brk] + [s_hi]
    x = np.linspace(0.0, 1.0, n_nodes)
    w = 0.5 * (1.0 - np.cos(np.pi * x))
    dw = 0.5 * np.pi * np.sin(np.pi * x)
    P, D, U, dD, dU, G, PHI = ([] for _ in range(7))
    d0 = u0 = 0.0
    p_start = 0.0
    for a, b in zip(lows, highs):
        # each piece ends on its own side of a break: a jump is never straddled
        sn = a + (b - a) * w
        ds = (b - a) * dw
        pn = sn * sn
        g = branch.rate(pn)
        ok = np.isfinite(g)
        if not ok.any():
            raise NoSteadyStateError("accelerating", th, f"no root of tau_r = tan(theta) p for "
                                     f"{pn[0]:.3g} < p_hat < {pn[-1]:.3g}")
        first = int(np.argmax(ok))
        if not ok[first:].all():
            bad = first + int(np.argmin(ok[first:]))
            raise NoSteadyStateError("accelerating", th, f"no root of tau_r = tan(theta) p at "
                                     f"p_hat = {pn[bad]:.3g}")
        if first > 0:             # no state near the surface: hold the first state there
            if first > 1 or pn[0] > 0.0:
                p_start = max(p_start, float(pn[first]))
            g[:first] = g[first]
        ge = g if g_reg is None else np.hypot(g, g_reg)
        phi = np.empty_like(pn)
        pe = np.maximum(pn, pn[first])
        phi[:] = _call(closures.volume_fraction, np.maximum(pe, 1e-300), ge, cfg.bond, params,
                       check=False)
        fd = 2.0 * sn / (gc * phi)                       # d delta / ds
        dd = d0 + cumulative_simpson(fd * ds, dx=x[1] - x[0], initial=0.0)
        uu = u0 + cumulative_simpson(fd * g * ds, dx=x[1] - x[0], initial=0.0)
        P.append(pn), D.append(dd), U.append(uu), G.append(g), PHI.append(phi)
        dD.append(1.0 / (gc * phi)), dU.append(g / (gc * phi))
        d0, u0 = float(dd[-1]), float(uu[-1])
        if d0 >= h:
            break
    if d0 < h:
        raise ConvergenceError(f"quadrature: depth {d0:.4g} d at the largest pressure, short of "
                               f"H = {h:.4g} d")
    P, D, U, dD, dU = (np.concatenate(v) for v in (P, D, U, dD, dU))
    keep = np.concatenate([[True], np.diff(P) > 0])
    P, D, U, dD, dU = P[keep], D[keep], U[keep], dD[keep], dU[keep]
    depth_of = CubicHermiteSpline(P, D, dD)
    w_of = CubicHermiteSpline(P, U, dU)

    def p_at(delta):
        k = int(np.searchsorted(D, delta))
        lo, hi = P[max(k - 1, 0)], P[min(k, P.size - 1)]
        if lo == hi:
            return float(lo)
        return brentq(lambda p: float(depth_of(p)) - delta, lo, hi, xtol=1e-300, rtol=1e-15)

    p_base = p_at(h)
    u_s = float(w_of(p_base))
    if z_out is None:
        z_hat = (np.arange(n_out) + 0.5) * h / n_out
    else:
        z_hat = np.asarray(z_out, dtype=float) / sc.length
        if z_hat.ndim != 1 or z_hat.size < 2 or np.any(np.diff(z_hat) <= 0) or not (
                0.0 <= z_hat[0] and z_hat[-1] < h):
            raise ValueError(f"z_out must be increasing heights in [0, depth) m, at least two, "
                             f"got {z_out!r}")
    p_out = np.array([p_at(h - z) for z in z_hat])
    u_hat = u_s - w_of(p_out)
    gam = branch.rate(np.maximum(p_out, p_start))
    phi_out = _call(closures.volume_fraction, np.maximum(p_out, p_start),
                    gam if g_reg is None else np.hypot(gam, g_reg), cfg.bond, params,
                    check=False)
    info = dict(method="quadrature", theta_deg=th, depth=cfg.H, bond=cfg.bond,
                params=params.name, regularization=cfg.regularization, gamma_reg_hat=g_reg,
                g_hat=cfg.g_hat, n_nodes=n_nodes, pieces=len(lows),
                breaks_p_hat=[a * a for a, _ in brk], p_start_hat=p_start,
                branch="from rest: the smallest rate with tau_r(p, gamma) = tan(theta) p",
                code_version=code_version())
    return ChuteResult(z=z_hat * sc.length, velocity=u_hat * sc.velocity, phi=phi_out,
                       pressure=p_out * sc.stress, shear_rate=gam * sc.rate, z_hat=z_hat,
                       u_hat=u_hat, p_hat=p_out, gamma_hat=gam,
                       surface_velocity=u_s * sc.velocity, scales=sc, info=info, branch=branch)
