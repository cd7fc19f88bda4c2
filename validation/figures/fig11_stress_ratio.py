"""Fig. 11 redrawn: stress ratio eta = tau/p against gamma_hat, mu = 0.1, panels Bo* = 0, 1e-3,
1e-2, with Eqs. (13)-(15), (19) evaluated on the model pressure of Eq. (10) (fitted solid,
Table I dashed).
Run: python validation/figures/fig11_stress_ratio.py [--out DIR]
"""
import numpy as np
import matplotlib.pyplot as plt

import fig_common as fc
import cohesive_rheology as cr


def main(out=fc.FIG_DIR):
    df = fc.dataset()
    fitted, table, note = fc.parameter_sets()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), sharey=True)
    g = np.logspace(-5, -0.7, 200)
    for ax, bo in zip(axes, (0.0, 1e-3, 1e-2)):
        sub, phis, col = fc.bond_panel(df, bo)
        for phi in phis:
            s = fc.at_phi(sub, phi)
            if len(s):
                fc.errorbar(ax, s["gamma_hat"], s["stress_ratio"], s["stress_ratio_err"],
                            color=col[phi], label=f"phi={phi:g}")
            fc.model_lines(ax, lambda x, ps, phi=phi, bo=bo: cr.stress_ratio(phi, x, bo, ps), g, fitted, table,
                           note, col[phi])
        ax.set_xscale("log")
        ax.set_xlabel(r"$\hat\gamma$")
        ax.set_ylim(0, 1.5)
        fc.title(ax, f"Bo* = {bo:g}, N = 500", len(sub))
        fc.style_legend(ax, note, ncol=2)
    axes[0].set_ylabel(r"$\eta = \tau/p$")
    fc.save(fig, "fig11_stress_ratio.png", out)


if __name__ == "__main__":
    fc.run(main)
