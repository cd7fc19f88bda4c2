"""Fig. 9 redrawn: p / Bo* against phi in the cohesive regime (mu = 0.1), with the line
alpha_coh1 |phi - phi_a| / |phi_c - phi| of Eq. (11) (fitted solid, Table I dashed).
Points: cohesive runs with a cohesive (Eq. 11) share >= 0.8 under the fitted set; filled N = 500,
open N = 2000.
Run: python validation/figures/fig09_cohesive_pressure.py [--out DIR]
"""
import numpy as np
import matplotlib.pyplot as plt

import fig_common as fc
import cohesive_rheology as cr
from cohesive_rheology import calibration as cal


def main(out=fc.FIG_DIR):
    df = fc.dataset()
    other = fc.dataset_other()
    fitted, table, note = fc.parameter_sets()
    fig, ax = plt.subplots(figsize=(6.5, 5))
    n = 0
    ref = fitted if fc.has_all(fitted, ("alpha_inert", "alpha_coh2")) else None
    if len(df) and ref is not None:
        co = df[(df["bond"].astype(float) > 0) & (df["phi"].astype(float) < ref.phi_c)]
        if len(co):
            sh = cal.regime_shares(co["phi"].to_numpy(float), co["gamma_hat"].to_numpy(float),
                                   co["bond"].to_numpy(float), ref)["cohesive_1"]
            s = co[sh >= 0.8]
            n = len(s)
            col = fc.colors(s["bond"].astype(float))
            for bo in sorted(col):
                t = s[np.isclose(s["bond"].astype(float), bo)]
                fc.errorbar(ax, t["phi"], t["pressure"] / bo, t["pressure_err"] / bo,
                            color=col[bo], label=f"Bo*={bo:g}, gamma_hat={', '.join(f'{g:g}' for g in sorted(set(t['gamma_hat'])))}")
        co = other[(other["bond"].astype(float) > 0) & (other["phi"].astype(float) < ref.phi_c)] \
            if len(other) else other
        if len(co):
            sh = cal.regime_shares(co["phi"].to_numpy(float), co["gamma_hat"].to_numpy(float),
                                   co["bond"].to_numpy(float), ref)["cohesive_1"]
            s = co[sh >= 0.8]
            n += len(s)
            for bo in sorted(set(s["bond"].astype(float))):
                t = s[np.isclose(s["bond"].astype(float), bo)]
                fc.errorbar(ax, t["phi"], t["pressure"] / bo, t["pressure_err"] / bo,
                            color="C3", fmt="s", mfc="none",
                            label=f"N={fc.N_OTHER}: Bo*={bo:g}, gamma_hat="
                                  f"{', '.join(f'{g:g}' for g in sorted(set(t['gamma_hat'])))}")
    for ps, ls, lab in ((fitted, "-", "fitted"), (table, "--", "Table I")):
        if ps is not None:
            phi = np.linspace(0.46, ps.phi_c - 0.003, 200)  # Eq. (11) diverges at phi_c
            ax.plot(phi, cr.p_cohesive_1(phi, 1.0, ps.phi_c, ps.phi_a, ps.alpha_coh1), ls,
                    color="k", lw=1.2, label=f"Eq. (11), {lab}: phi_a={ps.phi_a:.3f}, "
                    f"alpha_coh1={ps.alpha_coh1:.3g}, phi_c={ps.phi_c:.3f}")
    ax.set_yscale("log")
    ax.set_xlabel("phi")
    ax.set_ylabel("(p d/k) / Bo*")
    ax.legend(fontsize=6)
    fc.title(ax, "Fig. 9: cohesive regime, mu = 0.1; filled N = 500, open N = 2000", n)
    fc.save(fig, "fig09_cohesive_pressure.png", out)


if __name__ == "__main__":
    fc.run(main)
