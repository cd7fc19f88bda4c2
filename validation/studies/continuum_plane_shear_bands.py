"""Shear banding in plane shear: mesh dependence of the local model, mesh convergence with the
gradient term, and the effect of the gamma_hat -> 0 regularisation.

Case (docs/validation/continuum.md): hertz-vdw mu = 0.1 with the Table I value alpha_4 = 0.1
(modified set; with the published alpha_4 = 3 the fixed-pressure flow curve is monotone),
Bo* = 1e-5, imposed load p = 0.68 Bo*, U/H = 2e-4, H = 100 d, half-cosine perturbation 1e-2 of the
homogeneous state, integrated in time (implicit Newton, adaptive dt) until steady and checked
linearly stable. Regularisation gamma_r = 1e-3 U/H unless stated.

Prints, per run: selected stress S/p (against the equal-area value), flowing/static band widths
and rates, interface (10-90 %) width, number of interfaces, wall time. Writes
data/continuum_plane_shear_bands.csv (with provenance) and .npz (profiles), and
docs/figures/continuum_plane_shear_mesh.png.

Run: python validation/studies/continuum_plane_shear_bands.py [--quick | --figure-only | --wide]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")          # one core
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

import cohesive_rheology as cr
from cohesive_rheology.continuum import equal_area_bands, solve_plane_shear_scaled
from cohesive_rheology.provenance import code_version

ROOT = Path(__file__).resolve().parents[2]
PS4 = dataclasses.replace(cr.parameter_set("hertz-vdw", mu=0.1), alpha_4=0.1,
                          name="hertz-vdw mu=0.1 with alpha_4=0.1 (Table I value; modified)")
CASE = dict(gap_hat=100.0, gamma_mean=2e-4, bond=1e-5, p_hat=6.8e-6)


def run(model: str, n: int, xi: float, reg: float = 1e-3) -> tuple[dict, dict]:
    t0 = time.perf_counter()
    r = solve_plane_shear_scaled(PS4, xi_d=xi, n_cells=n, regularization=reg, **CASE)
    wall = time.perf_counter() - t0
    b = r.bands
    gm, p = CASE["gamma_mean"], CASE["p_hat"]
    row = dict(model=model, n_cells=n, xi_d=xi, regularization=reg, dz_d=CASE["gap_hat"] / n,
               S_over_p=float(np.mean(r.s_hat)) / p, stress_spread=r.info["stress_spread"],
               width_high_d=b["width_high"], width_low_d=b["width_low"],
               gamma_high_over_gm=b["gamma_high"] / gm, gamma_low_over_gm=b["gamma_low"] / gm,
               interface_width_d=b["interface_width"], n_interfaces=b["n_interfaces"],
               max_growth_rate_over_gm=r.info["max_growth_rate"], strain=r.info["strain"],
               steps=r.info["steps"], newton_iterations=r.info["newton_iterations"],
               rejected=r.info["rejected"], wall_time_s=wall)
    print(f"{model:8s} N={n:4d} xi={xi:g} reg={reg:g}: S/p={row['S_over_p']:.6f} "
          f"w_high={b['width_high']:.3f} d w_low={b['width_low']:.3f} d "
          f"g_high={row['gamma_high_over_gm']:.4f} g_low={row['gamma_low_over_gm']:.5f} gm "
          f"interface={b['interface_width']:.3f} d n_int={b['n_interfaces']} "
          f"growth={row['max_growth_rate_over_gm']:.2e} steps={r.info['steps']} "
          f"wall={wall:.1f} s", flush=True)
    prof = dict(z=r.z_hat, gamma=r.gamma_hat, u=r.u_hat, phi=r.phi, s=r.s_hat)
    return row, prof


def main(quick: bool = False) -> None:
    import pandas as pd

    ea = equal_area_bands(PS4, CASE["p_hat"], CASE["bond"], 1e-3 * CASE["gamma_mean"], 1.6e-3)
    gm, p = CASE["gamma_mean"], CASE["p_hat"]
    print(f"equal-area (Maxwell) prediction: S/p = {ea['S'] / p:.6f}, gamma_low = "
          f"{ea['gamma_low'] / gm:.5f} gm, gamma_high = {ea['gamma_high'] / gm:.4f} gm, "
          f"spinodal stresses {ea['tau_min'] / p:.5f}-{ea['tau_peak'] / p:.5f}")
    rows, profs = [], {}
    grad_n = (25, 50, 100, 200) if quick else (25, 50, 100, 200, 400, 800)
    local_n = (25, 50, 100) if quick else (25, 50, 100, 200)
    for n in grad_n:
        row, prof = run("gradient", n, 2.0)
        rows.append(row)
        profs[f"gradient_{n}"] = prof
    for n in local_n:
        row, prof = run("local", n, 0.0)
        rows.append(row)
        profs[f"local_{n}"] = prof
    for reg in (2e-3, 5e-4, 2.5e-4):
        row, prof = run("gradient", 100, 2.0, reg)
        rows.append(row)
        profs[f"gradient_100_reg{reg:g}"] = prof
    df = pd.DataFrame(rows)
    meta = dict(code_version=code_version(), engine="fipy (implicit Euler, Newton, adaptive dt)",
                params=PS4.name, case=CASE, perturbation="half cosine 1e-2", seed=None,
                equal_area=dict(S_over_p=ea["S"] / p, gamma_low_over_gm=ea["gamma_low"] / gm,
                                gamma_high_over_gm=ea["gamma_high"] / gm),
                machine="2-core box shared with other jobs; OMP/BLAS threads = 1")
    out = ROOT / "data" / "continuum_plane_shear_bands.csv"
    with open(out, "w") as f:
        f.write("# " + json.dumps(meta) + "\n")
        df.to_csv(f, index=False)
    np.savez_compressed(ROOT / "data" / "continuum_plane_shear_bands.npz",
                        **{f"{k}__{q}": v for k, d in profs.items() for q, v in d.items()})
    # regularisation effect, stated against gamma_r = 1e-3 U/H (same mesh)
    base = df[(df.model == "gradient") & (df.n_cells == 100) & (df.regularization == 1e-3)].iloc[0]
    for _, rr in df[(df.n_cells == 100) & (df.regularization != 1e-3)].iterrows():
        print(f"regularisation {rr.regularization:g} vs 1e-3: dS/S = "
              f"{rr.S_over_p / base.S_over_p - 1:+.2e}, d w_high/w_high = "
              f"{rr.width_high_d / base.width_high_d - 1:+.2e}, d g_high/g_high = "
              f"{rr.gamma_high_over_gm / base.gamma_high_over_gm - 1:+.2e}, g_low/gm "
              f"{rr.gamma_low_over_gm:.2e}")
    figure(df, profs, ea)
    print("wrote", out, "and docs/figures/continuum_plane_shear_mesh.png")


def wide() -> None:
    """H = 400 d, N = 400, xi = 2 d: wide enough for a flowing plateau (band >> 9 xi)."""
    import pandas as pd

    global CASE
    CASE = {**CASE, "gap_hat": 400.0}
    ea = equal_area_bands(PS4, CASE["p_hat"], CASE["bond"], 1e-3 * CASE["gamma_mean"], 1.6e-3)
    row, prof = run("gradient", 400, 2.0)
    row["gap_hat"] = 400.0
    row["S_over_p_equal_area"] = ea["S"] / CASE["p_hat"]
    row["gamma_high_equal_area_over_gm"] = ea["gamma_high"] / CASE["gamma_mean"]
    meta = dict(code_version=code_version(), engine="fipy", params=PS4.name, case=CASE,
                perturbation="half cosine 1e-2", seed=None)
    out = ROOT / "data" / "continuum_plane_shear_bands_wide.csv"
    with open(out, "w") as f:
        f.write("# " + json.dumps(meta) + "\n")
        pd.DataFrame([row]).to_csv(f, index=False)
    print(f"equal area S/p = {ea['S'] / CASE['p_hat']:.6f}, gamma_high = "
          f"{ea['gamma_high'] / CASE['gamma_mean']:.4f} gm; wrote {out}")


def figure(df, profs, ea):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gm, p, H = CASE["gamma_mean"], CASE["p_hat"], CASE["gap_hat"]
    fig, ax = plt.subplots(1, 4, figsize=(16, 4))
    off = 0.0
    for k, d in profs.items():
        if "reg" in k or not k.startswith("local"):
            continue
        n = k.split("_")[1]
        ax[0].plot(d["gamma"] / gm + off, d["z"] / H, lw=0.8, drawstyle="steps-mid",
                   label=f"N={n} (+{off:g})")
        off += 2.2
    for k, d in profs.items():
        if "reg" in k or not k.startswith("gradient"):
            continue
        n = k.split("_")[1]
        ax[1].plot(d["gamma"] / gm, d["z"] / H, lw=1.0, label=f"N={n}")
    ax[0].set_title("local model (xi = 0): one-cell interfaces", fontsize=9)
    ax[1].set_title("gradient model, xi = 2 d: mesh-converged", fontsize=9)
    for a in ax[:2]:
        a.set_xlabel("gamma / gamma_mean")
        a.set_ylabel("z / H")
        a.legend(fontsize=7)
    g = df[(df.model == "gradient") & (df.regularization == 1e-3)]
    loc = df[df.model == "local"]
    ax[2].plot(g.n_cells, g.S_over_p, "o-", label="gradient xi=2d")
    ax[2].plot(loc.n_cells, loc.S_over_p, "s-", label="local")
    ax[2].axhline(ea["S"] / p, color="k", ls="--", lw=0.8, label="equal area")
    ax[2].axhline(ea["tau_min"] / p, color="gray", ls=":", lw=0.8, label="lower spinodal")
    ax[2].set_xscale("log")
    ax[2].set_xlabel("cells N (H = 100 d)")
    ax[2].set_ylabel("selected stress S / p")
    ax[2].legend(fontsize=7)
    ax[3].loglog(g.n_cells, g.interface_width_d, "o-", label="gradient: 10-90 % width [d]")
    ax[3].loglog(loc.n_cells, loc.interface_width_d, "s-", label="local: 10-90 % width [d]")
    ax[3].loglog(loc.n_cells, loc.n_interfaces, "s--", label="local: number of interfaces")
    ax[3].loglog(loc.n_cells, 0.8 * H / loc.n_cells, "k:", lw=0.8, label="0.8 dz")
    ax[3].set_xlabel("cells N")
    ax[3].legend(fontsize=7)
    for a in ax[2:]:
        a.set_xticks([25, 50, 100, 200, 400, 800])
        a.set_xticklabels(["25", "50", "100", "200", "400", "800"])
        a.minorticks_off()
    fig.suptitle(f"plane shear, {PS4.name}, Bo*=1e-5, p=0.68 Bo*, U/H=2e-4, H=100 d",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "figures" / "continuum_plane_shear_mesh.png", dpi=120)
    plt.close(fig)


def figure_from_files():
    import pandas as pd

    df = pd.read_csv(ROOT / "data" / "continuum_plane_shear_bands.csv", comment="#")
    z = np.load(ROOT / "data" / "continuum_plane_shear_bands.npz")
    profs = {}
    for key in z.files:
        k, q = key.split("__")
        profs.setdefault(k, {})[q] = z[key]
    ea = equal_area_bands(PS4, CASE["p_hat"], CASE["bond"], 1e-3 * CASE["gamma_mean"], 1.6e-3)
    figure(df, profs, ea)


if __name__ == "__main__":
    if "--figure-only" in sys.argv:
        figure_from_files()
    elif "--wide" in sys.argv:
        wide()
    else:
        main(quick="--quick" in sys.argv)
