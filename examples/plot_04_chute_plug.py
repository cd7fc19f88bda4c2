"""
A cohesive chute and its plug
=============================

Steady flow of a layer down an incline (:func:`cohesive_rheology.continuum.solve_chute`,
FiPy finite volumes) with the closures of ``hertz-vdw``, mu = 0.1.  Without cohesion the
profile is Bagnold-like; with cohesion a near-surface layer, where the pressure is too low to
overcome the cohesive yield stress, moves as a rigid plug.  Inputs are SI (d = 1 mm glass-like
beads, k in Pa for a Hertz set); results carry both SI and scaled fields.
"""

import matplotlib.pyplot as plt

import cohesive_rheology as cr
from cohesive_rheology.continuum import solve_chute

ps = cr.parameter_set("hertz-vdw", mu=0.1)
kw = dict(theta_deg=20.0, depth=0.04, diameter=1e-3, density=2500.0, stiffness=1e7,
          n_cells=100)

fig, ax = plt.subplots(figsize=(5, 4.2))
for bond in (0.0, 2e-6, 4e-6):
    r = solve_chute(ps, bond=bond, **kw)
    plug = r.plug_depth()
    print(f"Bo* = {bond:g}: surface velocity {r.surface_velocity:.3g} m/s, plug depth "
          f"{plug / 1e-3:.2f} d")
    r.plot(ax=ax, label=f"Bo* = {bond:g}, plug {plug / 1e-3:.2f} d")
ax.legend(fontsize=8)
ax.set_title("chute, hertz-vdw mu = 0.1, 20 deg, H = 40 d", fontsize=9)
fig.tight_layout()
