"""
Plane-shear banding with the gradient term
==========================================

Plane shear at an imposed normal load near the cohesive-to-inertial transition.  With the
Table I (Hookean) value ``alpha_4 = 0.1`` the fixed-pressure flow curve tau(gamma) of the
``hertz-vdw`` closures is non-monotone, so homogeneous shear at a mean rate on its falling
branch is unstable and the layer splits into a flowing and a nearly static band.  The local
model has no length scale; the gradient term (``xi_d``, in particle diameters) sets the width
of the interface, and the equal-area rule of the flow curve predicts the selected stress.
The report :doc:`/validation/continuum` has the measurements (mesh convergence, local against
gradient model).
"""

import dataclasses

import matplotlib.pyplot as plt
import numpy as np

import cohesive_rheology as cr
from cohesive_rheology.continuum import equal_area_bands, flow_curve, solve_plane_shear_scaled

ps = dataclasses.replace(cr.parameter_set("hertz-vdw", mu=0.1), alpha_4=0.1,
                         name="hertz-vdw mu=0.1, alpha_4=0.1")
bond, p_hat, gamma_mean, gap = 1e-5, 6.8e-6, 2e-4, 100.0     # scaled: p = 0.68 Bo*, H = 100 d
gamma_reg = 1e-3 * gamma_mean

# %%
# The flow curve at fixed pressure and the equal-area stress
# ----------------------------------------------------------
g = np.geomspace(2e-7, 1.6e-3, 400)
tau, _ = flow_curve(ps, g, bond, p_hat=p_hat, gamma_reg=gamma_reg)
ea = equal_area_bands(ps, p_hat, bond, gamma_reg, 1.6e-3)
print(f"equal-area stress S/p = {ea['S'] / p_hat:.4f}")

# %%
# Time integration to the steady banded state
# -------------------------------------------
# From a perturbed homogeneous start; a run that does not reach a steady, linearly stable
# state raises ``ConvergenceError`` rather than returning it.

r = solve_plane_shear_scaled(ps, gap_hat=gap, gamma_mean=gamma_mean, bond=bond, p_hat=p_hat,
                             xi_d=2.0, n_cells=50, regularization=1e-3)
b = r.bands
print(f"selected S/p = {r.selected_stress / p_hat:.4f}, flowing band {b['width_high']:.1f} d, "
      f"static band {b['width_low']:.1f} d, steady after strain {r.info['strain']:.3g} "
      f"({r.info['steady_reason']})")

fig, ax = plt.subplots(1, 3, figsize=(12, 3.8))
ax[0].semilogx(g / gamma_mean, tau / p_hat, "C0-", label="flow curve at fixed p")
ax[0].axhline(ea["S"] / p_hat, color="k", ls="--", lw=0.8, label="equal area")
ax[0].axhline(r.selected_stress / p_hat, color="C3", ls=":", label="selected by the solver")
ax[0].set_ylim(0.42, 0.50)
ax[0].set_xlabel(r"$\dot\gamma / \dot\gamma_{mean}$")
ax[0].set_ylabel(r"$\tau / p$")
ax[0].legend(fontsize=7)
ax[1].plot(r.gamma_hat / gamma_mean, r.z_hat / gap, "C3-")
ax[1].set_xlabel(r"$\dot\gamma / \dot\gamma_{mean}$")
ax[1].set_ylabel("z / H")
ax[2].plot(r.u_hat / (gamma_mean * gap), r.z_hat / gap, "C0-", label="u / U")
ax[2].plot(r.phi, r.z_hat / gap, "C2--", label=r"$\phi$")
ax[2].set_xlabel(r"u / U,  $\phi$")
ax[2].legend(fontsize=7)
fig.suptitle("plane shear, Bo* = 1e-5, p = 0.68 Bo*, H = 100 d, xi = 2 d", fontsize=9)
fig.tight_layout()
