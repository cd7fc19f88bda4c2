"""Where the local law is ill-posed: cohesive_rheology.well_posedness over (phi, gamma_hat).

For each parameter set (rows: Hookean + vdW, Hertz + vdW, Hookean + Rognon, mu = 0.1, package
constants) and Bo* (columns), every state (phi, gamma_hat) is classed as

* well posed: Barker et al.'s (J. Fluid Mech. 779, 794, 2015) discriminant
  4 nu^2 - 4 nu + eta^2 (1 - nu/2)^2 <= 0 (nu = d ln eta / d ln I at fixed p and Bo*);
* ill posed, monotone: discriminant > 0 with a rising flow curve (d tau / d gamma_hat > 0 at
  fixed p): the rate dependence is too weak (near-Coulomb, the quasistatic and cohesive regimes)
  or too strong;
* banding: d tau / d gamma_hat < 0 at fixed p (non-monotone flow curve; also ill posed).

Writes docs/figures/well_posedness.png and prints the share of each class per panel (over the
log-uniform grid shown). Run: python validation/figures/fig_well_posedness.py [--fast]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

import cohesive_rheology as cr  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "docs" / "figures" / "well_posedness.png"
SETS = (("hookean-vdw", 0.1), ("hertz-vdw", 0.1), ("hookean-rognon", 0.1))
BONDS = (0.0, 5e-6, 5e-5)
CLASSES = ("well posed", "ill posed (monotone)", "banding (d tau/d gamma < 0)")


def classify(phi, g, bond, ps):
    """0 well posed, 1 ill posed with a rising flow curve, 2 falling flow curve."""
    w = cr.well_posedness(phi, g, bond, ps)
    return np.where(w.slope < 0, 2, np.where(w.ill_posed, 1, 0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fast", action="store_true", help="coarse grid (smoke test)")
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args()
    n_phi, n_g = (24, 20) if args.fast else (241, 181)
    phi = np.linspace(0.50, 0.66, n_phi)
    g = np.logspace(-7, -1, n_g)
    P, G = np.meshgrid(phi, g, indexing="ij")
    cmap = ListedColormap(["#d9ead3", "#f4cccc", "#cc0000"])
    fig, axes = plt.subplots(len(SETS), len(BONDS), figsize=(13, 10.5), sharex=True,
                             sharey=True, constrained_layout=True)
    print("share of the (phi, log gamma_hat) grid: well posed / ill posed monotone / banding")
    for row, (name, mu) in enumerate(SETS):
        ps = cr.parameter_set(name, mu=mu)
        for col, bond in enumerate(BONDS):
            ax = axes[row, col]
            cls = classify(P, G, bond, ps)
            ax.pcolormesh(phi, g, cls.T, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest")
            ax.axvline(ps.phi_c, color="k", lw=0.8, ls="--")
            if bond > 0:
                ax.axhline(ps.alpha_4 * np.sqrt(bond), color="k", lw=0.8, ls=":")
            ax.set_yscale("log")
            ax.set_title(f"{name}, mu = {mu:g}, Bo* = {bond:g}", fontsize=9)
            shares = [float(np.mean(cls == k)) for k in range(3)]
            print(f"  {name:15s} Bo* = {bond:7.1e}: " + " / ".join(f"{s:5.3f}" for s in shares))
            if row == len(SETS) - 1:
                ax.set_xlabel(r"$\phi$")
            if col == 0:
                ax.set_ylabel(r"$\hat\gamma$")
    handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(k)) for k in range(3)]
    handles += [plt.Line2D([], [], color="k", ls="--", lw=0.8),
                plt.Line2D([], [], color="k", ls=":", lw=0.8)]
    fig.legend(handles, list(CLASSES) + [r"$\phi_c$", r"$\alpha_4\sqrt{Bo^*}$"],
               loc="outside lower center", ncol=5, fontsize=9)
    fig.suptitle("Local law at fixed pressure: Barker et al. (2015) criterion and flow-curve "
                 "slope (cohesive_rheology.well_posedness)", fontsize=11)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
