"""Fig. 6 redrawn: (a) inertial and (b) quasistatic pressure, DEM against the model terms
Eq. (9) and Eq. (7) with the fitted constants (solid line y = x).

Points are those the calibration assigns to each regime (share >= 0.8 of the term in Eq. 10
under the fitted set, calibration.regime_shares).
Run: python validation/figures/fig06_regime_collapse.py [--out DIR]
"""
import numpy as np
import matplotlib.pyplot as plt

import fig_common as fc
import cohesive_rheology as cr
from cohesive_rheology import calibration as cal


def main(out=fc.FIG_DIR):
    df = fc.dataset()
    fitted, table, note = fc.parameter_sets()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    for ax, term, name in ((axes[0], "inertial", "Eq. (9) inertial"),
                           (axes[1], "quasistatic", "Eq. (7) quasistatic")):
        n = 0
        ps = fitted if fitted is not None else None
        if ps is not None and len(df) and fc.has_all(ps, ("phi_c", "chi", "alpha_inert",
                                                          "eps", "alpha_qs")):
            nc = df[df["bond"].astype(float) == 0.0]
            sh = cal.regime_shares(nc["phi"].to_numpy(float), nc["gamma_hat"].to_numpy(float),
                                   0.0, ps)[term]
            s = nc[sh >= 0.8]
            n = len(s)
            phi = s["phi"].to_numpy(float)
            g = s["gamma_hat"].to_numpy(float)
            if term == "inertial":
                x = cr.p_inertial(phi, g, ps.phi_c, ps.chi, ps.alpha_inert)
            else:
                x = cr.p_quasistatic(phi, ps.phi_c, ps.eps, ps.alpha_qs)
            col = fc.colors(np.round(phi, 4))
            for ph in sorted(col):
                m = np.isclose(phi, ph)
                fc.errorbar(ax, x[m], s["pressure"].to_numpy(float)[m],
                            s["pressure_err"].to_numpy(float)[m], color=col[ph],
                            label=f"phi={ph:g}")
            ax.legend(fontsize=7)
        lim = np.array([1e-7, 1e-1])
        ax.plot(lim, lim, "k-", lw=1)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"model {name} (fitted constants)")
        ax.set_ylabel("DEM p d/k")
        fc.title(ax, f"({'ab'[term == 'quasistatic']}) {name} collapse, mu = 0.1", n)
    fc.save(fig, "fig06_regime_collapse.png", out)


if __name__ == "__main__":
    fc.run(main)
