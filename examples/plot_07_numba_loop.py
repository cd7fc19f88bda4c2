"""
The closures in a numba loop
============================

Inside a user's own ``@numba.njit`` code the numpy API cannot be called; the same equations are
in :mod:`cohesive_rheology.jit` as scalar functions, with the parameter set packed into a
float64 vector by ``jit.pack``.  They do not validate their inputs: check the domain with the
numpy API outside the loop.  Here a compiled loop fills a (phi, gamma_hat) field of the shear
stress, and the result is compared with :func:`cohesive_rheology.shear_stress`.
"""

import matplotlib.pyplot as plt
import numba
import numpy as np

import cohesive_rheology as cr
from cohesive_rheology import jit

ps = cr.parameter_set("hookean-vdw", mu=0.1)
P = jit.pack(ps)
bond = 1e-4

# %%
# A compiled loop
# ---------------
# ``jit.pressure`` and ``jit.stress_ratio`` take one state point and the packed vector ``P``.


@numba.njit(cache=True)
def stress_field(phi, gamma_hat, bond, P):
    """tau = eta p on every (phi[i], gamma_hat[j]); one compiled double loop."""
    out = np.empty((gamma_hat.size, phi.size))
    for j in range(gamma_hat.size):
        for i in range(phi.size):
            p = jit.pressure(phi[i], gamma_hat[j], bond, P)
            out[j, i] = p * jit.stress_ratio(phi[i], gamma_hat[j], bond, P)
    return out


phi = np.linspace(0.50, 0.64, 300)
gamma_hat = np.logspace(-6, -1, 250)
tau = stress_field(phi, gamma_hat, bond, P)

# %%
# The same numbers as the numpy API
# ---------------------------------
# Its speed against the numpy API and the C header is measured on :doc:`/cfd`.

PHI, G = np.meshgrid(phi, gamma_hat)
ref = cr.shear_stress(PHI, G, bond, ps)
print(f"{tau.size} points; max relative difference to cohesive_rheology.shear_stress: "
      f"{np.max(np.abs(tau / ref - 1)):.1e}")

# %%
# The field
# ---------

fig, ax = plt.subplots(figsize=(6, 4))
cs = ax.contourf(PHI, G, np.log10(tau), levels=20, cmap="viridis")
fig.colorbar(cs, ax=ax, label=r"$\log_{10}\,\tau d/k$")
ax.set_yscale("log")
ax.set_xlabel(r"$\phi$")
ax.set_ylabel(r"$\hat\gamma$")
ax.set_title(f"shear stress from a numba loop, {ps.name}, mu = {ps.mu:g}, Bo* = {bond:g}",
             fontsize=9)
fig.tight_layout()
