"""
A real powder in SI units
=========================

The closures work in scaled units (d = rho_s = k = 1).  :mod:`cohesive_rheology.units` converts
at the edges: a Hamaker constant to the modified Bond number Bo*, shear rates in 1/s to
gamma_hat, and scaled stresses to Pa; ``units.pressure_si`` and friends take SI inputs
directly.  Here: spheres of d = 20 um and 50 um, rho_s = 2500 kg/m^3, a Hertz stiffness
k = 1e7 Pa (soft, so that Bo* falls in the range of the paper's data), Hamaker constant
A = 1e-19 J, with the ``hertz-vdw`` set at mu = 0.1.
"""

import matplotlib.pyplot as plt
import numpy as np

import cohesive_rheology as cr
from cohesive_rheology import units

ps = cr.parameter_set("hertz-vdw", mu=0.1)
rho_s, k, hamaker, phi = 2500.0, 1e7, 1e-19, 0.58

rate = np.logspace(1, 5, 200)                        # shear rate [1/s]
fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
for i, d in enumerate((20e-6, 50e-6)):
    bond = units.bond_from_hamaker(hamaker, d=d, k=k, contact="hertz")
    g = units.gamma_hat_from_rate(rate, d=d, rho_s=rho_s, k=k, contact="hertz")
    print(f"d = {d * 1e6:.0f} um: Bo* = {bond:.3g}, gamma_hat from {g[0]:.2g} to {g[-1]:.2g}")
    p = units.pressure_si(phi, rate, bond, ps, d=d, rho_s=rho_s, k=k)
    p0 = units.pressure_si(phi, rate, 0.0, ps, d=d, rho_s=rho_s, k=k)
    tau = units.shear_stress_si(phi, rate, bond, ps, d=d, rho_s=rho_s, k=k)
    axes[0].loglog(rate, p, f"C{i}-", label=f"d = {d * 1e6:.0f} um, Bo* = {bond:.2g}")
    axes[0].loglog(rate, p0, f"C{i}--", lw=0.8)
    axes[1].loglog(rate, tau, f"C{i}-")
axes[0].set_xlabel("shear rate [1/s]")
axes[0].set_ylabel("pressure [Pa]")
axes[0].legend(fontsize=8, title="dashed: no cohesion", title_fontsize=8)
axes[1].set_xlabel("shear rate [1/s]")
axes[1].set_ylabel("shear stress [Pa]")
fig.suptitle(rf"hertz-vdw, $\mu$ = 0.1, $\phi$ = {phi}, k = 1e7 Pa, A = 1e-19 J")
fig.tight_layout()

# %%
# Round trips
# -----------
# Every conversion has its inverse; a scaled pressure back to Pa:
d = 20e-6
p_hat = cr.pressure(phi, 1e-4, 1e-5, ps)
print(f"p = {p_hat:.3g} k = {units.pressure_to_si(p_hat, d=d, k=k, contact='hertz'):.4g} Pa")
print("A back from Bo*:", units.hamaker_from_bond(units.bond_from_hamaker(hamaker, d, k, "hertz"),
                                                  d, k, "hertz"), "J")
