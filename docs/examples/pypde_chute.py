r"""The closures in a third-party solver: transient chute flow with py-pde and the jitted closures.

Worked example of "use the closures in your own solver" (docs/cfd.md). py-pde
(https://py-pde.readthedocs.io) supplies the grid, the field and the (implicit, adaptive) time
integration; the right-hand side is a numba function that calls the jitted closures
(:mod:`cohesive_rheology.jit`) in its loop over the cell faces.

The problem is the chute of :func:`cohesive_rheology.continuum.solve_chute`: a layer of depth H
on a plane inclined at theta, no slip at the base z = 0, a stress-free surface at z = H, in
scaled units (d = rho_s = k = 1),

.. math::

    \partial_t u = \phi^{-1} \partial_z \tau + \hat g \sin\theta, \qquad
    p(z) = \hat g \cos\theta \int_z^H \phi\,dz', \qquad
    \phi = \phi(p, \dot\gamma) \ \text{(Eq. 10 inverted)}, \qquad
    \tau = \eta(\phi, \dot\gamma, Bo^*)\, p ,

with the regularised law tau_r = tau(gamma_e) gamma / gamma_e, gamma_e = sqrt(gamma^2 +
gamma_r^2), as in :mod:`cohesive_rheology.continuum`. Finite volumes on py-pde's Cartesian grid:
u at the cell centres, shear rate, pressure, volume fraction and stress at the faces (the top
face carries tau = 0), phi of a cell the mean of its faces (the top face's extrapolated). The
flow starts from rest and is integrated in time to its steady state, which is compared with
the FiPy solver in ``validation/studies/pypde_chute.py`` and ``tests/test_kernels_pypde.py``.

Run: ``python docs/examples/pypde_chute.py`` (prints the surface velocity and the difference
from the FiPy solution).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pde

from cohesive_rheology import jit


@numba.njit(cache=True)
def face_state(u, dx, g_cos, bond, g_reg, P):
    """Face shear rates, pressures, stresses and cell volume fractions of a velocity profile.

    The pressure integrates the volume fraction from the surface, and the volume fraction
    depends on the pressure: a fixed-point iteration (a few sweeps; phi depends weakly on p).
    """
    n = u.size
    gf = np.empty(n + 1)
    gf[0] = u[0] / (0.5 * dx)
    for i in range(1, n):
        gf[i] = (u[i] - u[i - 1]) / dx
    gf[n] = 0.0
    phi_c = np.full(n, 0.58)
    phi_f = np.empty(n + 1)
    pf = np.zeros(n + 1)
    tau = np.zeros(n + 1)
    for sweep in range(30):
        acc = 0.0
        for i in range(n - 1, -1, -1):          # pressure at the faces, from the surface down
            acc += g_cos * phi_c[i] * dx
            pf[i] = acc
        for i in range(n):
            ge = math.sqrt(gf[i] * gf[i] + g_reg * g_reg)
            phi_f[i] = jit.volume_fraction(pf[i], ge, bond, P)
        phi_f[n] = 2.0 * phi_f[n - 1] - phi_f[n - 2]
        change = 0.0
        for i in range(n):
            new = min(max(0.5 * (phi_f[i] + phi_f[i + 1]), 1e-3), 0.7404)
            change = max(change, abs(new - phi_c[i]))
            phi_c[i] = new
        if change < 1e-13:
            break
    for i in range(n):
        ge = math.sqrt(gf[i] * gf[i] + g_reg * g_reg)
        tau[i] = jit.stress_ratio(phi_f[i], ge, bond, P) * pf[i] * gf[i] / ge
    return gf, pf, tau, phi_c


@numba.njit(cache=True)
def chute_rate(u, dx, g_cos, g_sin, bond, g_reg, P):
    """du/dt of every cell: (tau_{i+1/2} - tau_{i-1/2}) / (phi_i dx) + g sin(theta)."""
    gf, pf, tau, phi_c = face_state(u, dx, g_cos, bond, g_reg, P)
    out = np.empty(u.size)
    for i in range(u.size):
        out[i] = (tau[i + 1] - tau[i]) / (phi_c[i] * dx) + g_sin
    return out


class ChutePDE(pde.PDEBase):
    """Transient chute flow of the cohesive rheology for py-pde (field: velocity u_hat)."""

    def __init__(self, params, *, theta_deg: float, g_hat: float, bond: float = 0.0,
                 gamma_reg: float = 0.0):
        super().__init__()
        self.P = jit.pack(params)
        self.g_cos = g_hat * math.cos(math.radians(theta_deg))
        self.g_sin = g_hat * math.sin(math.radians(theta_deg))
        self.bond = float(bond)
        self.gamma_reg = float(gamma_reg)

    def _args(self, state):
        return (state.grid.discretization[0], self.g_cos, self.g_sin, self.bond, self.gamma_reg,
                self.P)

    def evolution_rate(self, state, t=0.0):
        out = state.copy()
        out.data[:] = chute_rate(state.data, *self._args(state))
        return out

    def make_evolution_rate(self, state, backend):
        args = self._args(state)

        @numba.njit
        def pde_rhs(state_data, t):
            return chute_rate(state_data, *args)

        return pde_rhs


def solve(params, *, theta_deg: float, depth_d: float, g_hat: float, bond: float = 0.0,
          gamma_reg: float = 0.0, n_cells: int = 100, t_end: float | None = None,
          rtol: float = 1e-6, backend: str = "numpy"):
    """Integrate the chute from rest to (near) steady state with py-pde's implicit scipy solver.

    Returns
    -------
    z_hat, u_hat : ndarray
        Cell centres and the velocity at ``t_end`` (scaled units).
    info : dict
        The steady residual max |du/dt| / (g_hat sin theta) and the integration time.
    """
    grid = pde.CartesianGrid([[0.0, depth_d]], n_cells)
    state = pde.ScalarField(grid, 0.0)
    eq = ChutePDE(params, theta_deg=theta_deg, g_hat=g_hat, bond=bond, gamma_reg=gamma_reg)
    if t_end is None:
        # the slowest mode decays over ~ 1e3 inertial times sqrt(H / g): 1e4 of them
        t_end = 1e4 * math.sqrt(depth_d / g_hat)
    # backend "numpy": py-pde calls evolution_rate, i.e. the compiled chute_rate, once per
    # evaluation; "numba" (make_evolution_rate) also works but compiles py-pde's wrapper first
    res = eq.solve(state, t_range=t_end, solver="scipy", backend=backend, method="BDF",
                   rtol=rtol, atol=rtol * 1e-3 * math.sqrt(g_hat * depth_d), tracker=None)
    rate = chute_rate(res.data, *eq._args(res))
    info = dict(t_end=t_end, steady_residual=float(np.max(np.abs(rate)) / eq.g_sin))
    return grid.axes_coords[0], res.data.copy(), info


if __name__ == "__main__":
    import cohesive_rheology as cr
    from cohesive_rheology.continuum import solve_chute

    ps = cr.parameter_set("hertz-vdw", mu=0.1)
    kw = dict(theta_deg=24.0, depth=0.04, diameter=1e-3, density=2500.0, stiffness=1e7)
    ref = solve_chute(ps, n_cells=100, **kw)
    z, u, info = solve(ps, theta_deg=24.0, depth_d=40.0, g_hat=ref.info["g_hat"],
                       gamma_reg=ref.info["gamma_reg_hat"], n_cells=100)
    print(f"surface cell velocity u_hat: py-pde {u[-1]:.8g}, FiPy {ref.u_hat[-1]:.8g}; "
          f"max |du| / max u = {np.max(np.abs(u - ref.u_hat)) / np.max(ref.u_hat):.2e}; "
          f"steady residual {info['steady_residual']:.1e}")
