"""A short DEM run drawn against the closures (part of ``cohesive-rheology demo``).

Hertz contact with van der Waals cohesion at mu = 0.1 (the parameter set of Sec. VI that the
paper gives completely): a few shear rates at one volume fraction and Bond number, run with the
built-in engine, plotted over ``cohesive_rheology.pressure`` and ``stress_ratio`` with
``parameter_set("hertz-vdw", mu=0.1)``.  Pressures in units of k (Hertz scaling).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np

from ..provenance import code_version
from .result import ShearResult
from .scene import Scene

__all__ = ["run_demo", "DEMO_PHI", "DEMO_BOND", "DEMO_MU"]

DEMO_PHI = 0.58
DEMO_BOND = 1e-4
DEMO_MU = 0.1


def _runs(quick: bool, progress: bool) -> list[ShearResult]:
    from . import run

    if quick:
        rates, n, strain, avg = (3e-4, 1e-3, 3e-3, 1e-2, 3e-2), 500, 3.0, 1.5
    else:
        rates, n, strain, avg = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2), 2000, 5.0, 3.0
    out = []
    for g in rates:
        sc = Scene(phi=DEMO_PHI, gamma_hat=g, mu=DEMO_MU, contact="hertz", cohesion="vdw",
                   bond=DEMO_BOND, n_particles=n, seed=1)
        out.append(run(sc, strain=strain, average_strain=avg, progress=progress))
    return out


def run_demo(outdir: Path, quick: bool = True, progress: bool = False) -> list[Path]:
    """Run the DEM at one state point (a few shear rates) and draw it against the closures.

    Parameters
    ----------
    outdir : Path
        Folder for the outputs (created).
    quick : bool
        True: N = 500, five rates, about 20 s on one core.  False: N = 2000, six rates down to
        gamma_hat = 1e-4, several minutes.
    progress : bool
        Show tqdm bars.

    Returns
    -------
    list of Path
        The figure (PNG) and the CSV of the DEM averages with provenance (JSON sidecar).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import cohesive_rheology as cr

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    res = _runs(quick, progress)
    ps = cr.parameter_set("hertz-vdw", mu=DEMO_MU)
    g = np.logspace(-4.5, -1, 200)

    fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.8))
    ax = axes[0]
    ax.loglog(g, cr.pressure(DEMO_PHI, g, DEMO_BOND, ps), "C0-",
              label=f"closure, Bo* = {DEMO_BOND:g}")
    ax.loglog(g, cr.pressure(DEMO_PHI, g, 0.0, ps), "C7--", label="closure, Bo* = 0")
    ax.errorbar([r.scene.gamma_hat for r in res], [r.pressure for r in res],
                yerr=[r.pressure_err for r in res], fmt="o", color="C3", mfc="none",
                label="built-in DEM")
    ax.set_xlabel(r"$\hat{\gamma}$")
    ax.set_ylabel(r"$p / k$ (Hertz)")
    ax.set_title(rf"$\phi$ = {DEMO_PHI}, $\mu$ = {DEMO_MU}, Hertz + vdW")
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.semilogx(g, cr.stress_ratio(DEMO_PHI, g, DEMO_BOND, ps), "C0-", label="closure")
    ax.semilogx(g, cr.stress_ratio(DEMO_PHI, g, 0.0, ps), "C7--", label="closure, Bo* = 0")
    ax.errorbar([r.scene.gamma_hat for r in res], [r.stress_ratio for r in res],
                yerr=[r.stress_ratio_err for r in res], fmt="o", color="C3", mfc="none",
                label="built-in DEM")
    ax.set_xlabel(r"$\hat{\gamma}$")
    ax.set_ylabel(r"$\eta = \tau / p$")
    ax.legend(fontsize=8)
    n = res[0].scene.n_particles
    fig.suptitle(f"DEM (N = {n}, {'quick' if quick else 'full'}) against parameter set "
                 "hertz-vdw, mu = 0.1", fontsize=9)
    fig.tight_layout()
    fig_path = outdir / "dem_demo_hertz_vdw.png"
    fig.savefig(fig_path, dpi=130)
    plt.close(fig)

    csv_path = outdir / "dem_demo_hertz_vdw.csv"
    rows = [r.to_row() for r in res]
    for row, r in zip(rows, res):
        row["closure_pressure"] = float(cr.pressure(r.scene.phi, r.scene.gamma_hat, r.scene.bond, ps))
        row["closure_stress_ratio"] = float(
            cr.stress_ratio(r.scene.phi, r.scene.gamma_hat, r.scene.bond, ps))
    keys = list(rows[0])
    with open(csv_path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    meta_path = outdir / "dem_demo_hertz_vdw.json"
    meta_path.write_text(json.dumps({
        "source": "cohesive_rheology.dem.demo.run_demo",
        "engine": "builtin",
        "code_version": code_version(),
        "quick": quick,
        "parameter_set": "hertz-vdw, mu=0.1",
        "wall_time_s": time.perf_counter() - t0,
        "units": "pressure in k (Hertz), shear rate gamma_hat = gdot d / sqrt(k / rho_s)",
    }, indent=2))
    return [fig_path, csv_path, meta_path]
