"""
A DEM run drawn against the closure
===================================

A short run of the built-in DEM engine (:func:`cohesive_rheology.dem.run`) at one state point
of Hertz contact with van der Waals cohesion, plotted over the closure of the same parameter
set.  The box is small (N = 250) and the runs short, so that this page builds in seconds: the
error bars are the blocking errors of one packing, which miss the seed-to-seed scatter (see
:doc:`/validation/dem`); the calibration data in ``data/dem/`` use N = 500 and 2000 and longer
runs.
"""

import matplotlib.pyplot as plt
import numpy as np

import cohesive_rheology as cr
from cohesive_rheology.dem import Scene, run

ps = cr.parameter_set("hertz-vdw", mu=0.1)
phi, bond = 0.58, 1e-4

# %%
# Three shear rates, one packing
# ------------------------------
# ``strain`` is the whole run, ``average_strain`` its averaged tail; the rest is the transient.
# With ``transient="auto"`` a window that fails the drift test (``res.stationary`` False) is
# moved and the run extended, up to ``max_strain``; None means the window holds too few
# samples for the test.

results = []
for gamma_hat in (1e-3, 4e-3, 1.6e-2):
    scene = Scene(phi=phi, gamma_hat=gamma_hat, mu=0.1, contact="hertz", cohesion="vdw",
                  bond=bond, n_particles=250, seed=1)
    res = run(scene, strain=3.0, average_strain=1.5, transient="auto", max_strain=6.0,
              progress=False)
    results.append(res)
    print(f"gamma_hat = {gamma_hat:g}: p = {res.pressure:.3g} +- {res.pressure_err:.2g}, "
          f"eta = {res.stress_ratio:.3f} +- {res.stress_ratio_err:.2g}, "
          f"Z = {res.coordination:.2f}\n    homogeneous {res.homogeneous}, "
          f"stationary {res.stationary}, {res.steps} steps, strain {res.strain:.2g}")

# %%
# Against the closure
# -------------------
# Points from a box this small and runs this short are a demonstration, not a measurement of
# the closure's accuracy: the calibration against the paper is in :doc:`/calibration`.
g = np.logspace(-3.5, -1.3, 100)
fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
axes[0].loglog(g, cr.pressure(phi, g, bond, ps), "C0-", label=f"closure, Bo* = {bond:g}")
axes[0].loglog(g, cr.pressure(phi, g, 0.0, ps), "C7--", label="closure, Bo* = 0")
axes[0].errorbar([r.scene.gamma_hat for r in results], [r.pressure for r in results],
                 yerr=[r.pressure_err for r in results], fmt="o", color="C3", mfc="none",
                 label="DEM, N = 250")
axes[0].set_xlabel(r"$\hat\gamma$")
axes[0].set_ylabel(r"$p/k$")
axes[0].legend(fontsize=8)
axes[1].semilogx(g, cr.stress_ratio(phi, g, bond, ps), "C0-")
axes[1].semilogx(g, cr.stress_ratio(phi, g, 0.0, ps), "C7--")
axes[1].errorbar([r.scene.gamma_hat for r in results], [r.stress_ratio for r in results],
                 yerr=[r.stress_ratio_err for r in results], fmt="o", color="C3", mfc="none")
axes[1].set_xlabel(r"$\hat\gamma$")
axes[1].set_ylabel(r"$\eta = \tau/p$")
fig.suptitle(rf"Hertz + vdW, $\phi$ = {phi}, $\mu$ = 0.1")
fig.tight_layout()

# %%
# A result is also a flat row, the format of the sweep CSVs in ``data/dem/``:
row = results[0].to_row()
print(len(row), "columns, e.g.", {k: row[k] for k in list(row)[:6]})
