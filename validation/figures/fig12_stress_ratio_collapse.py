"""Fig. 12 redrawn: softness-corrected stress ratio eta + eta_soft(gamma_hat) - eta_s against the
inertial number I, noncohesive, mu = 0.1, with alpha_1 / ((I_0/I)^beta_1 + 1) (Eq. 14 minus
eta_s; fitted solid, Table I dashed).  The correction uses each line's own constants; points use
the fitted ones.
Run: python validation/figures/fig12_stress_ratio_collapse.py [--out DIR]
"""
import numpy as np
import matplotlib.pyplot as plt

import fig_common as fc
import cohesive_rheology as cr


def main(out=fc.FIG_DIR):
    df = fc.dataset()
    fitted, table, note = fc.parameter_sets()
    ref = fitted if fitted is not None else table
    fig, ax = plt.subplots(figsize=(6.5, 5))
    nc = df[df["bond"].astype(float) == 0.0] if len(df) else df
    if len(nc):
        g = nc["gamma_hat"].to_numpy(float)
        i = g / np.sqrt(nc["pressure"].to_numpy(float))
        y = (nc["stress_ratio"].to_numpy(float)
             + cr.eta_soft(g, ref.alpha_2, ref.gamma_hat_0, ref.beta_2) - ref.eta_s)
        sc = ax.scatter(i, y, c=np.log10(g), s=14, cmap="viridis")
        fig.colorbar(sc, ax=ax, label=r"log$_{10}\hat\gamma$")
        ax.errorbar(i, y, yerr=nc["stress_ratio_err"].to_numpy(float), fmt="none", ecolor="0.6",
                    lw=0.6)
    xi = np.logspace(-5, 0.5, 200)
    for ps, ls, lab in ((fitted, "-", "fitted"), (table, "--", "Table I")):
        if ps is not None:
            ax.plot(xi, cr.eta_hard(xi, 0.0, ps.alpha_1, ps.I_0, ps.beta_1), ls, color="k",
                    label=f"{lab}: alpha_1={ps.alpha_1:.3g}, I_0={ps.I_0:.3g}, "
                          f"beta_1={ps.beta_1:.3g}")
    ax.set_xscale("log")
    ax.set_xlabel("I")
    ax.set_ylabel(r"$\eta+\eta_{soft}-\eta_s$")
    ax.legend(fontsize=7)
    fc.title(ax, "Fig. 12: stress-ratio collapse, Bo* = 0, mu = 0.1", len(nc))
    fc.save(fig, "fig12_stress_ratio_collapse.png", out)


if __name__ == "__main__":
    fc.run(main)
