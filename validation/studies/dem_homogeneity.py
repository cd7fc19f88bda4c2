"""Appendix A / Fig. 18 analogue: velocity profiles and the homogeneity verdict of the built-in DEM.

The paper finds inhomogeneous shear at phi ~ 0.51 near the cohesive-inertial transition
(Hookean + vdW, mu = 0.1, Bo* = 5e-6, gamma_hat = 3.16e-4).  That transition sits at
gamma_hat ~ sqrt(Bo*) (paper-notes), so with a larger Bo* = 1e-3 it moves to rates a small
machine affords.  The script runs phi = 0.51 at several rates, plots the time-averaged
velocity profile u_x / (gdot H) against z / H with the linear profile, and prints each run's
verdict and measures (:func:`cohesive_rheology.dem.result.homogeneity`).

Writes ``data/dem_homogeneity.csv`` (+ JSON provenance) and ``docs/figures/dem_homogeneity.png``.

Usage::

    python validation/studies/dem_homogeneity.py          # N = 1000, strain 6 (a few minutes)
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import numpy as np

from cohesive_rheology.dem import Scene, run
from cohesive_rheology.dem.result import HOMOGENEITY_PHI_TOL, HOMOGENEITY_VELOCITY_TOL
from cohesive_rheology.provenance import code_version

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "dem_homogeneity.csv"
META = ROOT / "data" / "dem_homogeneity.json"
FIG = ROOT / "docs" / "figures" / "dem_homogeneity.png"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000, help="particles (default 1000)")
    ap.add_argument("--strain", type=float, default=6.0)
    args = ap.parse_args(argv)
    rates = (1e-2, 3e-3, 1e-3)
    t0 = time.perf_counter()
    results = []
    for g in rates:
        sc = Scene(phi=0.51, gamma_hat=g, mu=0.1, cohesion="vdw", bond=1e-3,
                   n_particles=args.n, seed=3)
        r = run(sc, strain=args.strain, average_strain=args.strain * 2 / 3, progress=False)
        results.append(r)
        print(f"gamma_hat={g:g}: homogeneous={r.homogeneous} velocity measure "
              f"{r.homogeneity_velocity:.3f} (tol {HOMOGENEITY_VELOCITY_TOL}), phi measure "
              f"{r.homogeneity_phi:.3f} (tol {HOMOGENEITY_PHI_TOL}); p={r.pressure:.3g} "
              f"eta={r.stress_ratio:.3f}", flush=True)
    rows = [r.to_row() for r in results]
    DATA.parent.mkdir(parents=True, exist_ok=True)
    with open(DATA, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    META.write_text(json.dumps({
        "script": "validation/studies/dem_homogeneity.py", "engine": "builtin",
        "code_version": code_version(), "strain": args.strain,
        "profiles": {f"{r.scene.gamma_hat:g}": {k: np.asarray(v).tolist() for k, v in r.profiles.items()}
                     for r in results},
        "wall_time_s": time.perf_counter() - t0,
    }, indent=2))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    zz = np.linspace(0, 1, 2)
    axes[0].plot(zz - 0.5, zz, "k:", label="linear")
    for i, r in enumerate(results):
        pr = r.profiles
        axes[0].plot(pr["velocity"], pr["z"], "o-", color=f"C{i}", mfc="none",
                     label=rf"$\hat\gamma$={r.scene.gamma_hat:g} "
                           f"({'homogeneous' if r.homogeneous else 'INHOMOGENEOUS'})")
        axes[1].plot(pr["phi"], pr["z"], "o-", color=f"C{i}", mfc="none")
    axes[0].set_xlabel(r"$u_x / (\dot\gamma H)$")
    axes[0].set_ylabel("z / H")
    axes[0].legend(fontsize=7)
    axes[1].axvline(0.51, color="k", ls=":")
    axes[1].set_xlabel(r"$\phi(z)$")
    fig.suptitle(f"Built-in DEM, phi = 0.51, Hookean + vdW, Bo* = 1e-3, mu = 0.1, N = {args.n} "
                 "(Appendix A / Fig. 18 analogue)", fontsize=9)
    fig.tight_layout()
    FIG.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIG, dpi=120)
    print(f"wrote {DATA}, {META}, {FIG}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
