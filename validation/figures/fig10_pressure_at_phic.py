"""Fig. 10 redrawn: p d/k against gamma_hat at phi = phi_c for several Bo*, with Eq. (10).

Left: mu = 0.1, phi = 0.614, the fitted (solid) and Table I (dashed) sets.  Right: mu = 0.3 and
0.5 at their Table I phi_c (0.596, 0.587), N = 2000, with Table I completed at that mu (dashed;
alpha_inert and alpha_coh2 fitted to these points with the other Table I constants held).  The
plateau at low gamma_hat is p_coh,2 = alpha_coh2 Bo*^(eps/(eps+chi)) (Eq. 12).  Failed
(inhomogeneous) runs are drawn as crosses and enter no fit.
Run: python validation/figures/fig10_pressure_at_phic.py [--out DIR]
"""
import numpy as np
import matplotlib.pyplot as plt

import fig_common as fc
import cohesive_rheology as cr


def main(out=fc.FIG_DIR):
    df = fc.dataset()
    other = fc.dataset_other()
    fitted, table, note = fc.parameter_sets()
    sub = df[np.isclose(df["phi"].astype(float), 0.614)] if len(df) else df
    bonds = sorted(set(sub["bond"].astype(float))) if len(sub) else [0.0, 1e-3, 1e-2]
    col = fc.colors(bonds)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5))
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
    other_mu(ax2)
    fc.save(fig, "fig10_pressure_at_phic.png", out)


def other_mu(ax):
    """mu = 0.3, 0.5 at Table I's phi_c (N = 2000) with Table I completed at that mu."""
    rows = fc.all_rows()
    g = np.logspace(-5, -0.7, 200)
    n = 0
    for mu, mk in ((0.3, "o"), (0.5, "s")):
        ps = cr.parameter_set("hookean-vdw", mu)
        sub = rows[np.isclose(rows["mu"].astype(float), mu)
                   & np.isclose(rows["phi"].astype(float), ps.phi_c)] if len(rows) else rows
        bonds = sorted(set(sub["bond"].astype(float))) if len(sub) else [0.0, 1e-3, 1e-2]
        col = fc.colors([0.0, 1e-3, 1e-2] + bonds)
        for bo in bonds:
            s = sub[np.isclose(sub["bond"].astype(float), bo)]
            ok = s[s["status"] == "ok"]
            bad = s[s["status"] != "ok"]
            n += len(ok)
            if len(ok):
                fc.errorbar(ax, ok["gamma_hat"], ok["pressure"], ok["pressure_err"],
                            color=col[bo], fmt=mk, mfc="none" if mu == 0.5 else None,
                            label=f"mu={mu:g}, phi={ps.phi_c:g}, Bo*={bo:g}")
            if len(bad):
                ax.plot(bad["gamma_hat"], bad["pressure"], "x", color="r", ms=8,
                        label=f"mu={mu:g}, Bo*={bo:g}: failed (inhomogeneous)")
            if ps.complete:
                ax.plot(g, cr.pressure(ps.phi_c, g, bo, ps), "--" if mu == 0.3 else ":",
                        color=col[bo], lw=1.2)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\hat\gamma$")
    ax.set_ylabel("p d/k")
    ax.legend(fontsize=6, title="lines: Table I completed (mu=0.3 dashed, 0.5 dotted)",
              title_fontsize=6)
    fc.title(ax, "Fig. 10 at mu = 0.3, 0.5: phi = phi_c(mu), N = 2000", n)


if __name__ == "__main__":
    fc.run(main)
