r"""Steady flow of a layer down an inclined plane (chute), solved with FiPy.

Geometry: depth H on a plane inclined at theta, z = 0 at the (no-slip) base, free surface at
z = H (no stress). Scaled units d = rho_s = k = 1 (k/d Hookean); the scaled gravity is
g_hat = g rho_s d / S with S the stress unit (k Hertz, k/d Hookean).

Equations (scaled)
------------------
Momentum along the slope, with the lithostatic pressure of the normal balance,

.. math::

    \phi \partial_t u = \partial_z \tau + \phi \hat g \sin\theta, \qquad
    p(z) = \hat g \cos\theta \int_z^H \phi\, dz', \qquad
    \tau = \tau_r(\phi, \partial_z u, Bo^*) ,

where phi(z) = volume_fraction(p(z), gamma_hat) inverts the pressure closure (Eq. 10) and
tau_r = eta p is the regularised shear stress of :mod:`._local` with eta from Eqs. (13)-(15),
(19)/(25). At steady state tau / p = tan(theta) at every depth.

Numerics: cell-centred finite volumes (FiPy ``Grid1D``), u fixed at the base face, zero flux at the
free surface. Implicit Euler in pseudo-time from rest with a growing step (pseudo-transient
continuation: the last steps have dt ~ 1e12 / gamma_char, i.e. Newton on the steady equation).
In each step the stress is linearised with the analytic tangent at fixed pressure,
tau(g) ~ tau(g^k) + tau'(g^k) (g - g^k): a ``DiffusionTerm`` with coefficient tau' and an explicit
flux divergence; p and phi are updated between sweeps. Sweeps stop on a relative update below
``sweep_tol``; a step whose sweeps do not converge is retried with dt / 4; a collapse of dt or no
steady state by ``max_steps`` raises :class:`ConvergenceError`. The scheme is second order in the
cell size for smooth profiles; the Bagnold profile has gamma ~ sqrt(H - z), whose singular
derivative at the surface limits the observed order (see docs/continuum.md).

The semi-analytic reference :func:`chute_quadrature` integrates the same (regularised) model by
quadrature: at each pressure it solves tau_r(p, gamma) = tan(theta) p for gamma on the branch
reached from rest, and integrates dz = -dp / (g_hat cos(theta) phi), du = gamma dz.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import closures
from ..parameters import ParameterSet
from ._common import ConvergenceError, NoSteadyStateError, Scales, code_version, scales
from ._local import _call, _p_floor, local_state, tau_at_pressure

__all__ = ["ChuteResult", "solve_chute", "chute_quadrature", "bagnold_velocity",
           "bagnold_parameter_set", "yield_plug_depth"]


# ---------------------------------------------------------------------------------------------
# result
# ---------------------------------------------------------------------------------------------

@dataclass
class ChuteResult:
    """Steady chute profile. Arrays in SI at the cell centres (``z`` from the base, in m).

    Attributes
    ----------
    z, velocity, phi, pressure, shear_rate : ndarray
        Height [m], velocity [m/s], volume fraction, pressure [Pa], shear rate [1/s].
    z_hat, u_hat, p_hat, gamma_hat : ndarray
        The same in scaled units.
    surface_velocity : float
        Velocity at the free surface [m/s].
    info : dict
        Parameters, numerics (cells, steps, sweeps, residual, wall time), code version.
    """

    z: np.ndarray
    velocity: np.ndarray
    phi: np.ndarray
    pressure: np.ndarray
    shear_rate: np.ndarray
    z_hat: np.ndarray
    u_hat: np.ndarray
    p_hat: np.ndarray
    gamma_hat: np.ndarray
    surface_velocity: float
    scales: Scales
    info: dict = field(default_factory=dict)

    @property
    def depth(self) -> float:
        """Layer depth H [m]."""
        return self.info["depth"]

    def plug_depth(self, threshold: float = 1e-2) -> float:
        """Depth [m] of the near-surface plug: the top region where the shear rate is below
        ``threshold`` times its maximum (0 when the top cell shears)."""
        g = np.abs(self.gamma_hat)
        sheared = np.nonzero(g >= threshold * g.max())[0]
        if sheared.size == 0:
            return self.depth
        top = sheared[-1]
        if top == g.size - 1:
            return 0.0
        # interpolate the crossing between the last sheared cell and the next one
        g0, g1 = g[top], g[top + 1]
        t = threshold * g.max()
        frac = (g0 - t) / (g0 - g1) if g0 != g1 else 0.0
        z_edge = self.z[top] + frac * (self.z[top + 1] - self.z[top])
        return float(self.depth - z_edge)

    def to_frame(self):
        """Profile as a pandas DataFrame (SI and scaled columns)."""
        import pandas as pd

        return pd.DataFrame({
            "z_m": self.z, "velocity_m_s": self.velocity, "phi": self.phi,
            "pressure_Pa": self.pressure, "shear_rate_1_s": self.shear_rate,
            "z_hat": self.z_hat, "u_hat": self.u_hat, "p_hat": self.p_hat,
            "gamma_hat": self.gamma_hat,
        })

    def plot(self, ax=None, **kwargs):
        """Velocity profile u(z) (z / H against u / u_surface) on ``ax`` (created if None)."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(4, 4))
        label = kwargs.pop("label", f"theta={self.info['theta_deg']:g} deg, "
                                    f"Bo*={self.info['bond']:g}")
        us = self.surface_velocity if self.surface_velocity else 1.0
        ax.plot(self.velocity / us, self.z / self.depth, label=label, **kwargs)
        ax.set_xlabel("u / u_surface")
        ax.set_ylabel("z / H")
        return ax


# ---------------------------------------------------------------------------------------------
# input checks and the steady-state existence test
# ---------------------------------------------------------------------------------------------

def _check_inputs(theta_deg, depth, diameter, gravity, bond, n_cells):
    th = float(theta_deg)
    if not (0.0 < th < 90.0):
        raise ValueError(f"theta_deg must be in (0, 90) degrees, got {theta_deg!r}")
    h = float(depth)
    if not (h > 0 and math.isfinite(h)):
        raise ValueError(f"depth must be a positive finite number in m, got {depth!r}")
    d = float(diameter)
    if not (d > 0 and math.isfinite(d)):
        raise ValueError(f"diameter must be a positive finite number in m, got {diameter!r}")
    if not h / d >= 2.0:
        raise ValueError(f"depth / diameter must be >= 2 (a continuum needs several grains), "
                         f"got {h / float(diameter):g}")
    g = float(gravity)
    if not (g > 0 and math.isfinite(g)):
        raise ValueError(f"gravity must be a positive finite number in m/s^2, got {gravity!r}")
    b = float(bond)
    if not (b >= 0 and math.isfinite(b)):
        raise ValueError(f"bond must be >= 0 (Bo*), got {bond!r}")
    n = int(n_cells)
    if n != n_cells or n < 4:
        raise ValueError(f"n_cells must be an integer >= 4, got {n_cells!r}")
    return th, h, g, b, n


def _first_root(p: float, tan_t: float, bond: float, params: ParameterSet, g_reg, g_lo, g_hi,
                n_scan: int = 160):
    """Smallest gamma > 0 with tau_r(p, gamma) = tan_t p (the branch reached from rest).

    Returns (gamma, status) with status "ok", "accelerating" (tau_r / p stays below tan_t up to
    the edge of the model's domain) or "static" (never used: the regularised law always has a
    root on its steep low-rate branch when the material is below yield).
    """
    from scipy.optimize import brentq

    gs = np.logspace(math.log10(g_lo), math.log10(g_hi), n_scan)
    ok = _p_floor(gs, bond, params) < p
    if not ok[0]:
        return math.nan, "accelerating"
    last = np.nonzero(~ok)[0]
    if last.size:
        gs = gs[: last[0]]
    f = tau_at_pressure(p, gs, bond, params, g_reg) - tan_t * p
    idx = np.nonzero((f[:-1] < 0.0) & (f[1:] >= 0.0))[0]
    if f[0] >= 0.0:
        return float(gs[0]), "ok"
    if idx.size == 0:
        return math.nan, "accelerating"
    i = idx[0]

    def F(x):
        return float(tau_at_pressure(p, x, bond, params, g_reg) - tan_t * p)

    r = brentq(F, gs[i], gs[i + 1], xtol=1e-300, rtol=1e-15, maxiter=200)
    return r, "ok"


def _first_root_vec(p: np.ndarray, tan_t: float, bond: float, params: ParameterSet, g_reg,
                    g_lo: float, g_hi: float, n_scan: int = 120) -> np.ndarray:
    """Vectorised :func:`_first_root` (NaN where there is none): scan, then a bracketing solve."""
    from scipy.optimize import elementwise

    p = np.asarray(p, dtype=float)
    gs = np.logspace(math.log10(g_lo), math.log10(g_hi), n_scan)
    P, G = np.meshgrid(p, gs, indexing="ij")
    ok = _p_floor(G, bond, params) < P
    ok &= np.cumprod(ok, axis=1).astype(bool)          # up to the first unreachable rate
    F = np.full(P.shape, np.nan)
    F[ok] = tau_at_pressure(P[ok], G[ok], bond, params, g_reg) - tan_t * P[ok]
    up = (F[:, :-1] < 0.0) & (F[:, 1:] >= 0.0)
    has = up.any(axis=1)
    i = np.argmax(up, axis=1)
    out = np.full(p.shape, np.nan)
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


def _existence(params, tan_t, bond, p_max, g_reg, g_hi, theta_deg, g_hat_cos):
    """Raise NoSteadyStateError if tan(theta) is out of the admissible range somewhere."""
    # yield at the base (largest p: smallest cohesive contribution)
    g0 = g_reg if g_reg else 1e-14
    eta_y = float(tau_at_pressure(p_max, np.array([max(g0, 1e-14)]), bond, params, None)[0]
                  ) / p_max
    ge = np.logspace(math.log10(max(g0, 1e-14)), math.log10(g_hi), 200)
    ok = _p_floor(ge, bond, params) < p_max
    eta_curve = tau_at_pressure(p_max, ge[ok], bond, params, None) / p_max
    if tan_t <= eta_curve.min() and tan_t <= eta_y:
        raise NoSteadyStateError(
            "no_flow", theta_deg,
            f"no flow at theta = {theta_deg:g} deg: tan(theta) = {tan_t:.4g} is below the yield "
            f"stress ratio eta(p, gamma_hat -> 0) = {eta_y:.4g} even at the base "
            f"(p_hat = {p_max:.3g}); the layer stays at rest (u = 0)",
            depth_scaled=p_max / g_hat_cos)
    for p in np.geomspace(p_max * 1e-6, p_max, 13):
        _, status = _first_root(p, tan_t, bond, params, g_reg, max(g0, 1e-14) * 1e-2, g_hi,
                                n_scan=120)
        if status == "accelerating":
            raise NoSteadyStateError(
                "accelerating", theta_deg,
                f"no steady state at theta = {theta_deg:g} deg: tan(theta) = {tan_t:.4g} exceeds "
                f"the largest stress ratio the closure reaches at p_hat = {p:.3g} (depth ~ "
                f"{p / g_hat_cos:.3g} d) within its domain; the layer accelerates",
                depth_scaled=p / g_hat_cos)


# ---------------------------------------------------------------------------------------------
# reference solutions
# ---------------------------------------------------------------------------------------------

def bagnold_parameter_set(params: ParameterSet) -> ParameterSet:
    """A copy of ``params`` whose pressure is purely inertial and whose stress ratio depends on I
    only: alpha_int = 1e12 (p_int -> infinity in the harmonic blend of Eq. 10, so p = p_inert to
    a relative 1e-12 and lower) and alpha_2 = 0 (no softness correction, Eq. 15). For this set the
    noncohesive chute solution is exactly Bagnold's profile (:func:`bagnold_velocity`)."""
    import dataclasses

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


def chute_quadrature(params: ParameterSet, *, theta_deg: float, depth: float, diameter: float,
                     density: float, stiffness: float, bond: float = 0.0, gravity: float = 9.81,
                     regularization: float | None = 1e-6, n_out: int = 200,
                     rtol: float = 1e-11) -> ChuteResult:
    """Semi-analytic steady chute profile of the same (regularised) model, by quadrature.

    At each pressure solves tau_r(p, gamma) = tan(theta) p for the smallest gamma (the branch
    reached from rest), then integrates d(depth)/dp = 1 / (g_hat cos(theta) phi(p)) and
    du/dp = -gamma(p) / (g_hat cos(theta) phi(p)) with ``scipy.integrate.solve_ivp`` (DOP853,
    ``rtol``) from the free surface (p = 0) down to depth H. Output on ``n_out`` uniform points.
    Same arguments as :func:`solve_chute`.
    """
    from scipy.integrate import solve_ivp

    th, H, grav, bond, _ = _check_inputs(theta_deg, depth, diameter, gravity, bond, 4)
    sc = scales(params, diameter, density, stiffness)
    h = H / sc.length
    g_hat = grav * sc.density * sc.length / sc.stress
    c, s = math.cos(math.radians(th)), math.sin(math.radians(th))
    tan_t = s / c
    g_char = math.sqrt(g_hat * h)
    g_reg = None if regularization is None else float(regularization) * g_char
    g_hi = 10.0 * g_char
    g_lo = (g_reg * 1e-3) if g_reg else 1e-12 * g_char
    p_max = g_hat * c * closures.PHI_MAX * h
    _existence(params, tan_t, bond, p_max, g_reg, g_hi, th, g_hat * c)

    def state(p):
        gam, status = _first_root(p, tan_t, bond, params, g_reg, g_lo, g_hi)
        if status != "ok":
            raise NoSteadyStateError("accelerating", th, f"no root of tau = tan(theta) p at "
                                     f"p_hat = {p:.3g}")
        ge = gam if g_reg is None else math.hypot(gam, g_reg)
        phi = float(_call(closures.volume_fraction, p, ge, bond, params, check=False))
        return gam, phi

    def rhs(p, y):
        gam, phi = state(p)
        w = 1.0 / (g_hat * c * phi)
        return [w, gam * w]

    def hit(p, y):
        return y[0] - h
    hit.terminal = True

    p0 = 1e-10 * p_max   # the first 1e-10 of the pressure range: u contribution ~ 1e-15 H
    y0 = [p0 / (g_hat * c * state(p0)[1]), 0.0]
    sol = solve_ivp(rhs, (p0, p_max), y0, method="DOP853", rtol=rtol, atol=1e-14 * h,
                    events=hit, dense_output=True)
    if sol.status != 1:
        raise ConvergenceError(f"quadrature did not reach depth H (status {sol.status}: "
                               f"{sol.message})")
    p_base = float(sol.t_events[0][0])
    u_surface_minus_base = float(sol.y_events[0][0][1])   # integral of gamma over the layer
    # invert depth(p) on the output grid
    from scipy.optimize import brentq
    z_hat = (np.arange(n_out) + 0.5) * h / n_out
    p_out = np.empty(n_out)
    for i, z in enumerate(z_hat):
        depth_i = h - z
        p_out[i] = brentq(lambda p: sol.sol(p)[0] - depth_i, p0, p_base, xtol=1e-300,
                          rtol=1e-15)
    q = sol.sol(p_out)
    u_hat = u_surface_minus_base - q[1]
    st = [state(p) for p in p_out]
    gam = np.array([a for a, _ in st])
    phi = np.array([b for _, b in st])
    info = dict(method="quadrature", theta_deg=th, depth=H, bond=bond, params=params.name,
                regularization=regularization, rtol=rtol, code_version=code_version())
    return ChuteResult(z=z_hat * sc.length, velocity=u_hat * sc.velocity, phi=phi,
                       pressure=p_out * sc.stress, shear_rate=gam * sc.rate, z_hat=z_hat,
                       u_hat=u_hat, p_hat=p_out, gamma_hat=gam,
                       surface_velocity=u_surface_minus_base * sc.velocity, scales=sc, info=info)


# ---------------------------------------------------------------------------------------------
# FiPy solver
# ---------------------------------------------------------------------------------------------

def solve_chute(params: ParameterSet, *, theta_deg: float, depth: float, diameter: float,
                density: float, stiffness: float, bond: float = 0.0, gravity: float = 9.81,
                n_cells: int = 200, regularization: float | None = 1e-6,
                sweep_tol: float = 1e-9, steady_tol: float = 1e-7, max_steps: int = 200,
                max_sweeps: int = 40, check_existence: bool = True) -> ChuteResult:
    r"""Steady velocity profile of a layer flowing down an incline (FiPy finite volumes).

    Parameters
    ----------
    params : ParameterSet
        Closure constants, e.g. ``parameter_set("hertz-vdw", mu=0.1)``.
    theta_deg : float
        Inclination [deg], 0 < theta < 90.
    depth : float
        Layer depth H [m], at least 2 diameters.
    diameter : float
        Particle diameter d [m].
    density : float
        Solid density rho_s [kg/m^3].
    stiffness : float
        Contact stiffness k: [Pa] for Hertz sets, [N/m] for Hookean sets.
    bond : float, default 0
        Modified Bond number Bo* (Sec. II); 0 is noncohesive.
    gravity : float, default 9.81
        [m/s^2].
    n_cells : int, default 200
        Uniform finite-volume cells across the depth.
    regularization : float or None, default 1e-6
        Regularising rate gamma_r as a fraction of gamma_char = sqrt(g_hat H/d) (scaled), see
        :mod:`cohesive_rheology.continuum._local`; None switches it off (a plug then fails).
    sweep_tol : float
        Relative velocity update at which the sweeps of a step stop.
    steady_tol : float
        Steady state: ``max |d tau/dz + phi g sin(theta)| / (g_hat sin(theta))`` below this.
    max_steps, max_sweeps : int
        Limits of the pseudo-time march and of the sweeps per step.
    check_existence : bool
        Test first whether a steady state exists (raises :class:`NoSteadyStateError`).

    Returns
    -------
    ChuteResult

    Raises
    ------
    ValueError
        Bad input (names the input and its valid range).
    NoSteadyStateError
        ``reason="accelerating"`` (tan theta above the largest stress ratio at some depth) or
        ``"no_flow"`` (below the yield stress ratio everywhere).
    ConvergenceError
        The sweeps or the pseudo-time march failed.
    """
    from fipy import (CellVariable, DiffusionTerm, FaceVariable, Grid1D, TransientTerm)
    from fipy.solvers.scipy import LinearLUSolver

    t_start = time.perf_counter()
    th, H, grav, bond, n = _check_inputs(theta_deg, depth, diameter, gravity, bond, n_cells)
    sc = scales(params, diameter, density, stiffness)
    h = H / sc.length
    g_hat = grav * sc.density * sc.length / sc.stress
    c, s = math.cos(math.radians(th)), math.sin(math.radians(th))
    tan_t = s / c
    g_char = math.sqrt(g_hat * h)
    g_reg = None if regularization is None else float(regularization) * g_char
    if check_existence:
        _existence(params, tan_t, bond, g_hat * c * closures.PHI_MAX * h, g_reg, 10 * g_char,
                   th, g_hat * c)

    dx = h / n
    mesh = Grid1D(nx=n, dx=dx)
    z_c = (np.arange(n) + 0.5) * dx
    # initial guess: the local balance tau_r(p, gamma) = tan(theta) p on the branch reached from
    # rest (first root), with p from phi = 0.58; the march then converges the coupled problem.
    pf0 = g_hat * c * 0.58 * (h - np.arange(n + 1) * dx)
    g0 = _first_root_vec(np.maximum(pf0[:-1], 1e-300), tan_t, bond, params, g_reg,
                         (g_reg * 1e-3) if g_reg else 1e-12 * g_char, 10 * g_char)
    g0 = np.where(np.isfinite(g0), g0, 0.0)
    u0 = np.cumsum(g0 * dx) - 0.5 * g0[0] * dx     # g0 lives on the faces 0..n-1
    u = CellVariable(mesh=mesh, value=u0, hasOld=True, name="u")
    u.constrain(0.0, mesh.facesLeft)
    kt = FaceVariable(mesh=mesh, value=0.0)
    flux = FaceVariable(mesh=mesh, rank=1, value=0.0)
    phi_var = CellVariable(mesh=mesh, value=0.58)
    src = CellVariable(mesh=mesh, value=0.58 * g_hat * s)
    eq = TransientTerm(coeff=phi_var) == DiffusionTerm(coeff=kt) + flux.divergence + src
    solver = LinearLUSolver(tolerance=1e-13, criterion="RHS", iterations=5)

    phi_c = np.full(n, 0.58)

    def update(uval):
        """Face shear rates, stresses and tangents from u; phi at the cells from the faces.

        phi is evaluated at the faces, where (p, gamma) are known to second order, and averaged
        to the cells (the top face, p = 0, is extrapolated linearly): evaluating it at the cell
        centres from averaged rates is first order in the top cell and pollutes p below."""
        nonlocal phi_c
        phi_used = phi_c
        gf = np.empty(n + 1)
        gf[1:-1] = np.diff(uval) / dx
        gf[0] = uval[0] / (0.5 * dx)
        gf[-1] = 0.0
        pf = g_hat * c * np.concatenate([np.cumsum((phi_c * dx)[::-1])[::-1], [0.0]])
        pc = pf[1:] + 0.5 * g_hat * c * phi_c * dx
        st = local_state(pf[:-1], gf[:-1], bond, params, g_reg)
        phi_f = np.concatenate([st.phi, [2.0 * st.phi[-1] - st.phi[-2]]])
        phi_c = np.clip(0.5 * (phi_f[:-1] + phi_f[1:]), 1e-3, closures.PHI_MAX - 1e-6)
        k_f = np.concatenate([st.dtau, [0.0]])
        tau_f = np.concatenate([st.tau, [0.0]])
        return gf, tau_f, k_f, pc, phi_used

    def steady_residual(uval):
        gf, tau_f, _, _, phi_used = update(uval)
        r = np.diff(tau_f) / dx + phi_used * g_hat * s
        return float(np.max(np.abs(r)) / (g_hat * s))

    dt_max = 1e12 / g_char
    dt = dt_max   # the initial guess is close: try the steady (Newton-like) step at once
    steps = sweeps_total = 0
    res = math.inf
    uval = u.value.copy()
    while steps < max_steps:
        steps += 1
        u.updateOld()
        u_old = u.value.copy()
        phi_keep = phi_c.copy()
        converged = False
        for k in range(max_sweeps):
            try:
                gf, tau_f, k_f, pc, phi_used = update(u.value)
            except ValueError:          # a state outside the closure's domain: back off
                break
            # the weight (source) and the pressure in tau(g, p) use the same phi: then the
            # linearisation at fixed p is consistent (tau / p = tan(theta) is a local balance)
            kt.setValue(k_f)
            flux.setValue(((tau_f - k_f * gf))[None, :])
            phi_var.setValue(phi_used)
            src.setValue(phi_used * g_hat * s)
            prev = u.value.copy()
            eq.sweep(var=u, dt=dt, solver=solver)
            sweeps_total += 1
            du = np.max(np.abs(u.value - prev))
            scale_u = max(np.max(np.abs(u.value)), 1e-300)
            if not np.all(np.isfinite(u.value)):
                break
            if du <= sweep_tol * scale_u:
                converged = True
                break
        if not converged:
            u.setValue(u_old)
            phi_c = phi_keep.copy()
            dt /= 4.0
            if dt < 1e-8 / g_char:
                raise ConvergenceError(
                    f"chute: time step collapsed to {dt * g_char:.2e} / gamma_char after "
                    f"{steps} steps (theta={th}, Bo*={bond}, n_cells={n})")
            continue
        if dt >= dt_max:
            res = steady_residual(u.value)
            if res < steady_tol:
                break
        dt = min(dt * (8.0 if k <= 3 else 2.0), dt_max)
    else:
        raise ConvergenceError(f"chute: no steady state after {max_steps} pseudo-time steps "
                               f"(last steady residual {res:.2e}, tolerance {steady_tol:g})")
    uval = u.value.copy()
    gf, tau_f, _, pc, _ = update(uval)
    gc = 0.5 * (gf[:-1] + gf[1:])
    # surface velocity: extrapolate with the top half cell (zero stress -> g from the top face)
    u_surf = uval[-1] + 0.5 * dx * gf[-2] * 0.5
    info = dict(method="fipy", theta_deg=th, depth=H, bond=bond, params=params.name,
                n_cells=n, steps=steps, sweeps=sweeps_total, steady_residual=res,
                regularization=regularization, gamma_reg_hat=g_reg, g_hat=g_hat,
                wall_time_s=time.perf_counter() - t_start, code_version=code_version(),
                engine="fipy")
    return ChuteResult(z=z_c * sc.length, velocity=uval * sc.velocity, phi=phi_c.copy(),
                       pressure=pc * sc.stress, shear_rate=gc * sc.rate, z_hat=z_c, u_hat=uval,
                       p_hat=pc, gamma_hat=gc, surface_velocity=float(u_surf * sc.velocity),
                       scales=sc, info=info)
