r"""Time-dependent plane shear between two walls, with shear banding, solved with FiPy.

Geometry: a layer 0 < z < H, lower wall at rest, upper wall at speed U, no gravity. Scaled units
d = rho_s = k = 1 (k/d Hookean).

Model
-----
Momentum along the flow, phi du/dt = d S / dz, with the stress

.. math:: S = \tau_r(\dot\gamma; p) - K \xi^2 \, \partial_z^2 \dot\gamma ,

where tau_r = eta(phi, gamma, Bo*) p is the regularised local law of :mod:`._local`. The second
term is the gradient (nonlocal) correction of length xi (``xi_d`` particle diameters; 0 gives
the purely local model) with a constant coefficient K = tau_r(gamma_m)/gamma_m, the secant
viscosity of the homogeneous state at the mean rate gamma_m = U/H. Walls impose u, and the
higher-order condition is d gamma/dz = 0 at both walls.

The normal momentum balance makes p uniform. Two closures of the normal direction are offered:

* ``normal_stress`` (imposed load): p is given; phi(z) = volume_fraction(p, gamma(z)) locally
  (the layer dilates or compacts freely, as under a loaded lid);
* ``phi_mean`` (fixed mean volume fraction, as in the paper's DEM boxes): p(t) is the uniform
  pressure at which the mean of volume_fraction(p, gamma(z)) equals phi_mean.

In both cases the linear stability of the homogeneous state to nonuniform modes is set by
d tau/d gamma at fixed p (for zero-mean perturbations the mass constraint leaves p unchanged),
so bands form where the flow curve at fixed pressure decreases.

Numerics
--------
FiPy integrates the z-derivative of the momentum equation for gamma = du/dz, which is the same
PDE written for the conserved quantity (int gamma dz = U exactly, the wall condition):

.. math:: \partial_t \gamma = \partial_z\left[\phi^{-1} \partial_z\left(\tau_r(\gamma)
          - K\xi^2 \partial_z^2\gamma\right)\right]

as ``TransientTerm() == DiffusionTerm(M C) - DiffusionTerm((M, K xi^2))`` with the mobility
M = 1/phi at the faces and C the chord slope (tau_r(gamma_R) - tau_r(gamma_L)) / (gamma_R -
gamma_L) between neighbouring cells (the analytic tangent where they coincide): at convergence
of the sweeps the face flux is exactly M (tau_R - tau_L)/dz, the conservative discretisation of
the nonlinear law. C is negative in the unstable branch; FiPy's ``DiffusionTerm`` takes it as is
(``ImplicitSourceTerm`` would not). Implicit Euler, sweeps per step with a relative update
tolerance, adaptive time step (halved on failed sweeps, grown on easy ones); the velocity is the
running integral of gamma. The run stops at steady state (uniform S, gamma no longer changing);
no steady state by ``max_strain`` raises :class:`ConvergenceError`.

Beyond the model's domain (at fixed p a fast enough shear dilates the layer to phi_a, below which
Eq. 10 has no monotone branch) transients may briefly overshoot; there the law is continued
as a Newtonian branch tau(cap) gamma / cap from 0.999 of the edge rate (increasing, stable; the
tangent at the edge can be negative), counted in
``info['extension_evaluations']``. ``info['extended_beyond_domain_final']`` says whether the final
state uses it (it must not for a result to be trusted). A steady Picard iteration on
a secant viscosity would hide the instability, so none is used.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import closures
from ..parameters import ParameterSet
from ._common import ConvergenceError, Scales, code_version, scales
from ._local import TabulatedLaw, _call, local_state, tau_at_pressure

__all__ = ["PlaneShearResult", "solve_plane_shear", "solve_plane_shear_scaled",
           "flow_curve", "equal_area_bands", "band_analysis"]


@dataclass
class PlaneShearResult:
    """State of a plane-shear run (steady unless stated in ``info``). SI arrays at cell centres.

    Attributes
    ----------
    z, velocity, phi, pressure, shear_rate, stress : ndarray
        Height [m], velocity [m/s], volume fraction, pressure [Pa] (uniform), shear rate [1/s],
        shear stress S [Pa] (uniform at steady state).
    z_hat, u_hat, gamma_hat, s_hat : ndarray
        Scaled height, velocity, shear rate and stress.
    p_hat : float
        Scaled (uniform) pressure.
    bands : dict
        :func:`band_analysis` of the final profile (scaled and SI entries).
    history : dict of ndarray
        Strain, stress spread, min/max shear rate per accepted step.
    info : dict
        Inputs, numerics, wall time, code version.
    """

    z: np.ndarray
    velocity: np.ndarray
    phi: np.ndarray
    pressure: np.ndarray
    shear_rate: np.ndarray
    stress: np.ndarray
    z_hat: np.ndarray
    u_hat: np.ndarray
    gamma_hat: np.ndarray
    s_hat: np.ndarray
    p_hat: float
    scales: Scales | None
    bands: dict = field(default_factory=dict)
    history: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    @property
    def selected_stress(self) -> float:
        """Mean shear stress S [Pa] (scaled when run without SI scales)."""
        s = float(np.mean(self.s_hat))
        return s * self.scales.stress if self.scales else s

    def to_frame(self):
        """Profile as a pandas DataFrame (SI and scaled columns)."""
        import pandas as pd

        return pd.DataFrame({
            "z_m": self.z, "velocity_m_s": self.velocity, "phi": self.phi,
            "pressure_Pa": self.pressure, "shear_rate_1_s": self.shear_rate,
            "stress_Pa": self.stress, "z_hat": self.z_hat, "u_hat": self.u_hat,
            "gamma_hat": self.gamma_hat, "s_hat": self.s_hat,
        })

    def plot(self, ax=None, **kwargs):
        """Velocity profile (z/H against u/U) on ``ax`` (created if None)."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(4, 4))
        H = self.z_hat[-1] + 0.5 * (self.z_hat[1] - self.z_hat[0])
        U = self.info["u_wall_hat"]
        label = kwargs.pop("label", f"xi={self.info['xi_d']:g} d, N={self.info['n_cells']}")
        ax.plot(self.u_hat / U, self.z_hat / H, label=label, **kwargs)
        ax.set_xlabel("u / U")
        ax.set_ylabel("z / H")
        return ax


# ---------------------------------------------------------------------------------------------
# flow curve, equal-area prediction, band analysis
# ---------------------------------------------------------------------------------------------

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
    phi_lo = (params.phi_a + 1e-9) if bond > 0 else 1e-3
    ok = (_call(closures.pressure, phi_lo, g, bond, params, check=False) < p_hat) & (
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

    def T(x):
        return float(tau_at_pressure(p_hat, np.array([x]), bond, params, gamma_reg)[0])

    gp = minimize_scalar(lambda x: -T(x), bracket=(g[max(i_peak - 1, 0)], g[i_peak],
                                                    g[i_peak + 1])).x if i_peak > 0 else g[0]
    gm = minimize_scalar(T, bracket=(g[i_min - 1], g[i_min], g[i_min + 1])).x
    t_peak, t_min = T(gp), T(gm)
    t_top = min(t_peak, float(tau[i_min:].max()))

    def roots(S):
        g1 = brentq(lambda x: T(x) - S, g[0] * 1e-3 if g[0] > 0 else 1e-300, gp, xtol=1e-300,
                    rtol=1e-13)
        j = i_min + int(np.argmax(tau[i_min:] >= S))
        g3 = brentq(lambda x: T(x) - S, gm, g[j], xtol=1e-300, rtol=1e-13)
        return g1, g3

    def area(S):
        g1, g3 = roots(S)
        return quad(lambda x: T(x) - S, g1, g3, points=[gp, gm], limit=200,
                    epsabs=0.0, epsrel=1e-10)[0]

    lo, hi = t_min * (1 + 1e-9), t_top * (1 - 1e-9)
    if area(lo) * area(hi) > 0:
        raise ValueError("no equal-area stress between the spinodal values")
    S = brentq(area, lo, hi, xtol=1e-300, rtol=1e-12)
    g1, g3 = roots(S)
    return dict(S=S, gamma_low=g1, gamma_high=g3, gamma_peak=gp, gamma_min=gm,
                tau_peak=t_peak, tau_min=t_min)


def band_analysis(z: np.ndarray, gamma: np.ndarray, dz: float) -> dict:
    """Bands of a shear-rate profile: the high-rate band is where gamma exceeds the midpoint of
    its range. Returns widths (scaled lengths), median rates per band, interface 10-90 % width
    and the number of interfaces."""
    g = np.asarray(gamma, dtype=float)
    lo, hi = float(np.min(g)), float(np.max(g))
    if hi - lo <= 1e-6 * max(abs(hi), 1e-300):
        return dict(banded=False, width_high=float(z.size * dz), width_low=0.0,
                    gamma_high=float(np.median(g)), gamma_low=float(np.median(g)),
                    interface_width=0.0, n_interfaces=0)
    x = (g - lo) / (hi - lo)
    high = x > 0.5
    n_int = int(np.count_nonzero(np.diff(high.astype(int))))
    # 10-90 % width: cells with 0.1 < x < 0.9, times dz (sum over interfaces / count)
    mid = np.count_nonzero((x > 0.1) & (x < 0.9))
    return dict(banded=True, width_high=float(np.count_nonzero(high) * dz),
                width_low=float(np.count_nonzero(~high) * dz),
                gamma_high=float(np.median(g[high])), gamma_low=float(np.median(g[~high])),
                interface_width=float(mid * dz / max(n_int, 1)), n_interfaces=n_int)


# ---------------------------------------------------------------------------------------------
# solver (scaled)
# ---------------------------------------------------------------------------------------------

def solve_plane_shear_scaled(params: ParameterSet, *, gap_hat: float, gamma_mean: float,
                             bond: float, p_hat: float | None = None,
                             phi_mean: float | None = None, xi_d: float = 0.0,
                             n_cells: int = 200, regularization: float | None = 1e-3,
                             perturbation: float = 1e-2, seed: int | None = None,
                             max_strain: float = 1e5, steady_tol: float = 1e-6,
                             sweep_tol: float = 1e-9, max_sweeps: int = 20,
                             dt0_strain: float = 1e-2, max_steps: int = 20000,
                             record_every: int = 1, tabulate: bool = True,
                             progress: bool = False) -> PlaneShearResult:
    r"""Plane shear in scaled units (see the module docstring for the model and numerics).

    Parameters
    ----------
    params : ParameterSet
        Closure constants.
    gap_hat : float
        Layer thickness H / d (> 4).
    gamma_mean : float
        Mean scaled shear rate U / H (the wall speed in scaled units is gamma_mean gap_hat).
    bond : float
        Bo* >= 0.
    p_hat, phi_mean : float
        Exactly one: imposed scaled normal load, or fixed mean volume fraction.
    xi_d : float, default 0
        Gradient length xi / d; 0 is the purely local model.
    n_cells : int
        Uniform cells.
    regularization : float or None, default 1e-3
        gamma_r / gamma_mean (see :mod:`._local`); None switches it off.
    tabulate : bool, default True
        With an imposed load, tabulate the local law once (:class:`._local.TabulatedLaw`,
        interpolation error < 1e-9 relative) instead of calling the closures every sweep.
    perturbation : float
        Relative amplitude of the initial perturbation of the homogeneous state: a half cosine
        mode (seed None) or zero-mean white noise (seed given).
    max_strain : float
        Give up (ConvergenceError) if not steady by this strain gamma_mean t.
    steady_tol : float
        Steady when the relative spread of S and the relative change of gamma per unit strain
        are both below it (and the instability has had time to grow, i.e. the change is not a
        slow exponential growth: see ``info['steady_reason']``).

    Returns
    -------
    PlaneShearResult
        With ``scales=None`` (scaled arrays are copied to the SI fields).
    """
    from fipy import CellVariable, DiffusionTerm, FaceVariable, Grid1D, TransientTerm
    from fipy.solvers.scipy import LinearLUSolver
    from scipy.optimize import brentq

    t_start = time.perf_counter()
    h = float(gap_hat)
    if not (h > 4.0 and math.isfinite(h)):
        raise ValueError(f"gap_hat (H/d) must be > 4, got {gap_hat!r}")
    gm = float(gamma_mean)
    if not (gm > 0.0 and math.isfinite(gm)):
        raise ValueError(f"gamma_mean must be > 0 (scaled U/H), got {gamma_mean!r}")
    if not (bond >= 0.0 and math.isfinite(bond)):
        raise ValueError(f"bond must be >= 0 (Bo*), got {bond!r}")
    if (p_hat is None) == (phi_mean is None):
        raise ValueError("give exactly one of p_hat (imposed normal load) or phi_mean "
                         "(fixed mean volume fraction)")
    if p_hat is not None and not (p_hat > 0 and math.isfinite(p_hat)):
        raise ValueError(f"p_hat must be > 0, got {p_hat!r}")
    if phi_mean is not None and not (0.0 < phi_mean < closures.PHI_MAX):
        raise ValueError(f"phi_mean must be in (0, {closures.PHI_MAX:.4f}), got {phi_mean!r}")
    if not (xi_d >= 0.0 and math.isfinite(xi_d)):
        raise ValueError(f"xi_d must be >= 0 (gradient length in diameters), got {xi_d!r}")
    n = int(n_cells)
    if n != n_cells or n < 8:
        raise ValueError(f"n_cells must be an integer >= 8, got {n_cells!r}")
    g_reg = None if regularization is None else float(regularization) * gm

    dx = h / n
    z = (np.arange(n) + 0.5) * dx
    if seed is None:
        pert = np.cos(np.pi * z / h)
    else:
        pert = np.random.default_rng(seed).standard_normal(n)
        pert -= pert.mean()
        pert /= np.max(np.abs(pert))
    g_init = gm * (1.0 + perturbation * pert)
    g_init *= gm / np.mean(g_init)

    def pressure_for(gv):
        if p_hat is not None:
            return float(p_hat)
        ge = np.abs(gv) if g_reg is None else np.hypot(gv, g_reg)

        def f(lp):
            return float(np.mean(_call(closures.volume_fraction, math.exp(lp), ge, bond,
                                       params, check=False))) - phi_mean
        # bracket in log p around the homogeneous estimate
        p0 = float(_call(closures.pressure, phi_mean, gm, bond, params, check=False))
        lo, hi = math.log(p0) - 1.0, math.log(p0) + 1.0
        for _ in range(40):
            try:
                if f(lo) < 0:
                    break
            except ValueError:
                pass
            lo -= 1.0
        for _ in range(40):
            try:
                if f(hi) > 0:
                    break
            except ValueError:
                pass
            hi += 1.0
        return math.exp(brentq(f, lo, hi, xtol=1e-14, rtol=1e-13))

    P = pressure_for(g_init)
    tau_m = float(tau_at_pressure(P, np.array([gm, gm]), bond, params, g_reg)[0])
    K = tau_m / gm                      # gradient coefficient: secant viscosity at gamma_mean
    kxi2 = K * (xi_d ** 2)

    mesh = Grid1D(nx=n, dx=dx)
    g = CellVariable(mesh=mesh, value=g_init, hasOld=True, name="gamma")
    mc = FaceVariable(mesh=mesh, value=0.0)
    mob = FaceVariable(mesh=mesh, value=1.0)
    # one expression: (A == B) - C moves C to the left-hand side in FiPy (sign flip)
    if kxi2 > 0:
        eq = TransientTerm() == DiffusionTerm(coeff=mc) - DiffusionTerm(coeff=(mob, kxi2))
    else:
        eq = TransientTerm() == DiffusionTerm(coeff=mc)
    solver = LinearLUSolver(tolerance=1e-12, criterion="RHS", iterations=5)

    cap_cache = {}

    def rate_cap(P):
        """Largest rate with a volume fraction on the monotone branch at pressure P (x 0.999)."""
        if P not in cap_cache:
            phi_lo = (params.phi_a + 1e-9) if bond > 0 else 1e-3

            def f(lg):
                return float(_call(closures.pressure, phi_lo, math.exp(lg), bond, params,
                                   check=False)) - P
            lo, hi = math.log(gm) - 30, math.log(gm) + 30
            cap_cache.clear()
            cap_cache[P] = 0.999 * math.exp(brentq(f, lo, hi, xtol=1e-12)) if f(hi) > 0 \
                else math.inf
        return cap_cache[P]

    n_capped = [0]

    def state(P, gv):
        """local_state, extended linearly beyond the model's domain (see module docstring)."""
        cap = rate_cap(P)
        over = np.abs(gv) > cap
        if not np.any(over):
            return local_state(np.full(n, P), gv, bond, params, g_reg)
        n_capped[0] += 1
        gc_ = np.where(over, np.sign(gv) * cap, gv)
        st = local_state(np.full(n, P), gc_, bond, params, g_reg)
        sec = np.abs(st.tau / gc_)
        tau = np.where(over, st.tau * np.abs(gv) / cap, st.tau)
        return type(st)(st.phi, tau, np.where(over, sec, st.dtau), st.eta)

    table = None
    if p_hat is not None and tabulate:
        g_lo = (g_reg if g_reg is not None else 1e-8 * gm)
        table = TabulatedLaw(P, bond, params, g_reg, g_lo, min(rate_cap(P), 1e3 * gm))

    n_reversed = [0]

    def reversal(st, gv):
        """Shear reversal (gamma < 0) is continued linearly with the slope of tau_r at 0.

        The odd continuation tau_r(-g) = -tau_r(g) would carry a mirrored unstable branch just
        below 0; transient undershoots of an interface into a (nearly) static band then run away
        into counter-rotating bands. The linear continuation is a regularisation choice that only
        acts where gamma < 0; the final state is checked not to use it."""
        neg = gv < 0.0
        if not np.any(neg):
            return st
        n_reversed[0] += 1
        g0 = g_reg if g_reg is not None else (table.g_lo if table is not None else 1e-8 * gm)
        s0 = (table.state(np.array([g0, g0])) if table is not None
              else state(P, np.full(n, g0)))
        k0 = float(s0.tau[0]) / g0 if g_reg is None else float(s0.tau[0]) / g0 * math.sqrt(2.0)
        return type(st)(st.phi, np.where(neg, k0 * gv, st.tau), np.where(neg, k0, st.dtau),
                        st.eta)

    def coefficients(gv):
        nonlocal P
        if table is not None:
            st = table.state(gv)
        else:
            P = pressure_for(gv)
            st = state(P, gv)
        st = reversal(st, gv)
        dg = np.diff(gv)
        dt_ = np.diff(st.tau)
        tang = 0.5 * (st.dtau[1:] + st.dtau[:-1])
        with np.errstate(divide="ignore", invalid="ignore"):
            chord = np.where(np.abs(dg) > 1e-10 * gm, dt_ / dg, tang)
        phi_f = 0.5 * (st.phi[1:] + st.phi[:-1])
        mf = np.zeros(n + 1)
        mf[1:-1] = 1.0 / phi_f
        mf[0], mf[-1] = 1.0 / st.phi[0], 1.0 / st.phi[-1]
        cf = np.zeros(n + 1)
        cf[1:-1] = chord
        return mf, cf, st

    def stress(gv, st):
        lap = np.empty(n)
        lap[1:-1] = (gv[2:] - 2 * gv[1:-1] + gv[:-2]) / dx ** 2
        lap[0] = (gv[1] - gv[0]) / dx ** 2
        lap[-1] = (gv[-2] - gv[-1]) / dx ** 2
        return st.tau - kxi2 * lap

    dt = dt0_strain / gm
    dt_max = 1e4 / gm
    t = 0.0
    steps = sweeps_total = rejected = 0
    hist = dict(strain=[], spread=[], gmin=[], gmax=[], dt=[])
    steady_reason = None
    st = None
    last_error = ""
    while True:
        if steps >= max_steps or t * gm > max_strain:
            err = ConvergenceError(
                f"plane shear: no steady state by strain {t * gm:.3g} ({steps} steps; last "
                f"stress spread {hist['spread'][-1] if hist['spread'] else float('nan'):.2e}, "
                f"tolerance {steady_tol:g})")
            err.state = dict(z_hat=z, gamma_hat=g.value.copy(), strain=t * gm)
            raise err
        g.updateOld()
        g_old = g.value.copy()
        ok = False
        for k in range(max_sweeps):
            try:
                mf, cf, st = coefficients(g.value)
            except ValueError as exc:
                last_error = f"closure domain: {exc}"
                break
            mc.setValue(mf * cf)
            mob.setValue(mf)
            prev = g.value.copy()
            eq.sweep(var=g, dt=dt, solver=solver)
            sweeps_total += 1
            if not np.all(np.isfinite(g.value)):
                break
            if np.max(np.abs(g.value - prev)) <= sweep_tol * gm:
                ok = True
                break
        else:
            last_error = (f"sweeps not converged: last update "
                          f"{np.max(np.abs(g.value - prev)) / gm:.2e} gamma_mean")
        if not ok:
            g.setValue(g_old)
            rejected += 1
            dt *= 0.5
            if dt * gm < 1e-9:
                raise ConvergenceError(
                    f"plane shear: time step collapsed (dt*gamma_mean = {dt * gm:.1e}) at "
                    f"strain {t * gm:.3g}; last failure: {last_error}")
            continue
        steps += 1
        t += dt
        mf, cf, st = coefficients(g.value)
        S = stress(g.value, st)
        spread = float((S.max() - S.min()) / abs(S.mean()))
        change = float(np.max(np.abs(g.value - g_old)) / (gm * dt * gm))   # per unit strain
        dev = float(np.max(np.abs(g.value - gm)) / gm)
        if steps % record_every == 0:
            hist["strain"].append(t * gm)
            hist["spread"].append(spread)
            hist["gmin"].append(float(g.value.min()))
            hist["gmax"].append(float(g.value.max()))
            hist["dt"].append(dt)
        if spread < steady_tol and change < steady_tol:
            # exclude a slowly growing (linearly unstable) homogeneous state: require that the
            # relative rate of change of the deviation is small too, or that it has died out
            dev_change = float(np.max(np.abs(g.value - g_old)) / max(
                np.max(np.abs(g.value - gm)), 1e-300) / (dt * gm))
            if dev < 1e-4 * max(perturbation, 1e-12):
                steady_reason = "homogeneous"        # the perturbation decayed 1e4-fold
                break
            if dev_change < 1e-3 and dev > 5.0 * perturbation:
                steady_reason = "banded"
                break
        if progress and (steps % 50 == 0 or progress == 2):
            print(f"step {steps} strain {t * gm:.4g} dt*gm {dt * gm:.3g} sweeps {k + 1} "
                  f"spread {spread:.2e} change {change:.2e} g/gm [{g.value.min() / gm:.3g}, "
                  f"{g.value.max() / gm:.3g}]", flush=True)
        dt = min(dt * (1.5 if k <= 4 else (1.2 if k <= 8 else 0.8)), dt_max)

    gv = g.value.copy()
    mf, cf, st = coefficients(gv)
    S = stress(gv, st)
    u = np.concatenate([[0.0], np.cumsum(gv * dx)])
    u_c = 0.5 * (u[:-1] + u[1:])
    bands = band_analysis(z, gv, dx)
    info = dict(params=params.name, gap_hat=h, gamma_mean=gm, u_wall_hat=gm * h, bond=bond,
                p_hat_imposed=p_hat, phi_mean=phi_mean, xi_d=xi_d, K_hat=K, n_cells=n,
                regularization=regularization, gamma_reg_hat=g_reg, perturbation=perturbation,
                seed=seed, steps=steps, rejected=rejected, sweeps=sweeps_total,
                strain=t * gm, steady_reason=steady_reason, stress_spread=spread,
                u_top_hat=float(u[-1]),
                extended_beyond_domain_final=bool(np.any(np.abs(gv) > rate_cap(P))),
                extension_evaluations=n_capped[0], reversal_evaluations=n_reversed[0],
                reversed_final=bool(np.any(gv < 0.0)), wall_time_s=time.perf_counter() - t_start,
                engine="fipy", code_version=code_version())
    return PlaneShearResult(z=z, velocity=u_c, phi=np.asarray(st.phi), pressure=np.full(n, P),
                            shear_rate=gv, stress=S, z_hat=z, u_hat=u_c, gamma_hat=gv,
                            s_hat=S, p_hat=P, scales=None, bands=bands,
                            history={k: np.asarray(v) for k, v in hist.items()}, info=info)


def solve_plane_shear(params: ParameterSet, *, gap: float, wall_speed: float, diameter: float,
                      density: float, stiffness: float, bond: float = 0.0,
                      normal_stress: float | None = None, phi_mean: float | None = None,
                      xi_d: float = 0.0, n_cells: int = 200, **kwargs) -> PlaneShearResult:
    """Plane shear in SI units: gap H [m], wall speed U [m/s], d [m], rho_s [kg/m^3], k ([Pa]
    Hertz, [N/m] Hookean), normal stress [Pa] (imposed load) or a fixed mean volume fraction;
    xi_d is the gradient length in particle diameters. Other keywords go to
    :func:`solve_plane_shear_scaled`. Returns a :class:`PlaneShearResult` in SI (scaled arrays
    kept alongside)."""
    sc = scales(params, diameter, density, stiffness)
    for name, v in (("gap", gap), ("wall_speed", wall_speed)):
        if not (float(v) > 0 and math.isfinite(float(v))):
            raise ValueError(f"{name} must be a positive finite number (SI), got {v!r}")
    if normal_stress is not None and not (float(normal_stress) > 0):
        raise ValueError(f"normal_stress must be > 0 Pa, got {normal_stress!r}")
    h = gap / sc.length
    gm = wall_speed / gap / sc.rate
    r = solve_plane_shear_scaled(params, gap_hat=h, gamma_mean=gm, bond=bond,
                                 p_hat=None if normal_stress is None else normal_stress / sc.stress,
                                 phi_mean=phi_mean, xi_d=xi_d, n_cells=n_cells, **kwargs)
    r.scales = sc
    r.z = r.z_hat * sc.length
    r.velocity = r.u_hat * sc.velocity
    r.pressure = np.full(r.z.size, r.p_hat * sc.stress)
    r.shear_rate = r.gamma_hat * sc.rate
    r.stress = r.s_hat * sc.stress
    r.info.update(gap=gap, wall_speed=wall_speed, diameter=diameter, density=density,
                  stiffness=stiffness)
    return r
