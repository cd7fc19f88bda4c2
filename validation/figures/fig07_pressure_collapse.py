"""Fig. 7(a) redrawn: collapse p* = p / |phi - phi_c|^eps against
gamma* = gamma_hat / |phi - phi_c|^((eps + chi)/2), noncohesive, mu = 0.1, with the two branches
of the blend (Eq. 6): p* = alpha_QS + alpha_int gamma*^m above phi_c and
(1/(alpha_inert gamma*^2) + 1/(alpha_int gamma*^m))^-1 below.
Run: python validation/figures/fig07_pressure_collapse.py [--out DIR]
"""
import numpy as np
import matplotlib.pyplot as plt

import fig_common as fc


def branches(gs, ps):
    m = 2 * ps.eps / (ps.eps + ps.chi)
    up = ps.alpha_qs + ps.alpha_int * gs ** m
    lo = 1.0 / (1.0 / (ps.alpha_inert * gs ** 2) + 1.0 / (ps.alpha_int * gs ** m))
    return up, lo


def main(out=fc.FIG_DIR):
    df = fc.dataset()
    fitted, table, note = fc.parameter_sets()
    ref = fitted if fitted is not None else table
    fig, ax = plt.subplots(figsize=(6.5, 5))
    n = 0
    if len(df) and ref.alpha_inert is not None:
        nc = df[(df["bond"].astype(float) == 0.0)]
        dphi = np.abs(nc["phi"].to_numpy(float) - ref.phi_c)
        ok = dphi > 1e-3
        nc, dphi = nc[ok], dphi[ok]
        n = len(nc)
        ps_ = nc["pressure"].to_numpy(float) / dphi ** ref.eps
        gs_ = nc["gamma_hat"].to_numpy(float) / dphi ** ((ref.eps + ref.chi) / 2)
        above = nc["phi"].to_numpy(float) > ref.phi_c
        ax.loglog(gs_[above], ps_[above], "s", color="C3", ms=4, label="DEM, phi > phi_c")
        ax.loglog(gs_[~above], ps_[~above], "o", color="C0", ms=4, label="DEM, phi < phi_c")
    gs = np.logspace(-4, 4, 300)
    for ps, ls, lab in ((fitted, "-", "fitted"), (table, "--", note)):
        if fc.has_all(ps, ("alpha_inert", "alpha_int", "alpha_qs")):
            up, lo = branches(gs, ps)
            ax.loglog(gs, up, ls, color="C3", lw=1.2, label=f"above phi_c, {lab}")
            ax.loglog(gs, lo, ls, color="C0", lw=1.2, label=f"below phi_c, {lab}")
    ax.set_xlabel(r"$\hat\gamma^* = \hat\gamma/|\phi-\phi_c|^{(\epsilon+\chi)/2}$")
    ax.set_ylabel(r"$p^* = (p d/k)/|\phi-\phi_c|^{\epsilon}$")
    ax.legend(fontsize=7)
    fc.title(ax, f"Fig. 7(a): collapse with the {'fitted' if fitted else 'Table I'} phi_c, eps, chi",
             n)
    fc.save(fig, "fig07_pressure_collapse.png", out)


if __name__ == "__main__":
    fc.run(main)
