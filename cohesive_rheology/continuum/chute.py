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

Numerics
--------
Cell-centred finite volumes (FiPy ``Grid1D``): u at the cell centres, the rate gamma and the
stress tau at the faces, u fixed at the base face, zero stress at the free surface. Implicit
Euler in pseudo-time with a growing step (pseudo-transient continuation: the last steps have
dt ~ 1e12 / gamma_char, i.e. Newton on the steady equation). In each step the stress is
linearised with the analytic tangent at fixed pressure, tau(g) ~ tau(g^k) + tau'(g^k) (g - g^k):
a ``DiffusionTerm`` with coefficient tau' and an explicit flux divergence; p and phi are updated
between sweeps. Sweeps stop on a relative update below ``sweep_tol``; a step whose sweeps do not
converge is retried with dt / 4.

Steady state. Summed from the free surface, the discrete balance of the cells is the face
balance tau_f = tan(theta) p_f. Its residual is measured as the rate correction it calls for,
max_f |tau_f - tan(theta) p_f| / (k_f gamma_char) with k_f = max(tau', tau / gamma_e) at the
face: a bound on the velocity error relative to gamma_char H, whose round-off floor does not
grow with the number of cells (the stress residual does: in a plug tau' ~ tau / gamma_r). The
march stops at a rate residual below ``MARCH_TOL`` (sweeps that stagnate at the round-off floor
of the linear solves count as converged); the branch step below then solves the face balance
to round-off, and the result must meet ``steady_tol``.

Branch. Where the local law has several roots (stress ratio falling, then rising with the rate
at fixed p) the solver holds the branch reached from rest at every face (:mod:`._branch`): after
the march the face rates are set to the smallest root at the face pressure and phi, p are
iterated to consistency (a fixed point of the face balance, which decouples the faces once phi
is known). ``info['branch']`` says so and ``info['branch_faces_moved']`` counts the faces the
march had left on another root. Where the creeping root ends (a fold) the rate and phi jump
inside one cell: that cell's weight is split at the fold height (:func:`fold_height`) instead
of averaging its faces, which would be first order in the cell size.

Reported fields: point values at the cell centres ``z`` (see :class:`ChuteResult`). A problem
without a steady state raises :class:`NoSteadyStateError`; a failed march
:class:`ConvergenceError`. The semi-analytic reference is
:func:`cohesive_rheology.continuum.chute_reference.chute_quadrature`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from .. import closures
from ..parameters import ParameterSet
from ._branch import RestBranch
from ._common import (ConvergenceError, NoSteadyStateError, Scales, check_integer, code_version,
                      number, scales)
from ._local import _call, _p_floor, local_state, tau_at_pressure

__all__ = ["ChuteResult", "solve_chute", "chute_setup", "velocity_from_rates", "fold_height"]

#: Rate residual at which the pseudo-time march hands over to the face-balance fixed point.
MARCH_TOL = 1e-6


# ---------------------------------------------------------------------------------------------
# result
# ---------------------------------------------------------------------------------------------

@dataclass
class ChuteResult:
    """Steady chute profile: point values at the heights ``z`` (from the base).

    Attributes
    ----------
    z : ndarray
        Heights [m]: the cell centres (FiPy solver) or the output points (quadrature).
    velocity : ndarray
        u(z) [m/s]: the integral from the base of the point shear rates.
    phi : ndarray
        Volume fraction at z: ``volume_fraction(p(z), gamma_e(z))`` (Eq. 10 inverted).
    pressure : ndarray
        Lithostatic pressure at z [Pa]: g cos(theta) times the integral of rho_s phi above z.
    shear_rate : ndarray
        du/dz at z [1/s]: the root of tau_r(p(z), gamma) = tan(theta) p(z) on the branch
        reached from rest (:mod:`._branch`).
    z_hat, u_hat, p_hat, gamma_hat : ndarray
        The same in scaled units.
    surface_velocity : float
        Velocity at the free surface z = H [m/s].
    scales : Scales
        SI units of the scaled variables.
    info : dict
        Inputs, numerics (cells, steps, sweeps, residual, wall time), the branch held, code
        version.
    branch : RestBranch or None
        The local balance on the branch reached from rest (used by :meth:`plug_depth`).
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
    branch: RestBranch | None = field(default=None, repr=False, compare=False)

    @property
    def depth(self) -> float:
        """Layer depth H [m]."""
        return self.info["depth"]

    def plug_depth(self, threshold: float = 1e-2) -> float:
        """Depth [m] of the near-surface plug: from the free surface down to where the shear
        rate first reaches ``threshold`` times its largest value (0 when the top point shears).

        The crossing is located in pressure, on the local law (:meth:`RestBranch.crossing`),
        between the two points of ``z`` that bracket it, and placed in z by linear interpolation
        of p, or, where the rate jumps at a fold (p has a kink there), by :func:`fold_height`.
        """
        g = np.abs(self.gamma_hat)
        level = threshold * g.max()
        sheared = np.nonzero(g >= level)[0]
        if sheared.size == 0:
            return self.depth
        top = sheared[-1]
        if top == g.size - 1:
            return 0.0
        za, zb = self.z_hat[top], self.z_hat[top + 1]
        pa, pb = self.p_hat[top], self.p_hat[top + 1]
        if self.branch is not None:
            ps, jump, _ = self.branch.crossing(pb, pa, level, rtol=1e-8)
            if jump:
                g_cos = self.info["g_hat"] * math.cos(math.radians(self.info["theta_deg"]))
                zs = min(max(fold_height(za, pa, self.phi[top], ps, g_cos), za), zb)
            else:
                zs = za + (pa - ps) / (pa - pb) * (zb - za)
        else:
            zs = za + (g[top] - level) / (g[top] - g[top + 1]) * (zb - za)
        z_edge = zs * self.scales.length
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
# inputs, scales and the steady-state existence test
# ---------------------------------------------------------------------------------------------

def chute_setup(params: ParameterSet, theta_deg, depth, diameter, density, stiffness, bond,
                gravity, regularization) -> SimpleNamespace:
    """Check the inputs of a chute problem and derive its scaled numbers.

    Returns a namespace with th (deg), H [m], sc (:class:`Scales`), h = H/d, g_hat, c, s,
    tan_t, g_char = sqrt(g_hat h), g_reg, g_lo, g_hi (scan range of the rate), p_max (the
    largest base pressure, phi = PHI_MAX throughout) and branch (:class:`RestBranch`).

    Raises
    ------
    TypeError, ValueError
        A bad input, naming it and its valid range; ``depth`` / ``stiffness`` when the base
        pressure lies beyond the largest pressure the closure reaches (phi < PHI_MAX).
    """
    th = number("theta_deg", theta_deg, lo=0.0, hi=90.0, hi_open=True, unit="degrees")
    H = number("depth", depth, lo=0.0, unit="m")
    d = number("diameter", diameter, lo=0.0, unit="m")
    if not H / d >= 2.0:
        raise ValueError(f"depth / diameter must be >= 2 (a continuum needs several grains), "
                         f"got {H / d:g}")
    grav = number("gravity", gravity, lo=0.0, unit="m/s^2")
    b = number("bond", bond, lo=0.0, hi=closures.BOND_MAX, lo_open=False, unit="(Bo*)")
    reg = number("regularization", regularization, lo=0.0, hi=1e-2, allow_none=True,
                 unit="(fraction of gamma_char = sqrt(g_hat H/d))")
    sc = scales(params, d, density, stiffness)
    h = H / sc.length
    g_hat = grav * sc.density * sc.length / sc.stress
    c, s = math.cos(math.radians(th)), math.sin(math.radians(th))
    g_char = math.sqrt(g_hat * h)
    g_reg = None if reg is None else reg * g_char
    g_hi = 10.0 * g_char
    p_max = g_hat * c * closures.PHI_MAX * h
    reach = float(_call(closures.pressure, closures.PHI_MAX - 1e-9, min(g_hi, 1.0), b, params,
                        check=False))
    if not p_max < reach:
        raise ValueError(
            f"depth / stiffness: the base pressure p_hat = rho_s g cos(theta) H phi / S = "
            f"{p_max:.3g} (S = {sc.stress:.3g} Pa, H = {h:.4g} d) lies beyond {reach:.3g}, the "
            f"largest pressure the closure reaches below phi = {closures.PHI_MAX:.4f}: use a "
            f"shallower layer (depth) or a stiffer material (stiffness)")
    if g_hi > closures.GAMMA_HAT_MAX:
        raise ValueError(f"depth / stiffness: the rate scale sqrt(g_hat H/d) = {g_char:.3g} "
                         f"exceeds the closures' range (gamma_hat <= {closures.GAMMA_HAT_MAX:g}/10)"
                         f": use a shallower layer or a stiffer material")
    g_lo = (g_reg * 1e-3) if g_reg else 1e-12 * g_char
    return SimpleNamespace(th=th, H=H, sc=sc, h=h, g_hat=g_hat, c=c, s=s, tan_t=s / c,
                           g_char=g_char, g_reg=g_reg, g_lo=g_lo, g_hi=g_hi, p_max=p_max,
                           bond=b, regularization=reg,
                           branch=RestBranch(s / c, b, params, g_reg, g_lo, g_hi))


def existence(params, tan_t, bond, p_max, g_reg, g_hi, theta_deg, g_hat_cos):
    """Raise NoSteadyStateError if tan(theta) is out of the admissible range somewhere."""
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
    probe = np.geomspace(p_max * 1e-6, p_max, 13)
    roots = RestBranch(tan_t, bond, params, g_reg, max(g0, 1e-14) * 1e-2, g_hi).rate(probe)
    for p, root in zip(probe, roots):
        if not np.isfinite(root):
            raise NoSteadyStateError(
                "accelerating", theta_deg,
                f"no steady state at theta = {theta_deg:g} deg: tan(theta) = {tan_t:.4g} exceeds "
                f"the largest stress ratio the closure reaches at p_hat = {p:.3g} (depth ~ "
                f"{p / g_hat_cos:.3g} d) within its domain; the layer accelerates",
                depth_scaled=p / g_hat_cos)


def fold_height(za: float, pa: float, phia: float, p_fold: float, g_cos: float) -> float:
    """Height where the pressure reaches ``p_fold``, extrapolated from the point (za, pa) with
    the local slope dp/dz = -g cos(theta) phi(za) (p has a kink where phi jumps at a fold, so
    interpolating across it would be first order in the point spacing)."""
    return za + (pa - p_fold) / (g_cos * phia)


def velocity_from_rates(z: np.ndarray, p: np.ndarray, g: np.ndarray, phi: np.ndarray,
                        g_cos: float, branch: RestBranch) -> tuple[np.ndarray, list]:
    """u at the points z (from u(z[0]) = 0): trapezoid rule of the point rates g, except across a
    rate jump (a fold of the local law, :meth:`RestBranch.crossing`): the jump is placed with
    :func:`fold_height` from the deeper point, and each side is integrated with the trapezoid
    rule up to the rate on its own branch at the fold.

    Returns (u, jumps) with jumps a list of the heights of the rate jumps found."""
    du = 0.5 * (g[1:] + g[:-1]) * np.diff(z)
    jumps = []
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.maximum(g[1:], g[:-1]) / np.minimum(g[1:], g[:-1])
    for k in np.nonzero(ratio > 30.0)[0]:
        lo_i, hi_i = (k + 1, k) if g[k] > g[k + 1] else (k, k + 1)   # lo_i: the slower point
        level = math.sqrt(g[k] * g[k + 1])
        _, jump, (pa, pb) = branch.crossing(p[lo_i], p[hi_i], level, rtol=1e-4)
        if not jump:            # a steep but continuous rise: the trapezoid rule holds
            continue
        ps, jump, (pa, pb) = branch.crossing(pa, pb, level, rtol=1e-9)
        if not jump:
            continue
        g_slow, g_fast = branch.rate(np.array([pa, pb]))
        zs = min(max(fold_height(z[k], p[k], phi[k], ps, g_cos), z[k]), z[k + 1])
        g_at = {lo_i: g_slow, hi_i: g_fast}
        du[k] = 0.5 * (g[k] + g_at[k]) * (zs - z[k]) + 0.5 * (g[k + 1] + g_at[k + 1]) * (
            z[k + 1] - zs)
        jumps.append(float(zs))
    return np.concatenate([[0.0], np.cumsum(du)]), jumps


# ---------------------------------------------------------------------------------------------
# FiPy solver
# ---------------------------------------------------------------------------------------------

def solve_chute(params: ParameterSet, *, theta_deg: float, depth: float, diameter: float,
                density: float, stiffness: float, bond: float = 0.0, gravity: float = 9.81,
                n_cells: int = 200, regularization: float | None = 1e-6,
                sweep_tol: float = 1e-9, steady_tol: float = 1e-10, max_steps: int = 200,
                max_sweeps: int = 40, check_existence: bool = True) -> ChuteResult:
    r"""Steady velocity profile of a layer flowing down an incline (FiPy finite volumes).

    Parameters
    ----------
    params : ParameterSet
        Closure constants, e.g. ``parameter_set("hertz-vdw", mu=0.1)``.
    theta_deg : float
        Inclination [deg], 0 < theta < 90.
    depth : float
        Layer depth H [m], at least 2 diameters, and shallow enough that the base pressure
        stays within the closure's range (the error says the limit).
    diameter : float
        Particle diameter d [m].
    density : float
        Solid density rho_s [kg/m^3].
    stiffness : float
        Contact stiffness k: [Pa] for Hertz sets, [N/m] for Hookean sets.
    bond : float, default 0
        Modified Bond number Bo* (Sec. II), 0 <= Bo* <= 1; 0 is noncohesive.
    gravity : float, default 9.81
        [m/s^2].
    n_cells : int, default 200
        Uniform finite-volume cells across the depth (4 to 100000).
    regularization : float or None, default 1e-6
        Regularising rate gamma_r as a fraction of gamma_char = sqrt(g_hat H/d) (scaled),
        0 < value <= 1e-2, see :mod:`cohesive_rheology.continuum._local`; None switches it off
        (a plug then fails).
    sweep_tol : float
        Relative velocity update at which the sweeps of a step stop.
    steady_tol : float
        Steady state: the rate residual ``max |tau_f - tan(theta) p_f| / (k_f gamma_char)``
        (see the module docstring) below this.
    max_steps, max_sweeps : int
        Limits of the pseudo-time march and of the sweeps per step.
    check_existence : bool
        Test first whether a steady state exists (raises :class:`NoSteadyStateError`).

    Returns
    -------
    ChuteResult
        Point values at the cell centres; ``info['branch']`` names the branch held.

    Raises
    ------
    TypeError, ValueError
        Bad input (names the input and its valid range).
    NoSteadyStateError
        ``reason="accelerating"`` (tan theta above the largest stress ratio at some depth) or
        ``"no_flow"`` (below the yield stress ratio everywhere).
    ConvergenceError
        The sweeps or the pseudo-time march failed.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> r = solve_chute(ps, theta_deg=24, depth=0.01, diameter=1e-3, density=2500,
    ...                 stiffness=1e7, n_cells=16)
    >>> r.z.size, bool(r.velocity[-1] < r.surface_velocity), r.info["branch"][:9]
    (16, True, 'from rest')
    """
    from fipy import CellVariable, DiffusionTerm, FaceVariable, Grid1D, TransientTerm
    from fipy.solvers.scipy import LinearLUSolver

    t_start = time.perf_counter()
    n = check_integer("n_cells", n_cells, 4, 100000)
    for name, v in (("sweep_tol", sweep_tol), ("steady_tol", steady_tol)):
        number(name, v, lo=0.0, hi=1e-2)
    max_steps = check_integer("max_steps", max_steps, 1)
    max_sweeps = check_integer("max_sweeps", max_sweeps, 1)
    cfg = chute_setup(params, theta_deg, depth, diameter, density, stiffness, bond, gravity,
                      regularization)
    th, sc, h, g_hat, c, s, tan_t = cfg.th, cfg.sc, cfg.h, cfg.g_hat, cfg.c, cfg.s, cfg.tan_t
    bond, g_char, g_reg, branch = cfg.bond, cfg.g_char, cfg.g_reg, cfg.branch
    if check_existence:
        existence(params, tan_t, bond, cfg.p_max, g_reg, cfg.g_hi, th, g_hat * c)

    dx = h / n
    mesh = Grid1D(nx=n, dx=dx)
    z_c = (np.arange(n) + 0.5) * dx
    # initial guess: the local balance on the branch reached from rest, with p from phi = 0.58
    pf0 = g_hat * c * 0.58 * (h - np.arange(n) * dx)
    g0 = branch.rate(np.maximum(pf0, 1e-300))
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

    def faces_p(phi_cells):
        return g_hat * c * np.concatenate([np.cumsum((phi_cells * dx)[::-1])[::-1], [0.0]])

    def update(uval):
        """Face shear rates, stresses and tangents from u; phi at the cells from the faces.

        phi is evaluated at the faces, where (p, gamma) are known to second order, and averaged
        to the cells (the top face, p = 0, is extrapolated linearly)."""
        nonlocal phi_c
        phi_used = phi_c
        gf = np.empty(n + 1)
        gf[1:-1] = np.diff(uval) / dx
        gf[0] = uval[0] / (0.5 * dx)
        gf[-1] = 0.0
        pf = faces_p(phi_c)
        st = local_state(pf[:-1], gf[:-1], bond, params, g_reg)
        phi_f = np.concatenate([st.phi, [2.0 * st.phi[-1] - st.phi[-2]]])
        phi_c = np.clip(0.5 * (phi_f[:-1] + phi_f[1:]), 1e-3, closures.PHI_MAX - 1e-6)
        k_f = np.concatenate([st.dtau, [0.0]])
        tau_f = np.concatenate([st.tau, [0.0]])
        return gf, tau_f, k_f, pf, phi_used

    def steady_residual(uval):
        gf, tau_f, k_f, pf, _ = update(uval)
        ge = np.abs(gf[:-1]) if g_reg is None else np.hypot(gf[:-1], g_reg)
        keff = np.maximum(np.abs(k_f[:-1]), np.abs(tau_f[:-1]) / np.maximum(ge, 1e-300))
        return float(np.max(np.abs(tau_f[:-1] - tan_t * pf[:-1]) / (keff * g_char)))

    dt_max = 1e12 / g_char
    dt = dt_max   # the initial guess is close: try the steady (Newton-like) step at once
    steps = sweeps_total = 0
    res = math.inf
    while steps < max_steps:
        steps += 1
        u.updateOld()
        u_old = u.value.copy()
        phi_keep = phi_c.copy()
        converged = False
        du_prev = math.inf
        for k in range(max_sweeps):
            try:
                gf, tau_f, k_f, _, phi_used = update(u.value)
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
            # converged, or stagnating at the round-off floor of the linear solves (fine
            # meshes under a stiff plug); the face balance is enforced exactly afterwards
            if du <= sweep_tol * scale_u or (k >= 3 and du <= 1e-7 * scale_u
                                             and du >= 0.5 * du_prev):
                converged = True
                break
            du_prev = du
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
            if res < MARCH_TOL:
                break
        dt = min(dt * (8.0 if k <= 3 else 2.0), dt_max)
    else:
        raise ConvergenceError(f"chute: no steady state after {max_steps} pseudo-time steps "
                               f"(last rate residual {res:.2e}, tolerance {MARCH_TOL:g})")

    # the branch reached from rest at every face: smallest root at the face pressure, phi and
    # p iterated to consistency (the face balance decouples the faces once phi is known)
    gf_march = np.empty(n)
    gf_march[1:] = np.diff(u.value) / dx
    gf_march[0] = u.value[0] / (0.5 * dx)
    folds = {}
    for it in range(60):
        pf = faces_p(phi_c)
        gfr = branch.rate(pf[:-1])
        if not np.all(np.isfinite(gfr)):
            raise ConvergenceError("chute: no root of tau_r = tan(theta) p on the branch from "
                                   "rest at some face (outside the closure's domain)")
        ge = gfr if g_reg is None else np.hypot(gfr, g_reg)
        phi_f = _call(closures.volume_fraction, pf[:-1], ge, bond, params, check=False)
        phi_f = np.concatenate([phi_f, [2.0 * phi_f[-1] - phi_f[-2]]])
        new = 0.5 * (phi_f[:-1] + phi_f[1:])
        # a cell holding a rate jump (a fold): phi jumps inside it; its weight is split at the
        # fold height instead of averaging the faces (which is first order in the cell size)
        for i in np.nonzero(np.maximum(gfr[1:], gfr[:-1]) > 30.0 * np.minimum(gfr[1:],
                                                                               gfr[:-1]))[0]:
            key = (int(i), float(pf[i + 1]), float(pf[i]))
            if int(i) not in folds:
                lo_p, hi_p = (pf[i + 1], pf[i]) if gfr[i] > gfr[i + 1] else (pf[i], pf[i + 1])
                lvl = math.sqrt(gfr[i] * gfr[i + 1])
                ps, jump, _ = branch.crossing(lo_p, hi_p, lvl, rtol=1e-4)
                if jump:
                    ps, jump, _ = branch.crossing(lo_p, hi_p, lvl, rtol=1e-9)
                folds[int(i)] = ps if jump else None
            ps = folds[int(i)]
            if ps is not None and key[1] < ps < key[2]:
                zs = min(max(fold_height(0.0, pf[i], phi_f[i], ps, g_hat * c), 0.0), dx)
                new[i] = (phi_f[i] * zs + phi_f[i + 1] * (dx - zs)) / dx
        new = np.clip(new, 1e-3, closures.PHI_MAX - 1e-6)
        change = float(np.max(np.abs(new - phi_c)))
        phi_c = new
        if change < 1e-14:
            break
    moved = int(np.count_nonzero(np.abs(gf_march - gfr) > 1e-3 * np.maximum(gfr, 1e-300)
                                 + 1e-6 * np.max(gfr)))
    uval = np.cumsum(gfr * dx) - 0.5 * gfr[0] * dx
    u.setValue(uval)
    phi_keep = phi_c.copy()
    res = steady_residual(uval)          # the face balance with this phi (update() re-averages)
    phi_c = phi_keep
    if not res < steady_tol:
        raise ConvergenceError(f"chute: the state on the branch from rest has rate residual "
                               f"{res:.2e} (tolerance {steady_tol:g})")

    # point values at the cell centres
    pf = faces_p(phi_c)
    pc = pf[1:] + 0.5 * g_hat * c * phi_c * dx
    gc = branch.rate(pc)
    phi_pt = _call(closures.volume_fraction, pc, gc if g_reg is None else np.hypot(gc, g_reg),
                   bond, params, check=False)
    zn = np.arange(2 * n) * 0.5 * dx                      # faces 0..n-1 and centres, interleaved
    pn = np.empty(2 * n)
    pn[0::2], pn[1::2] = pf[:-1], pc
    gn = np.empty(2 * n)
    gn[0::2], gn[1::2] = gfr, gc
    phin = np.empty(2 * n)
    phin[0::2], phin[1::2] = phi_f[:-1], phi_pt
    un, jumps = velocity_from_rates(zn, pn, gn, phin, g_hat * c, branch)
    u_c = un[1::2]
    u_surf = u_c[-1] + _top_increment(pc[-1], gc[-1], 0.5 * dx, branch, g_hat * c, bond,
                                      params, g_reg)
    info = dict(method="fipy", theta_deg=th, depth=cfg.H, bond=bond, params=params.name,
                n_cells=n, steps=steps, sweeps=sweeps_total, steady_residual=res,
                steady_tol=steady_tol, regularization=cfg.regularization, gamma_reg_hat=g_reg,
                g_hat=g_hat, branch="from rest: the smallest rate with tau_r(p, gamma) = "
                "tan(theta) p at every face", branch_faces_moved=moved, projection_iterations=it,
                rate_jumps_z_hat=jumps, wall_time_s=time.perf_counter() - t_start,
                code_version=code_version(), engine="fipy")
    return ChuteResult(z=z_c * sc.length, velocity=u_c * sc.velocity, phi=phi_pt,
                       pressure=pc * sc.stress, shear_rate=gc * sc.rate, z_hat=z_c, u_hat=u_c,
                       p_hat=pc, gamma_hat=gc, surface_velocity=float(u_surf * sc.velocity),
                       scales=sc, info=info, branch=branch)


def _top_increment(p_top, g_top, half, branch, g_cos, bond, params, g_reg) -> float:
    """u(H) - u(z_top) over the top half cell: the integral of gamma dz = gamma dp / (g cos phi)
    from p = 0 to p(z_top), Gauss-Legendre in s = sqrt(p) (gamma ~ sqrt(p) near a free surface
    that shears); the trapezoid with the top rate where the law has no state at small p."""
    x, w = np.polynomial.legendre.leggauss(8)
    sq = math.sqrt(p_top)
    sn = 0.5 * sq * (x + 1.0)
    pn = sn * sn
    gn = branch.rate(pn)
    if np.all(np.isfinite(gn)):
        ge = gn if g_reg is None else np.hypot(gn, g_reg)
        try:
            phn = _call(closures.volume_fraction, pn, ge, bond, params, check=False)
            return float(np.sum(0.5 * sq * w * 2.0 * sn * gn / (g_cos * phn)))
        except ValueError:
            pass
    return float(g_top * half)
