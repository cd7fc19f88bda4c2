"""The printed Hertz + vdW and Hookean + Rognon sets (Sec. VI) against our DEM, before any fit.

For every good DEM run of the Hertz and Rognon sweeps (``data/dem/hertz-*-mu0.1-N2000.csv``,
``data/dem/rognon-mu0.1-N2000.csv``) and of the older Hertz/Rognon runs (seed replicas of
``data/dem/replicas-mu0.1.csv``, pooled; the engine comparison ``data/dem_vs_lammps.csv``) the
script prints the DEM pressure, the closure's ``cr.pressure(phi, gamma_hat, Bo*, set)`` of the
printed set, their ratio (model / DEM, with the DEM error), the regime whose share of Eq. (10)
is largest under the set, and for noncohesive runs below phi_c the Bagnold coefficient
``p / gamma_hat^2`` (Eq. 22: p / k = alpha_inert gamma_hat^2 / (phi_c - phi)^chi, so at fixed phi
it is rate independent in the inertial regime) beside that of the Hookean DEM at the same state.

It also prints the normal restitution coefficient of a head-on binary collision under the
contact law of Eq. (1) with the damping of Sec. II (``gamma_n / sqrt(k_n / m_eff)`` of the
Hookean e = 0.7), integrated with scipy at a few impact speeds (scaled units): Hertz collisions
are far more elastic than Hookean ones, and more so the slower they are.

Writes ``data/paper_sets_vs_dem.csv`` (one row per state) and prints the tables in Markdown
(``docs/calibration.md``, "Hertz and Rognon sets against the DEM").

Usage::

    python validation/studies/paper_sets_vs_dem.py
"""

from __future__ import annotations

import glob
import math
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

import cohesive_rheology as cr
from cohesive_rheology.calibration import good_points, regime_shares
from cohesive_rheology.dem import Scene

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "data" / "paper_sets_vs_dem.csv"
MU = 0.1


def restitution(v: float, scene: Scene) -> float:
    """Normal restitution of a head-on collision at impact speed ``v`` (scaled units).

    Integrates m_eff x'' = -f(x d/4) (k_n x + gamma_n m_eff x') (Eq. 1, equal spheres,
    f = 1 Hookean or sqrt Hertz) from contact until the overlap returns to zero.
    """
    m, g, r_eff = scene.m_eff, scene.gamma_n, 0.25 * scene.diameter
    hertz = scene.contact == "hertz"

    def rhs(_t, y):
        fac = math.sqrt(max(y[0], 0.0) * r_eff) if hertz else 1.0
        return [y[1], -fac * (scene.k_n * y[0] + g * m * y[1]) / m]

    def separated(_t, y):
        return y[0]

    separated.terminal = True
    separated.direction = -1
    sol = solve_ivp(rhs, [0.0, 1e7], [1e-14, v], events=separated, rtol=1e-10, atol=1e-16,
                    max_step=scene.t_c / 50.0)
    return float(-sol.y_events[0][0][1] / v)


def _rows() -> pd.DataFrame:
    files = sorted(glob.glob(str(ROOT / "data/dem/hertz-*-mu0.1-N2000.csv")))
    files += sorted(glob.glob(str(ROOT / "data/dem/rognon-mu0.1-N2000.csv")))
    frames = []
    for f in files:
        d = pd.read_csv(f)
        d["source"] = Path(f).stem.replace("-mu0.1-N2000", "")
        frames.append(d)
    sweeps = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    sweeps = good_points(sweeps) if len(sweeps) else sweeps
    # the older runs: seed replicas (N = 500, pooled by their scatter) and the engine comparison
    rep = pd.read_csv(ROOT / "data/dem/replicas-mu0.1.csv")
    rep = good_points(rep)
    rep = rep[(rep.contact == "hertz") | (rep.cohesion == "rognon")]
    pooled = []
    for key, g in rep.groupby(["contact", "cohesion", "phi", "gamma_hat", "bond", "n_particles"]):
        row = g.iloc[0].copy()
        row["pressure"] = g.pressure.mean()
        row["pressure_err"] = g.pressure.std(ddof=1) / math.sqrt(len(g))
        row["stress_ratio"] = g.stress_ratio.mean()
        row["source"] = f"replicas-mu0.1, N = 500 ({len(g)} seeds)"
        pooled.append(row)
    lam = pd.read_csv(ROOT / "data/dem_vs_lammps.csv")
    lam = lam[(lam.contact == "hertz") | (lam.cohesion == "rognon")]
    lam = lam[~lam.scene_name.str.contains("long")]
    lam = lam.assign(source="dem_vs_lammps (" + lam.engine + ")")
    out = pd.concat([sweeps, pd.DataFrame(pooled), lam], ignore_index=True)
    if "restitution" in out:
        out["restitution"] = out["restitution"].fillna(0.7)
    return out


def _hookean_bagnold() -> pd.DataFrame:
    files = ["inertial-mu0.1-N2000", "critical-mu0.1-N2000", "quasistatic-mu0.1-N2000"]
    d = pd.concat([pd.read_csv(ROOT / f"data/dem/{f}.csv") for f in files], ignore_index=True)
    d = good_points(d, mu=MU, contact="hookean", cohesion="none")
    return d[d.bond == 0.0]


def compare() -> pd.DataFrame:
    rows = _rows()
    hook = _hookean_bagnold()
    sets = {"hertz": cr.parameter_set("hertz-vdw", mu=MU),
            "rognon": cr.parameter_set("hookean-rognon", mu=MU)}
    out = []
    for _, r in rows.iterrows():
        name = "hertz" if r.contact == "hertz" else "rognon"
        ps = sets[name]
        model = float(cr.pressure(r.phi, r.gamma_hat, r.bond, ps))
        sh = regime_shares(r.phi, r.gamma_hat, r.bond, ps)
        top = max(sh, key=lambda k: float(sh[k]))
        rec = {"set": ps.name, "source": r.source, "phi": r.phi, "gamma_hat": r.gamma_hat,
               "bond": r.bond, "n_particles": int(r.n_particles),
               "restitution": float(r.get("restitution", 0.7)),
               "p_dem": r.pressure, "p_dem_err": r.pressure_err, "p_model": model,
               "ratio": model / r.pressure, "ratio_err": model / r.pressure * r.pressure_err / r.pressure,
               "regime": top, "share": float(sh[top]), "mean_overlap": r.get("mean_overlap", np.nan),
               "eta_dem": r.stress_ratio,
               "eta_model": float(cr.stress_ratio(r.phi, r.gamma_hat, r.bond, ps)),
               "bagnold_dem": np.nan, "bagnold_hookean_dem": np.nan}
        if r.bond == 0.0 and r.phi < ps.phi_c:
            rec["bagnold_dem"] = r.pressure / r.gamma_hat**2
            h = hook[(np.isclose(hook.phi, r.phi)) & (np.isclose(hook.gamma_hat, r.gamma_hat))]
            if len(h):
                rec["bagnold_hookean_dem"] = float(h.pressure.iloc[0]) / r.gamma_hat**2
        out.append(rec)
    return pd.DataFrame(out)


def _fmt(x: float, nd: int = 3) -> str:
    return "-" if not np.isfinite(x) else f"{x:.{nd}g}"


def main() -> None:
    df = compare()
    df.to_csv(OUT, index=False)
    print(f"wrote {OUT.relative_to(ROOT)} ({len(df)} states)\n")
    print("| sweep | scenes | ok | CPU s |\n|---|---|---|---|")
    for f in sorted(glob.glob(str(ROOT / "data/dem/hertz-*-N2000.csv"))
                    + glob.glob(str(ROOT / "data/dem/rognon-mu0.1-N2000.csv"))):
        d = pd.read_csv(f)
        print(f"| `{Path(f).stem}` | {len(d)} | {int((d.status == 'ok').sum())} | {d.cpu_time.sum():.0f} |")
    print()
    print("Sources: `data/dem/<sweep>-mu0.1-N2000.csv`, `data/dem/replicas-mu0.1.csv`, "
          "`data/dem_vs_lammps.csv`\n")
    print("| set | source | phi | gamma_hat | Bo* | e param | DEM p | set p | set / DEM | regime (share) "
          "| DEM p/gamma_hat^2 | Hookean DEM p/gamma_hat^2 | DEM eta | set eta |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for _, r in df.sort_values(["set", "bond", "phi", "gamma_hat"]).iterrows():
        print(f"| {r.set} | {r.source} | {r.phi:g} | {r.gamma_hat:g} | {r.bond:g} | {r.restitution:g} "
              f"| {r.p_dem:.3e} ± {r.p_dem_err / r.p_dem * 100:.1f} % | {r.p_model:.3e} "
              f"| **{r.ratio:.2f}** ± {r.ratio_err:.2f} | {r.regime} ({r.share:.2f}) "
              f"| {_fmt(r.bagnold_dem)} | {_fmt(r.bagnold_hookean_dem)} | {r.eta_dem:.3f} | {r.eta_model:.3f} |")
    h = df[(df.set == "hertz-vdw") & (df.bond == 0.0) & (df.restitution == 0.7)
           & df.source.str.startswith("hertz")]
    inert = h[(h.regime == "inertial") & (h.share >= 0.76) & (h.phi < 0.614)]
    a = inert.bagnold_dem * (0.614 - inert.phi) ** 1.43
    print("\nHertz inertial runs (share >= 0.76): B (0.614 - phi)^1.43 by rate (median, min, max, runs):")
    for g, grp in a.groupby(inert.gamma_hat):
        print(f"  gamma_hat = {g:g}: {grp.median():.3f} ({grp.min():.3f}-{grp.max():.3f}, {len(grp)})")
    crit = h[np.isclose(h.phi, 0.614)].sort_values("gamma_hat")
    if len(crit) >= 2:
        slope = np.polyfit(np.log(crit.gamma_hat), np.log(crit.p_dem), 1)[0]
        print(f"Hertz at phi = 0.614, Bo* = 0: d ln p / d ln gamma_hat = {slope:.3f} over "
              f"{crit.gamma_hat.min():g}..{crit.gamma_hat.max():g} ({len(crit)} runs)")
    sc_h = Scene(phi=0.55, gamma_hat=1e-3, contact="hertz")
    sc_h16 = Scene(phi=0.55, gamma_hat=1e-3, contact="hertz", restitution=0.16)
    sc_k = Scene(phi=0.55, gamma_hat=1e-3, contact="hookean")
    print("\nHead-on restitution coefficient at impact speed v (scaled units, Eq. 1 with the damping of Sec. II):\n")
    speeds = [1e-4, 1e-3, 1e-2, 3e-2, 1e-1]
    print("| contact | restitution parameter | " + " | ".join(f"v = {v:g}" for v in speeds) + " |")
    print("|---|---|" + "---|" * len(speeds))
    for lab, sc in (("Hookean", sc_k), ("Hertz", sc_h), ("Hertz", sc_h16)):
        es = [restitution(v, sc) for v in speeds]
        print(f"| {lab} | {sc.restitution:g} | " + " | ".join(f"{e:.3f}" for e in es) + " |")


if __name__ == "__main__":
    main()
