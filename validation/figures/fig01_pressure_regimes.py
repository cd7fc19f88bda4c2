"""Fig. 1 redrawn: scaled pressure p d/k against gamma_hat, mu = 0.1, Hookean + vdW.

Panels: (a) Bo* = 0, (b) Bo* = 1e-3, (c) Bo* = 1e-2 (the paper's 5e-6 and 5e-5 are replaced by
the Bo* of our campaign, chosen so that the cohesive regime lies at affordable rates).
Points: our DEM (good rows); lines: Eq. (10) with the fitted (solid) and Table I (dashed) sets.
Run: python validation/figures/fig01_pressure_regimes.py [--out DIR]
"""
import numpy as np
import matplotlib.pyplot as plt

import fig_common as fc
import cohesive_rheology as cr


def main(out=fc.FIG_DIR):
    df = fc.dataset()
    other = fc.dataset_other()
    fitted, table, note = fc.parameter_sets()
    bonds = (0.0, 1e-3, 1e-2)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), sharey=True)
    g = np.logspace(-5, -0.5, 200)
    for ax, bo in zip(axes, bonds):
        sub, phis, col = fc.bond_panel(df, bo)
        for phi in phis:
            s = fc.at_phi(sub, phi)
            if len(s):
                fc.errorbar(ax, s["gamma_hat"], s["pressure"], s["pressure_err"],
                            color=col[phi], label=f"phi={phi:g}")
            o = other[np.isclose(other["bond"].astype(float), bo)
                      & np.isclose(other["phi"].astype(float), phi)] if len(other) else other
            if len(o):
                fc.errorbar(ax, o["gamma_hat"], o["pressure"], o["pressure_err"],
                            color=col[phi], mfc="none", fmt="s",
                            label=f"phi={phi:g}, N={fc.N_OTHER}")
            fc.model_lines(ax, lambda x, ps, phi=phi, bo=bo: cr.pressure(phi, x, bo, ps), g, fitted, table,
                           note, col[phi])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"$\hat\gamma$")
        ax.set_ylim(1e-8, 1e-1)
        fc.title(ax, f"Bo* = {bo:g}, N = 500", len(sub))
        fc.style_legend(ax, note, ncol=2)
    axes[0].set_ylabel("p d / k")
    fc.save(fig, "fig01_pressure_regimes.png", out)


if __name__ == "__main__":
    fc.run(main)
