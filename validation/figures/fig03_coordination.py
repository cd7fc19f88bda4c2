"""Fig. 3 redrawn: coordination number Z against gamma_hat at phi = 0.62 and 0.59 for several
Bo*, and (c) the collapse Z - Z(Bo* = 0) against gamma_hat / sqrt(Bo*) at phi = 0.59.
The paper has no model for Z: data only.
Run: python validation/figures/fig03_coordination.py [--out DIR]
"""
import numpy as np
import matplotlib.pyplot as plt

import fig_common as fc


def main(out=fc.FIG_DIR):
    df = fc.dataset()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.3))
    n_total = 0
    for ax, phi in zip(axes[:2], (0.62, 0.59)):
        sub = df[np.isclose(df["phi"].astype(float), phi)] if len(df) else df
        n_total += len(sub)
        bonds = sorted(set(sub["bond"].astype(float))) if len(sub) else []
        col = fc.colors(bonds or [0])
        for bo in bonds:
            s = sub[np.isclose(sub["bond"].astype(float), bo)].sort_values("gamma_hat")
            fc.errorbar(ax, s["gamma_hat"], s["coordination"], s.get("coordination_err",
                        0 * s["coordination"]), color=col[bo], label=f"Bo*={bo:g}", fmt="o-")
        ax.set_xscale("log")
        ax.set_xlabel(r"$\hat\gamma$")
        ax.set_ylabel("Z")
        fc.title(ax, f"phi = {phi}", len(sub))
        if bonds:
            ax.legend(fontsize=7)
    ax = axes[2]
    sub = df[np.isclose(df["phi"].astype(float), 0.59)] if len(df) else df
    nc = sub[sub["bond"].astype(float) == 0] if len(sub) else sub
    n_c = 0
    if len(nc):
        for bo in sorted(set(sub["bond"].astype(float)) - {0.0}):
            s = sub[np.isclose(sub["bond"].astype(float), bo)].sort_values("gamma_hat")
            z0 = np.interp(np.log(s["gamma_hat"]), np.log(nc.sort_values("gamma_hat")["gamma_hat"]),
                           nc.sort_values("gamma_hat")["coordination"])
            ax.plot(s["gamma_hat"] / np.sqrt(bo), s["coordination"] - z0, "o-",
                    label=f"Bo*={bo:g}")
            n_c += len(s)
        ax.legend(fontsize=7)
    ax.set_xscale("log")
    ax.set_xlabel(r"$\hat\gamma/\sqrt{Bo^*}$")
    ax.set_ylabel("Z - Z(Bo*=0)")
    fc.title(ax, "collapse, phi = 0.59 (Z(Bo*=0) interpolated in log gamma_hat)", n_c)
    fc.save(fig, "fig03_coordination.png", out)


if __name__ == "__main__":
    fc.run(main)
