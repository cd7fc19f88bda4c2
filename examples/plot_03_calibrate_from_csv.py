"""
Calibrating a parameter set from a sweep CSV with lmfit
=======================================================

The first step of Appendix B: fit ``phi_c``, ``chi`` and ``alpha_inert`` of Eq. (9) to
noncohesive inertial DEM points.  The data are a sweep committed with the project,
``data/dem/inertial-mu0.1-N2000.csv`` (Hookean, mu = 0.1, N = 2000; written by
``cohesive-rheology sweep data/dem/inertial-mu0.1-N2000.toml``).  The fit is an lmfit
``Model`` that wraps :func:`cohesive_rheology.p_inertial`
(:func:`cohesive_rheology.calibration.inertial_model`); the whole chain of steps is
:func:`cohesive_rheology.calibration.calibrate` (see :doc:`/guide/calibrating`).
"""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import cohesive_rheology as cr
from cohesive_rheology import calibration as cal


def repo_file(rel):
    """The file ``rel`` of the source tree (the gallery runs from the docs folder)."""
    here = Path.cwd()
    for base in (here, *here.parents):
        if (base / rel).exists():
            return base / rel
    raise FileNotFoundError(rel)


csv = repo_file("data/dem/inertial-mu0.1-N2000.csv")
df = cal.load_dataset([csv])
good = cal.good_points(df, mu=0.1, contact="hookean")
print(f"{len(df)} rows, {len(good)} usable; excluded: {good.attrs['excluded']}")

# %%
# One step of Appendix B
# ----------------------
# ``fit_inertial`` selects the points whose pressure is at least 80 % inertial under the
# current parameters, fits, reselects, and repeats until the selection is stable.  The
# reference set is Table I as printed (``published()``), which lacks ``alpha_inert``.

ref = cr.parameter_set("hookean-vdw", mu=0.1).published()
step = cal.fit_inertial(good, ref)
for name in step.varied:
    print(f"{name:12s} = {step.values[name]:.5g} +- {step.stderr[name]:.2g}")
print(f"{step.n_points} points, reduced chi-square {step.redchi:.2f}")
print("selection:", step.selection)

# %%
# Completing Table I: only ``alpha_inert`` free
# ---------------------------------------------
# The project completes Table I by holding every printed constant (``phi_c``, ``chi``) and
# fitting the illegible one.  The committed fit file
# ``data/fits/hookean-vdw-mu0.1-tableI-completion.json`` holds that step; printed beside it,
# this one-file fit should reproduce it.

import json

done = cal.fit_inertial(good, ref, fixed=("phi_c", "chi"))
committed = json.loads(repo_file("data/fits/hookean-vdw-mu0.1-tableI-completion.json")
                       .read_text())["steps"]["inertial"]
print(f"this file:  alpha_inert = {done.values['alpha_inert']:.5f} +- "
      f"{done.stderr['alpha_inert']:.5f} ({done.n_points} points)")
print(f"committed:  alpha_inert = {committed['values']['alpha_inert']:.5f} +- "
      f"{committed['stderr']['alpha_inert']:.5f} ({committed['n_points']} points)")

# %%
# The same fit written with lmfit directly
# ----------------------------------------
# The model's independent variables are ``phi`` and ``gamma_hat``; it predicts log p.

sel = good.loc[step.points]
model = cal.inertial_model()
params = model.make_params(phi_c=0.61, chi=0.6, alpha_inert=0.01)
p_err = sel["pressure_err"] / sel["pressure"]
fit = model.fit(np.log(sel["pressure"]), params, phi=sel["phi"], gamma_hat=sel["gamma_hat"],
                weights=1 / np.hypot(p_err, 0.02))
print(fit.fit_report(show_correl=False).split("[[Variables]]")[1])

# %%
# Data and fit: Bagnold-scaled pressure against phi
# -------------------------------------------------
phi = np.linspace(0.54, step.values["phi_c"] - 1e-4, 200)
fig, ax = plt.subplots(figsize=(5.5, 4))
for g, m in zip(sorted(good["gamma_hat"].unique()), "osD^v"):
    d = good[good["gamma_hat"] == g]
    used = d.index.isin(step.points)
    ax.errorbar(d["phi"], d["pressure"] / g**2, yerr=d["pressure_err"] / g**2, fmt=m,
                mfc="none", color="C0" if used[0] else "C7", ls="none",
                label=rf"$\hat\gamma$ = {g:g}")
    ax.plot(d["phi"][used], d["pressure"][used] / g**2, m, color="C0")
ax.semilogy(phi, cr.p_inertial(phi, 1.0, step.values["phi_c"], step.values["chi"],
                               step.values["alpha_inert"]), "C3-", label="Eq. (9), fitted")
ax.set_xlabel(r"$\phi$")
ax.set_ylabel(r"$p\,d/k\;/\;\hat\gamma^2$")
ax.set_title("step 1 of Appendix B (filled: points in the fit)", fontsize=9)
ax.legend(fontsize=7)
fig.tight_layout()
