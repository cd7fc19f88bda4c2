"""Fig. 10 redrawn: p d/k against gamma_hat at phi = 0.614 for several Bo* (mu = 0.1), with
Eq. (10) from the fitted (solid) and Table I (dashed) sets.  The plateau at low gamma_hat is
p_coh,2 = alpha_coh2 Bo*^(eps/(eps+chi)) (Eq. 12).  Run: python validation/fig10_pressure_at_phic.py
"""
import numpy as np
import matplotlib.pyplot as plt

import fig_common as fc
import cohesive_rheology as cr


def main():
    df = fc.dataset()
    other = fc.dataset_other()
    fitted, table, note = fc.parameter_sets()
    sub = df[np.isclose(df["phi"].astype(float), 0.614)] if len(df) else df
    bonds = sorted(set(sub["bond"].astype(float))) if len(sub) else [0.0, 1e-3, 1e-2]
    col = fc.colors(bonds)
    fig, ax = plt.subplots(figsize=(7, 5))
    g = np.logspace(-5, -0.7, 200)
    for bo in bonds:
        s = sub[np.isclose(sub["bond"].astype(float), bo)] if len(sub) else sub
        if len(s):
            fc.errorbar(ax, s["gamma_hat"], s["pressure"], s["pressure_err"], color=col[bo],
                        label=f"Bo*={bo:g}")
        o = other[np.isclose(other["phi"].astype(float), 0.614)
                  & np.isclose(other["bond"].astype(float), bo)] if len(other) else other
        if len(o):
            fc.errorbar(ax, o["gamma_hat"], o["pressure"], o["pressure_err"], color=col[bo],
                        mfc="none", fmt="s", label=f"Bo*={bo:g}, N={fc.N_OTHER}")
        fc.model_lines(ax, lambda x, ps, bo=bo: cr.pressure(0.614, x, bo, ps), g, fitted, table, note,
                       col[bo])
        ax.axvline(0.1 * np.sqrt(bo), color=col[bo], lw=0.5, ls=":") if bo > 0 else None
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\hat\gamma$ (dotted: $\alpha_4\sqrt{Bo^*}$)")
    ax.set_ylabel("p d/k")
    fc.style_legend(ax, note, ncol=2)
    fc.title(ax, "Fig. 10: phi = 0.614, mu = 0.1; filled N = 500, open N = 2000", len(sub))
    fc.save(fig, "fig10_pressure_at_phic.png")


if __name__ == "__main__":
    main()
