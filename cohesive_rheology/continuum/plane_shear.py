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

* ``p_hat`` / ``normal_stress`` (imposed load): p is given; phi(z) = volume_fraction(p, gamma(z))
  locally (the layer dilates or compacts freely, as under a loaded lid);
* ``phi_mean`` (fixed mean volume fraction, as in the paper's DEM boxes): p(t) is the uniform
  pressure at which the mean of volume_fraction(p, gamma(z)) equals phi_mean.

In both cases the linear stability of the homogeneous state to nonuniform modes is set by
d tau/d gamma at fixed p (for zero-mean perturbations the mass constraint leaves p unchanged),
so bands form where the flow curve at fixed pressure decreases.

Numerics
--------
FiPy integrates the z-derivative of the momentum equation for gamma = du/dz (conserved:
int gamma dz = U exactly, the wall condition; zero total flux at the walls is du/dt = 0 there):

.. math:: \partial_t \gamma = \partial_z\left[\phi^{-1} \partial_z\left(\tau_r(\gamma)
          - K\xi^2 \partial_z^2\gamma\right)\right] .

Time stepping is implicit Euler with a full **Newton** linearisation of the local law about the
current iterate gamma^k, tau_r(gamma) ~ tau_r^k + tau_r'^k (gamma - gamma^k). The face flux of
M d(tau_r' gamma)/dz (M = 1/phi at the face) is written exactly with FiPy terms,

.. math:: \partial_z(M\,\partial_z(\tau'\gamma)) = \partial_z(M\bar\tau'_f\,\partial_z\gamma)
          + \partial_z\big((M\,\partial_z\tau')_f\,\bar\gamma_f\big),

``DiffusionTerm(M tau'_f) + CentralDifferenceConvectionTerm(M d tau'/dz)`` (arithmetic face
averages; for central weights 1/2 the sum equals M (tau'_R gamma_R - tau'_L gamma_L)/dz exactly),
plus the explicit divergence of M d(tau_r^k - tau_r'^k gamma^k)/dz, and the gradient term as
``-DiffusionTerm((M, K xi^2))``. Negative tau' (the unstable branch) is taken as it is. At
convergence of the iterations the flux is exactly M (tau_R - tau_L)/dz, the conservative
discretisation of the nonlinear law. The mobility change is linearised as well (convection +
diffusion pair, see :class:`_NewtonFiPy`), so the iterations are exact Newton; they stop on the
size of the update (``newton_tol``) and converge quadratically (checked against a
finite-difference Jacobian of the discrete residual, which is computed independently of FiPy in
numpy: ``info['final_residual']``). In the fixed-mean-phi mode p is updated between iterations
(lagged inside one linear solve). ``LinearLUSolver`` with
``tolerance=1e-12`` (criterion "RHS") solves each linear system.

Why the approach to the banded steady state is slow, and what the solver does about it: once the
bands have formed, the remaining evolution is the motion of the interface and the relaxation
of the flowing band, a diffusion with coefficient tau'(gamma_high)/phi over the band width, i.e.
a time ~ phi W^2 / (pi^2 tau') ~ 10^3-10^4 strain units, much longer than the growth of the
instability (~ phi / |tau'| k^2, ~ 10-100 strain units). The time step is therefore adaptive:
a local error estimate of implicit Euler (difference from the linear predictor, relative to the
deviation from the homogeneous state, ``time_tol``) resolves the growth of the unstable modes,
and lets dt grow geometrically (up to x4 per step) while the transient dies out, to
``dt_max_strain`` (10^12 strain units: the last steps are Newton solves of the steady equations
started from the time-integrated state). The error is measured relative to the *deviation*
from the homogeneous state so that a small unstable perturbation is not damped away by an
over-large implicit step (implicit Euler with lambda dt > 2 damps a growing mode): the time
integration, not the steady solve, selects the band.

Steady state: relative stress spread and relative change per unit strain below ``steady_tol``,
and then a **linear stability check** of the final state (largest eigenvalue of the Jacobian of
the semi-discrete system on zero-mean perturbations, ``info['max_growth_rate']``): a stationary
state with a growing mode is never returned as steady (ConvergenceError). No steady state by
``max_strain`` / ``max_steps``, a collapsed time step or unconverged iterations raise
:class:`ConvergenceError` with ``.state``.

Beyond the model's domain (at fixed p a fast enough shear dilates the layer to phi_a, below which
Eq. 10 has no monotone branch) transients may briefly overshoot; there the law is continued
as a Newtonian branch tau(cap) gamma / cap from 0.999 of the edge rate (increasing, stable),
counted in ``info['extension_evaluations']``. Shear reversal (gamma < 0) is continued linearly.
Neither continuation is the model: a homogeneous state beyond the edge is refused before any
work, and a final state that uses either raises :class:`DomainError` naming the bound and what to
change (``info['extended_beyond_domain_final']`` and ``info['reversed_final']`` are therefore
False in every returned result). A steady Picard iteration on a secant viscosity would hide the
instability, so none is used.

Bands expected: ``info['bands_expected']`` says whether the flow curve at fixed pressure falls at
the mean rate (d tau/d gamma < 0, ``info['flow_curve_slope_at_mean']``), the linear instability
of the homogeneous state; ``steady_reason`` says what the run reached. ``bands`` holds the
profile's extremes and, for a banded state, the equal-area plateau rates with their lever-rule
widths (:func:`.bands.band_analysis`, :func:`.bands.lever_rule`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import closures
from ..parameters import ParameterSet
from ._common import (ConvergenceError, DomainError, Scales, check_integer, code_version, number,
                      scales)
from ._local import TabulatedLaw, _call, _p_floor, local_state, tau_at_pressure
from ._operator import _laplacian, _mobility, _rate, explicit_stable_dt, linear_growth_rate
from .bands import band_analysis, equal_area_bands, flow_curve, lever_rule

__all__ = ["PlaneShearResult", "solve_plane_shear", "solve_plane_shear_scaled",
           "flow_curve", "equal_area_bands", "band_analysis", "linear_growth_rate",
           "explicit_stable_dt"]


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
# solver (scaled)
# ---------------------------------------------------------------------------------------------

class _Law:
    """The local law at the current pressure, with the domain-edge and reversal continuations.

    Imposed load: tabulated once (:class:`._local.TabulatedLaw`). Fixed mean phi: closures
    called directly, p from the mass constraint for each profile."""

    def __init__(self, params, bond, gm, g_reg, n, p_hat, phi_mean, tabulate):
        self.params, self.bond, self.gm, self.g_reg, self.n = params, bond, gm, g_reg, n
        self.p_hat, self.phi_mean = p_hat, phi_mean
        self.n_capped = 0
        self.n_reversed = 0
        self._cap = {}
        self.table = None
        self.P = p_hat
        if p_hat is not None:
            self.check_rate(p_hat, gm)
        if p_hat is not None and tabulate:
            g_lo = g_reg if g_reg is not None else 1e-8 * gm
            self.table = TabulatedLaw(p_hat, bond, params, g_reg, g_lo,
                                      min(self.rate_cap(p_hat), 1e3 * gm))

    def pressure_for(self, gv):
        from scipy.optimize import brentq

        if self.p_hat is not None:
            return float(self.p_hat)
        params, bond, phi_mean, gm = self.params, self.bond, self.phi_mean, self.gm
        ge = np.abs(gv) if self.g_reg is None else np.hypot(gv, self.g_reg)

        def f(lp):
            return float(np.mean(_call(closures.volume_fraction, math.exp(lp), ge, bond,
                                       params, check=False))) - phi_mean
        p0 = self.P if self.P is not None else float(
            _call(closures.pressure, phi_mean, gm, bond, params, check=False))
        lo, hi = math.log(p0) - 0.05, math.log(p0) + 0.05
        for _ in range(60):
            try:
                if f(lo) < 0:
                    break
            except ValueError:
                pass
            lo -= 0.5
        for _ in range(60):
            try:
                if f(hi) > 0:
                    break
            except ValueError:
                pass
            hi += 0.5
        return math.exp(brentq(f, lo, hi, xtol=1e-15, rtol=1e-14))

    def check_rate(self, P, gm):
        """DomainError if the homogeneous state at rate gm and pressure P is beyond the edge of
        the closure's domain (no volume fraction on the monotone branch of Eq. 10)."""
        cap = self.rate_cap(P)
        if gm >= cap:
            edge = "phi_a" if self.bond > 0 else "1e-3"
            raise DomainError(
                f"plane shear: the mean rate U/H = {gm:.4g} (scaled) is beyond {cap:.4g}, the "
                f"largest rate at which the closure has a volume fraction at p_hat = {P:.4g} "
                f"(the layer would dilate below phi = {edge}, Eq. 10): lower the wall speed or "
                f"raise the normal load")

    def rate_cap(self, P):
        """Largest rate with a volume fraction on the monotone branch at pressure P (x 0.999)."""
        from scipy.optimize import brentq

        if P not in self._cap:
            params, bond = self.params, self.bond

            def f(lg):
                return float(_p_floor(math.exp(lg), bond, params)) - P
            lo, hi = math.log(self.gm) - 30, math.log(self.gm) + 30
            self._cap.clear()
            self._cap[P] = 0.999 * math.exp(brentq(f, lo, hi, xtol=1e-12)) if f(hi) > 0 \
                else math.inf
        return self._cap[P]

    def _direct(self, P, gv):
        cap = self.rate_cap(P)
        over = np.abs(gv) > cap
        n = gv.size
        if not np.any(over):
            return local_state(np.full(n, P), gv, self.bond, self.params, self.g_reg)
        self.n_capped += 1
        gc_ = np.where(over, np.sign(gv) * cap, gv)
        st = local_state(np.full(n, P), gc_, self.bond, self.params, self.g_reg)
        sec = np.abs(st.tau / gc_)
        tau = np.where(over, st.tau * np.abs(gv) / cap, st.tau)
        return type(st)(st.phi, tau, np.where(over, sec, st.dtau), st.eta,
                        np.where(over, 0.0, st.dphi))

    def __call__(self, gv, update_pressure=True):
        gv = np.asarray(gv, dtype=float)
        if self.table is not None:
            st = self.table.state(gv)
        else:
            if update_pressure or self.P is None:
                self.P = self.pressure_for(gv)
            st = self._direct(self.P, gv)
        neg = gv < 0.0
        if np.any(neg):
            # Shear reversal continued linearly with the slope of tau_r at 0 (the odd mirror
            # carries an unstable branch just below 0: runaway counter-rotating bands).
            self.n_reversed += 1
            g0 = self.g_reg if self.g_reg is not None else 1e-8 * self.gm
            two = np.array([g0, g0])
            s0 = self.table.state(two) if self.table is not None else self._direct(self.P, two)
            k0 = float(s0.tau[0]) / g0 * (1.0 if self.g_reg is None else math.sqrt(2.0))
            st = type(st)(st.phi, np.where(neg, k0 * gv, st.tau), np.where(neg, k0, st.dtau),
                          st.eta, np.where(neg, 0.0, st.dphi))
        return st


def _stress(gv: np.ndarray, st, dx: float, kxi2: float) -> np.ndarray:
    """S = tau_r - K xi^2 d^2 gamma/dz^2 at the cells."""
    return st.tau - kxi2 * _laplacian(gv, dx) if kxi2 > 0 else st.tau


def _discrete_residual(gv, g_old, dt, st, dx, kxi2):
    """Residual of one implicit Euler step of the finite-volume scheme (numpy, not FiPy)."""
    return (gv - g_old) - dt * _rate(_stress(gv, st, dx, kxi2), _mobility(st.phi), dx)


class _NewtonFiPy:
    """The FiPy equation of one Newton iteration of the implicit Euler step.

    ``TransientTerm() == DiffusionTerm(D) + CentralDifferenceConvectionTerm(c) + e.divergence
    - DiffusionTerm((M, K xi^2))`` with the coefficients of :meth:`update` (see the module
    docstring); ``LinearLUSolver(tolerance=1e-12, criterion="RHS")``. One expression: in FiPy
    ``(A == B) - C`` moves C to the left-hand side (sign flip)."""

    def __init__(self, n: int, dx: float, kxi2: float, g_init: np.ndarray):
        from fipy import (CellVariable, CentralDifferenceConvectionTerm, DiffusionTerm,
                          FaceVariable, Grid1D, TransientTerm)
        from fipy.solvers.scipy import LinearLUSolver

        self.n, self.dx, self.kxi2 = n, dx, kxi2
        mesh = Grid1D(nx=n, dx=dx)
        self.g = CellVariable(mesh=mesh, value=g_init, hasOld=True, name="gamma")
        self.dif = FaceVariable(mesh=mesh, value=0.0)
        self.conv = FaceVariable(mesh=mesh, value=0.0, rank=1)
        self.corr = FaceVariable(mesh=mesh, value=0.0, rank=1)
        self.mob = FaceVariable(mesh=mesh, value=1.0)
        rhs = DiffusionTerm(coeff=self.dif) + CentralDifferenceConvectionTerm(coeff=self.conv) \
            + self.corr.divergence
        if kxi2 > 0:
            rhs = rhs - DiffusionTerm(coeff=(self.mob, kxi2))
        self.eq = TransientTerm() == rhs
        self.solver = LinearLUSolver(tolerance=1e-12, criterion="RHS", iterations=5)

    def update(self, gk: np.ndarray, st, dt: float) -> np.ndarray:
        """Newton update about gk (the old value is ``g.old``): returns delta gamma.

        flux ~ M dS^k/dz + M d(tau' (gamma - gamma^k))/dz + dM dS^k/dz, with
        dM_f = -M_f^2 avg_f(phi' (gamma - gamma^k)); avg_f(phi' gamma) is written as
        phi'_f avg_f(gamma) + (phi'_R - phi'_L) dz/4 d gamma/dz (convection + diffusion)."""
        n, dx = self.n, self.dx
        mf = _mobility(st.phi)
        tp = st.dtau
        pp = st.dphi
        a = -mf ** 2 * np.diff(_stress(gk, st, dx, self.kxi2)) / dx
        d = np.zeros(n + 1)
        d[1:-1] = mf * 0.5 * (tp[1:] + tp[:-1]) + a * np.diff(pp) * dx / 4.0
        c = np.zeros(n + 1)
        c[1:-1] = mf * np.diff(tp) / dx + a * 0.5 * (pp[1:] + pp[:-1])
        w = st.tau - tp * gk
        pg = pp * gk
        e = np.zeros(n + 1)
        e[1:-1] = mf * np.diff(w) / dx - a * 0.5 * (pg[1:] + pg[:-1])
        mo = np.empty(n + 1)
        mo[1:-1] = mf
        mo[0], mo[-1] = 1.0 / st.phi[0], 1.0 / st.phi[-1]
        self.dif.setValue(d)
        self.conv.setValue(c[None, :])
        self.corr.setValue(e[None, :])
        self.mob.setValue(mo)
        self.g.setValue(gk)
        self.eq.sweep(var=self.g, dt=dt, solver=self.solver)
        return self.g.value - gk


def _bands_expected(params, P, gm, bond, g_reg) -> tuple[bool, float]:
    """Whether the homogeneous state at (P, gm) bands: the flow curve at fixed pressure falls
    there, d tau/d gamma < 0 (:func:`cohesive_rheology.closures.well_posedness`, ``slope``)."""
    ge = gm if g_reg is None else math.hypot(gm, g_reg)
    two = np.array([ge, ge])
    phi = _call(closures.volume_fraction, P, two, bond, params, check=False)
    slope = float(np.asarray(closures.well_posedness(phi, two, bond, params, check=False)
                             .slope)[0])
    return bool(slope < 0.0), slope


def _check_final_domain(gv, law, P, reason) -> None:
    """DomainError if the state reached uses the continuations beyond the closure's domain."""
    cap = law.rate_cap(P)
    over = np.abs(gv) > cap
    if np.any(over):
        raise DomainError(
            f"plane shear: the {reason} state reached has {int(over.sum())} cells at rates "
            f"beyond {cap:.4g} (scaled), the edge of the closure's domain at p_hat = {P:.4g} "
            f"(no volume fraction on the monotone branch of Eq. 10 there; the solver's "
            f"Newtonian continuation is not the model): lower the wall speed or raise the "
            f"normal load")
    if np.any(gv < 0.0):
        raise DomainError(
            f"plane shear: the {reason} state reached has {int((gv < 0).sum())} cells shearing "
            f"backwards (gamma < 0), where the solver continues the law linearly (not the "
            f"model): lower the gradient length xi_d or refine the mesh")


def _plateau_bands(params, P, bond, g_reg, gm, h, g_max) -> dict:
    """Equal-area plateau rates and their lever-rule widths, labelled (empty if none)."""
    try:
        ea = equal_area_bands(params, P, bond, g_reg, g_max)
        lr = lever_rule(h, gm, ea["gamma_low"], ea["gamma_high"])
    except ValueError:
        return {}
    return dict(gamma_low_equal_area=ea["gamma_low"], gamma_high_equal_area=ea["gamma_high"],
                stress_equal_area=ea["S"], **lr)


def solve_plane_shear_scaled(params: ParameterSet, *, gap_hat: float, gamma_mean: float,
                             bond: float, p_hat: float | None = None,
                             phi_mean: float | None = None, xi_d: float = 0.0,
                             n_cells: int = 200, regularization: float | None = 1e-3,
                             perturbation: float = 1e-2, seed: int | None = None,
                             max_strain: float = 1e14, steady_tol: float = 1e-8,
                             newton_tol: float = 1e-10, max_newton: int = 12,
                             time_tol: float = 1e-2, dt0_strain: float = 1e-2,
                             dt_max_strain: float = 1e12, fixed_dt_strain: float | None = None,
                             max_steps: int = 3000, tabulate: bool = True,
                             check_stability: bool | None = None,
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
        Uniform cells (>= 8).
    regularization : float or None, default 1e-3
        gamma_r / gamma_mean (see :mod:`._local`); None switches it off.
    perturbation : float
        Relative amplitude of the initial perturbation of the homogeneous state: a half cosine
        mode (``seed`` None) or zero-mean white noise (``seed`` given).
    max_strain, max_steps : float, int
        Give up (ConvergenceError) if not steady by this strain gamma_mean t / these steps.
    steady_tol : float
        Steady when the relative stress spread ``(max S - min S)/|mean S|`` and the change of gamma
        per unit strain relative to gamma_mean are both below it.
    newton_tol : float
        Newton iterations stop when the update is below ``newton_tol`` gamma_mean (max norm; at
        most ``max_newton`` iterations, else the step is retried with dt / 4). The discrete
        residual of the last step (numpy, independent of FiPy) is ``info['final_residual']``.
    time_tol : float
        Local error per step of implicit Euler relative to the current deviation from the
        homogeneous state (floored at 1e-4 ``perturbation`` gamma_mean).
    dt0_strain, dt_max_strain : float
        First and largest time step, in strain units gamma_mean dt.
    fixed_dt_strain : float or None
        If given, no error control: every step has this size (for the speed/accuracy study;
        too large a fixed step can damp the instability, which the stability check reports).
    tabulate : bool, default True
        With an imposed load, tabulate the local law once (:class:`._local.TabulatedLaw`,
        interpolation error < 1e-8 relative) instead of calling the closures every iteration.
    check_stability : bool or None
        Linear stability check of the final state (dense eigenvalues); default: when
        n_cells <= 2000.

    Returns
    -------
    PlaneShearResult
        With ``scales=None`` (scaled arrays are copied to the SI fields).

    Raises
    ------
    ValueError
        Bad input (before any work).
    ConvergenceError
        No steady state reached, or the stationary state reached is linearly unstable; the
        exception carries ``.state`` (z_hat, gamma_hat, strain).
    """
    t_start = time.perf_counter()
    h = number("gap_hat", gap_hat, lo=4.0, hi=1e6, unit="(H/d)")
    gm = number("gamma_mean", gamma_mean, lo=0.0, hi=closures.GAMMA_HAT_MAX,
                unit="(scaled U/H)")
    bond = number("bond", bond, lo=0.0, hi=closures.BOND_MAX, lo_open=False, unit="(Bo*)")
    if (p_hat is None) == (phi_mean is None):
        raise ValueError("give exactly one of p_hat (imposed normal load) or phi_mean "
                         "(fixed mean volume fraction)")
    p_hat = number("p_hat", p_hat, lo=0.0, allow_none=True, unit="(scaled pressure)")
    phi_mean = number("phi_mean", phi_mean, lo=0.0, hi=closures.PHI_MAX, hi_open=True,
                      allow_none=True)
    xi_d = number("xi_d", xi_d, lo=0.0, hi=h / 4.0, lo_open=False,
                  unit="diameters (gradient length, at most a quarter of the gap)")
    n = check_integer("n_cells", n_cells, 8, 20000)
    regularization = number("regularization", regularization, lo=0.0, hi=0.1, allow_none=True,
                            unit="(gamma_r / gamma_mean)")
    for name, v in (("perturbation", perturbation), ("steady_tol", steady_tol),
                    ("newton_tol", newton_tol), ("time_tol", time_tol),
                    ("dt0_strain", dt0_strain), ("dt_max_strain", dt_max_strain),
                    ("max_strain", max_strain)):
        number(name, v, lo=0.0)
    fixed_dt_strain = number("fixed_dt_strain", fixed_dt_strain, lo=0.0, allow_none=True)
    max_steps = check_integer("max_steps", max_steps, 1)
    max_newton = check_integer("max_newton", max_newton, 1)
    g_reg = None if regularization is None else float(regularization) * gm
    if check_stability is None:
        check_stability = n <= 2000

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

    law = _Law(params, bond, gm, g_reg, n, p_hat, phi_mean, tabulate)
    st0 = law(g_init)
    if p_hat is None:
        law.check_rate(law.P, gm)
    bands_expected, slope_mean = _bands_expected(params, law.P, gm, bond, g_reg)
    tau_m = float(tau_at_pressure(law.P, np.array([gm, gm]), bond, params, g_reg)[0])
    K = tau_m / gm                      # gradient coefficient: secant viscosity at gamma_mean
    kxi2 = K * (xi_d ** 2)

    sysn = _NewtonFiPy(n, dx, kxi2, g_init)
    g = sysn.g

    def stress(gv, st):
        return _stress(gv, st, dx, kxi2)

    dt = (fixed_dt_strain if fixed_dt_strain is not None else dt0_strain) / gm
    dt_max = dt_max_strain / gm
    t = 0.0
    steps = iters_total = rejected = n_damped = 0
    newton_hist = []
    hist = dict(strain=[], spread=[], gmin=[], gmax=[], dt=[], newton=[])
    steady_reason = None
    last_error = ""
    g_prev = None
    dt_prev = None
    floor = 1e-4 * perturbation * gm
    spread = float("nan")
    st = st0

    def fail(msg):
        err = ConvergenceError(msg)
        err.state = dict(z_hat=z, gamma_hat=g.value.copy(), strain=t * gm, steps=steps)
        return err

    while True:
        if steps >= max_steps or t * gm > max_strain:
            raise fail(f"plane shear: no steady state by strain {t * gm:.3g} ({steps} steps; "
                       f"last stress spread {spread:.2e}, tolerance {steady_tol:g})")
        g.updateOld()
        g_old = g.value.copy()
        ok = False
        res_hist = []
        try:
            st = law(g_old)
        except ValueError as exc:
            raise fail(f"plane shear: closure domain left at strain {t * gm:.3g}: {exc}")
        for k in range(max_newton):
            gk = g.value.copy()
            delta = sysn.update(gk, st, dt)
            iters_total += 1
            if not np.all(np.isfinite(delta)):
                last_error = "non-finite Newton update"
                break
            dn = float(np.max(np.abs(delta)) / gm)
            res_hist.append(dn)
            if k >= 3 and dn > 10.0 * min(res_hist):
                last_error = f"Newton diverging: updates {res_hist}"
                break
            # full Newton steps (the residual is a poor merit function here: the static band is
            # stiff, tau' ~ tau(gamma_r)/gamma_r, so a line search on it stalls); halve only
            # a step that leaves the closure's domain
            lam = 1.0
            while True:
                try:
                    st = law(gk + lam * delta)
                    break
                except ValueError as exc:
                    lam *= 0.5
                    n_damped += 1
                    if lam < 1.0 / 16:
                        last_error = f"closure domain: {exc}"
                        st = None
                        break
            if st is None:
                break
            g.setValue(gk + lam * delta)
            # converged: below newton_tol, or stagnating at the round-off floor of the linear
            # solves (~1e-9 gamma_mean for dt -> 1e6 strain units: cond ~ dt tau'/dz^2)
            if lam == 1.0 and (dn <= newton_tol or (k >= 2 and dn <= 1e-8
                                                     and dn > 0.1 * res_hist[-2])):
                ok = True
                break
        else:
            last_error = f"Newton not converged in {max_newton} iterations: updates {res_hist}"
        if not ok:
            g.setValue(g_old)
            rejected += 1
            if progress:
                print(f"  rejected dt*gm {dt * gm:.3g}: {last_error}", flush=True)
            if fixed_dt_strain is not None:
                raise fail(f"plane shear: implicit step dt*gamma_mean = {dt * gm:.3g} failed "
                           f"at strain {t * gm:.3g}: {last_error}")
            dt *= 0.25
            if dt * gm < 1e-9:
                raise fail(f"plane shear: time step collapsed (dt*gamma_mean = {dt * gm:.1e}) at "
                           f"strain {t * gm:.3g}; last failure: {last_error}")
            continue
        gv = g.value.copy()
        # local error estimate (implicit Euler vs linear predictor), relative to the deviation
        if fixed_dt_strain is None and g_prev is not None:
            pred = g_old + (dt / dt_prev) * (g_old - g_prev)
            scale = max(float(np.max(np.abs(gv - gm))), floor)
            est = float(np.max(np.abs(gv - pred))) * dt / (dt + dt_prev) / scale
            if est > 4.0 * time_tol:
                g.setValue(g_old)
                rejected += 1
                dt *= max(0.2, 0.9 * math.sqrt(time_tol / est))
                continue
            fac = min(4.0, max(0.3, 0.9 * math.sqrt(time_tol / max(est, 1e-300))))
        else:
            fac = 1.0 if fixed_dt_strain is not None else 2.0
        steps += 1
        t += dt
        newton_hist.append(len(res_hist))
        S = stress(gv, st)
        spread = float((S.max() - S.min()) / abs(S.mean()))
        change = float(np.max(np.abs(gv - g_old)) / (gm * dt * gm))   # per unit strain
        dev = float(np.max(np.abs(gv - gm)) / gm)
        hist["strain"].append(t * gm)
        hist["spread"].append(spread)
        hist["gmin"].append(float(gv.min()))
        hist["gmax"].append(float(gv.max()))
        hist["dt"].append(dt * gm)
        hist["newton"].append(len(res_hist))
        if progress:
            print(f"step {steps} strain {t * gm:.4g} dt*gm {dt * gm:.3g} newton "
                  f"{len(res_hist)} spread {spread:.2e} change {change:.2e} g/gm "
                  f"[{gv.min() / gm:.3g}, {gv.max() / gm:.3g}] updates "
                  f"{' '.join(f'{x:.1e}' for x in res_hist)}", flush=True)
        if spread < steady_tol and change < steady_tol:
            steady_reason = "homogeneous" if dev * gm < floor else "banded"
            break
        g_prev, dt_prev = g_old, dt
        dt = min(dt * fac, dt_max)

    gv = g.value.copy()
    st = law(gv)
    S = stress(gv, st)
    final_residual = float(np.max(np.abs(_discrete_residual(gv, g_old, dt, st, dx, kxi2))) / gm)
    growth = None
    if check_stability:
        growth = linear_growth_rate(st.dtau, st.phi, dx, kxi2) / gm
        if growth > 1e-6:
            raise fail(f"plane shear: the stationary state reached at strain {t * gm:.3g} is "
                       f"linearly unstable (growth rate {growth:.3g} gamma_mean): not a steady "
                       f"state (time step too large for the instability?)")
    P = law.P
    _check_final_domain(gv, law, P, steady_reason)
    u = np.concatenate([[0.0], np.cumsum(gv * dx)])
    u_c = 0.5 * (u[:-1] + u[1:])
    bands = band_analysis(z, gv, dx)
    if bands["banded"]:
        bands.update(_plateau_bands(params, P, bond, g_reg, gm, h, law.rate_cap(P)))
    info = dict(params=params.name, gap_hat=h, gamma_mean=gm, u_wall_hat=gm * h, bond=bond,
                p_hat_imposed=p_hat, phi_mean=phi_mean, xi_d=xi_d, K_hat=K, n_cells=n,
                regularization=regularization, gamma_reg_hat=g_reg, perturbation=perturbation,
                seed=seed, steps=steps, rejected=rejected, newton_iterations=iters_total,
                damped_iterations=n_damped,
                newton_per_step_max=int(max(newton_hist) if newton_hist else 0),
                strain=t * gm, steady_reason=steady_reason, stress_spread=spread,
                bands_expected=bands_expected, flow_curve_slope_at_mean=slope_mean,
                max_growth_rate=growth, final_residual=final_residual,
                u_top_hat=float(u[-1]),
                phi_mean_final=float(np.mean(st.phi)),
                extended_beyond_domain_final=bool(np.any(np.abs(gv) > law.rate_cap(P))),
                extension_evaluations=law.n_capped, reversal_evaluations=law.n_reversed,
                reversed_final=bool(np.any(gv < 0.0)), time_tol=time_tol,
                fixed_dt_strain=fixed_dt_strain, newton_tol=newton_tol,
                steady_tol=steady_tol, linear_solver="LinearLUSolver(tolerance=1e-12, RHS)",
                wall_time_s=time.perf_counter() - t_start, engine="fipy",
                code_version=code_version())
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
    kept alongside).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> r = solve_plane_shear(ps, gap=0.04, wall_speed=0.0253, diameter=1e-3, density=2500,
    ...                       stiffness=1e7, normal_stress=1000.0, n_cells=16)
    >>> r.info["steady_reason"], r.info["bands_expected"], r.z.size
    ('homogeneous', False, 16)
    """
    sc = scales(params, diameter, density, stiffness)
    gap = number("gap", gap, lo=0.0, unit="m")
    wall_speed = number("wall_speed", wall_speed, lo=0.0, unit="m/s")
    normal_stress = number("normal_stress", normal_stress, lo=0.0, allow_none=True, unit="Pa")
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
