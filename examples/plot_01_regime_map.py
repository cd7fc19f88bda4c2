"""
Regime map and closure curves
=============================

The blended pressure of Eq. (10) is a sum of regime terms (quasistatic, intermediate,
inertial, cohesive).  :func:`cohesive_rheology.regime` names the dominant one at each state;
:func:`cohesive_rheology.pressure` and :func:`cohesive_rheology.stress_ratio` give the curves of
Figs. 1 and 11 of Gu, Chialvo & Sundaresan (2014).  Everything here is in scaled units
(Hertz: p/k, gamma_hat = gdot d / sqrt(k/rho_s)).
"""

import matplotlib.pyplot as plt
import numpy as np

import cohesive_rheology as cr

ps = cr.parameter_set("hertz-vdw", mu=0.1)
bond = 5e-5

# %%
# The regime map
# --------------
# ``regime`` returns an array of names for array input; map them to integers to draw them.

phi = np.linspace(0.50, 0.64, 281)
gamma_hat = np.logspace(-6, -0.5, 221)
PHI, G = np.meshgrid(phi, gamma_hat)
names = [r.value for r in cr.Regime]
reg = cr.regime(PHI, G, bond, ps)
code = np.vectorize(names.index)(reg)

fig, ax = plt.subplots(figsize=(6, 4))
mesh = ax.pcolormesh(PHI, G, code, cmap="Pastel1", vmin=-0.5, vmax=8.5, shading="auto")
for i, n in enumerate(names):
    if np.any(code == i):
        iy, ix = np.argwhere(code == i)[len(np.argwhere(code == i)) // 2]
        ax.text(phi[ix], gamma_hat[iy], n, ha="center", va="center", fontsize=9)
ax.axvline(ps.phi_c, color="k", lw=0.8, ls="--")
ax.set_yscale("log")
ax.set_xlabel(r"$\phi$")
ax.set_ylabel(r"$\hat\gamma$")
ax.set_title(f"dominant term of Eq. (10), {ps.name}, mu = {ps.mu:g}, Bo* = {bond:g}")
fig.tight_layout()

# %%
# Pressure and stress ratio against shear rate
# --------------------------------------------
# Noncohesive (dashed) against cohesive (solid) at a few volume fractions: cohesion raises p
# at low rates, where the cohesive terms dominate, and leaves the inertial branch alone.

g = np.logspace(-6, -1, 200)
fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
for i, ph in enumerate((0.55, 0.58, 0.60, 0.62)):
    for b, ls in ((0.0, "--"), (bond, "-")):
        axes[0].loglog(g, cr.pressure(ph, g, b, ps), ls, color=f"C{i}",
                       label=rf"$\phi$ = {ph}" if b else None)
        axes[1].semilogx(g, cr.stress_ratio(ph, g, b, ps), ls, color=f"C{i}")
axes[0].set_xlabel(r"$\hat\gamma$")
axes[0].set_ylabel(r"$p/k$")
axes[0].legend(fontsize=8)
axes[1].set_xlabel(r"$\hat\gamma$")
axes[1].set_ylabel(r"$\eta = \tau/p$")
fig.suptitle(f"{ps.name}, mu = {ps.mu:g}: Bo* = {bond:g} (solid), Bo* = 0 (dashed)")
fig.tight_layout()

# %%
# One state, all numbers
# ----------------------
p, dp_dphi, dp_dgamma = cr.pressure_derivatives(0.60, 1e-3, bond, ps)
print(f"p = {p:.4g}, dp/dphi = {dp_dphi:.4g}, dp/dgamma_hat = {dp_dgamma:.4g}")
print("regime:", cr.regime(0.60, 1e-3, bond, ps).value)
print("inertial number I =", cr.inertial_number(0.60, 1e-3, bond, ps))
