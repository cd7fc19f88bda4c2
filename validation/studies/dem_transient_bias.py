"""Does the slow inertial transient bias the calibration's inertial data?

docs/validation/dem.md ("Transients") shows on 24 replicas at phi 0.55, gamma_hat 1e-2 (N = 500)
that the
ensemble p still falls by about 3 % after strain 2, below what a single run's drift test can
resolve.  The calibration's inertial runs (``data/dem/inertial-mu0.1.csv``, seed 1) average after
a 2-strain transient.  This script compares them, state by state, with the same states run after
a 6-strain transient (``data/transient_bias/inertial-mu0.1-transient6.toml``), and, where they
exist, with seeds 2-5 of the same states run both ways
(``data/transient_bias/inertial-mu0.1-seeds-transient{2,6}.toml``): pairs of runs of one packing
(one state, one seed), whose averaging windows (strains 2-4 and 6-8) do not overlap.

Prints per pair p(2) and p(6) with errors, their ratio and z-score, the error-weighted mean
log-ratio (seed 1 alone and all seeds), and alpha_inert (Eq. 9, phi_c and chi held at the N = 500
fit) refitted to each set: seed by seed (the mean and scatter of the per-seed ratios
alpha(6)/alpha(2), paired by packing, are the figure to quote) and to the seeds pooled per state
(``calibration.replica_errors``); writes ``data/transient_bias/summary.json``.

Usage::

    cohesive-rheology sweep data/transient_bias/inertial-mu0.1-transient6.toml --workers 1
    cohesive-rheology sweep data/transient_bias/inertial-mu0.1-seeds-transient2.toml   # optional
    cohesive-rheology sweep data/transient_bias/inertial-mu0.1-seeds-transient6.toml   # optional
    python validation/studies/dem_transient_bias.py
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

import cohesive_rheology as cr
from cohesive_rheology import calibration as cal

ROOT = Path(__file__).resolve().parents[2]
ORIG = ROOT / "data" / "dem" / "inertial-mu0.1.csv"
LONG = ROOT / "data" / "transient_bias" / "inertial-mu0.1-transient6.csv"
SEEDS2 = ROOT / "data" / "transient_bias" / "inertial-mu0.1-seeds-transient2.csv"
SEEDS6 = ROOT / "data" / "transient_bias" / "inertial-mu0.1-seeds-transient6.csv"
FIT = ROOT / "data" / "fits" / "hookean-vdw-mu0.1-N500.json"
OUT = ROOT / "data" / "transient_bias" / "summary.json"
KEY = ["phi", "gamma_hat"]
PAIR = KEY + ["seed"]


def _good(paths: list[Path]) -> pd.DataFrame:
    """Good noncohesive Hookean rows with a fixed transient (a ``transient = "auto"`` rerun of
    a drifting point averages after a moved start: not a 2-strain run)."""
    df = cal.good_points(cal.load_dataset([p for p in paths if p.exists()]), mu=0.1, contact="hookean")
    df = df[df["bond"].astype(float) == 0.0]
    if "transient" in df:
        df = df[df["transient"].fillna("fixed").astype(str) == "fixed"]
    return df


def _pair_stats(m: pd.DataFrame) -> dict:
    """Error-weighted mean of ln p(6)/p(2) over the pairs of ``m``, its error and the reduced
    chi-square about it (the two runs of a pair share the packing and the first strains, but
    their averaging windows do not overlap: errors combined as independent)."""
    r = m["pressure_6"] / m["pressure_2"]
    rel = np.hypot(m["pressure_err_2"] / m["pressure_2"], m["pressure_err_6"] / m["pressure_6"])
    w = 1.0 / rel ** 2
    mean_log = float(np.sum(w * np.log(r)) / np.sum(w))
    mean_log_err = float(1.0 / math.sqrt(np.sum(w)))
    chi2 = float(np.sum(((np.log(r) - mean_log) / rel) ** 2) / max(len(m) - 1, 1))
    return {"n_pairs": int(len(m)), "mean_ratio": math.exp(mean_log),
            "mean_log_ratio_err": mean_log_err, "redchi_about_mean": chi2,
            # the error scaled by sqrt(reduced chi-square) where the ratios scatter more than
            # their errors (the transient differs from state to state)
            "mean_log_ratio_err_scaled": mean_log_err * math.sqrt(max(chi2, 1.0)),
            "ratio": r.to_numpy(), "z": (np.log(r) / rel).to_numpy()}


def _fit(df: pd.DataFrame, ref) -> dict:
    f = cal.fit_inertial(df.reset_index(drop=True), ref, fixed=("phi_c", "chi"))
    return {"alpha_inert": f.values["alpha_inert"], "stderr": f.stderr["alpha_inert"],
            "n_points": f.n_points, "redchi": f.redchi}


def _ratio(f2: dict, f6: dict) -> tuple[float, float]:
    ra = f6["alpha_inert"] / f2["alpha_inert"]
    return ra, ra * math.hypot(f2["stderr"] / f2["alpha_inert"], f6["stderr"] / f6["alpha_inert"])


def main() -> dict:
    if not LONG.exists():
        raise SystemExit(f"{LONG} missing: run `cohesive-rheology sweep {LONG.with_suffix('.toml')}` first")
    a = _good([ORIG, SEEDS2])
    b = _good([LONG, SEEDS6])
    # the states of the 6-strain sweep, every seed run both ways
    m = a.merge(b, on=PAIR, suffixes=("_2", "_6"))
    m = m.sort_values(PAIR).reset_index(drop=True)
    seeds = sorted(int(x) for x in m["seed"].unique())
    st = _pair_stats(m)
    print(f"{'phi':>6} {'gamma_hat':>9} {'seed':>4} {'p(2 strains)':>22} {'p(6 strains)':>22} {'ratio':>7} {'z':>6}")
    for i in range(len(m)):
        print(f"{m.phi[i]:6.3f} {m.gamma_hat[i]:9.1e} {int(m.seed[i]):4d} "
              f"{m.pressure_2[i]:11.4e}±{m.pressure_err_2[i]:8.2e} "
              f"{m.pressure_6[i]:11.4e}±{m.pressure_err_6[i]:8.2e} {st['ratio'][i]:7.3f} {st['z'][i]:6.2f}")
    m1 = m[m["seed"] == 1].reset_index(drop=True)
    st1 = _pair_stats(m1)
    n_states = len(m.drop_duplicates(KEY))
    print(f"seed 1: weighted mean p(6)/p(2) = {st1['mean_ratio']:.4f} ± {st1['mean_log_ratio_err']:.4f} "
          f"({st1['n_pairs']} states, reduced chi-square about the mean {st1['redchi_about_mean']:.2f})")
    print(f"seeds {seeds}: weighted mean p(6)/p(2) = {st['mean_ratio']:.4f} ± {st['mean_log_ratio_err']:.4f} "
          f"({st['n_pairs']} pairs over {n_states} states, reduced chi-square {st['redchi_about_mean']:.2f}; "
          f"scaled by its root: ± {st['mean_log_ratio_err_scaled']:.4f})")
    # the same per state: the seeds' mean log-ratio, its scatter error
    per_state = []
    for (phi, g), grp in m.groupby(KEY):
        lr = np.log(grp["pressure_6"] / grp["pressure_2"]).to_numpy()
        sem = float(np.std(lr, ddof=1) / math.sqrt(len(lr))) if len(lr) > 1 else float("nan")
        per_state.append({"phi": float(phi), "gamma_hat": float(g), "n_seeds": int(len(lr)),
                          "mean_ratio": float(math.exp(lr.mean())), "log_ratio_sem": sem})
        print(f"  state ({phi:.3f}, {g:.0e}): {len(lr)} seeds, p(6)/p(2) = {math.exp(lr.mean()):.4f} "
              f"(ln sem {sem:.4f})")

    ref = cal.fitted_parameter_set(FIT)
    per_seed = []
    for sd in seeds:
        a_s = a[(a["seed"] == sd)].merge(m[m["seed"] == sd][KEY], on=KEY)
        b_s = b[(b["seed"] == sd)].merge(m[m["seed"] == sd][KEY], on=KEY)
        f2, f6 = _fit(a_s, ref), _fit(b_s, ref)
        ra, ra_err = _ratio(f2, f6)
        per_seed.append({"seed": sd, "transient 2": f2, "transient 6": f6,
                         "alpha_inert_ratio": ra, "alpha_inert_ratio_err": ra_err})
        print(f"seed {sd}: alpha_inert {f2['alpha_inert']:.5f} ± {f2['stderr']:.5f} (2 strains, "
              f"{f2['n_points']} points), {f6['alpha_inert']:.5f} ± {f6['stderr']:.5f} (6 strains): "
              f"ratio {ra:.4f} ± {ra_err:.4f}")
    ratios = np.array([x["alpha_inert_ratio"] for x in per_seed])
    paired = {"n_seeds": int(len(ratios)), "mean": float(ratios.mean()),
              "sem": float(ratios.std(ddof=1) / math.sqrt(len(ratios))) if len(ratios) > 1 else float("nan")}
    print(f"alpha_inert(6) / alpha_inert(2), per seed (paired by packing): mean {paired['mean']:.4f} "
          f"± {paired['sem']:.4f} (sem over {paired['n_seeds']} seeds)")
    pooled = {}
    for tag, df in (("transient 2", a), ("transient 6", b)):
        sel = df.merge(m[PAIR], on=PAIR)
        pooled[tag] = _fit(cal.replica_errors(sel, ref), ref)
    ra, ra_err = _ratio(pooled["transient 2"], pooled["transient 6"])
    print(f"seeds pooled per state: alpha_inert {pooled['transient 2']['alpha_inert']:.5f} ± "
          f"{pooled['transient 2']['stderr']:.5f} (2 strains), {pooled['transient 6']['alpha_inert']:.5f} ± "
          f"{pooled['transient 6']['stderr']:.5f} (6 strains): ratio {ra:.4f} ± {ra_err:.4f} "
          f"(errors combined as independent: an upper bound, the pairs share packings)")
    srcs = [p for p in (SEEDS2, SEEDS6) if p.exists()]
    out = {
        "script": "validation/studies/dem_transient_bias.py",
        "code_version": cr.__version__,
        "runs_2": [str(p.relative_to(ROOT)) for p in (ORIG, SEEDS2) if p.exists()],
        "runs_6": [str(p.relative_to(ROOT)) for p in (LONG, SEEDS6) if p.exists()],
        "code_version_runs_6": sorted(set(b["code_version"].astype(str))),
        "code_version_seed_runs": sorted(set(pd.concat([pd.read_csv(p) for p in srcs])["code_version"].astype(str)))
        if srcs else [],
        "wall_time_runs_6_s": float(b["wall_time"].sum()),
        "wall_time_seed_runs_s": float(sum(pd.read_csv(p)["wall_time"].sum() for p in srcs)),
        "phi_c_chi_held_from": str(FIT.relative_to(ROOT)),
        "pairs": [{"phi": float(m.phi[i]), "gamma_hat": float(m.gamma_hat[i]), "seed": int(m.seed[i]),
                   "p_2": float(m.pressure_2[i]), "p_2_err": float(m.pressure_err_2[i]),
                   "p_6": float(m.pressure_6[i]), "p_6_err": float(m.pressure_err_6[i]),
                   "ratio": float(st["ratio"][i]), "z": float(st["z"][i])} for i in range(len(m))],
        "seed1": {k: v for k, v in st1.items() if k not in ("ratio", "z")},
        "all_seeds": {k: v for k, v in st.items() if k not in ("ratio", "z")},
        "per_state": per_state,
        "fits_per_seed": per_seed,
        "alpha_inert_ratio_paired": paired,
        "fits_pooled": pooled, "alpha_inert_ratio_pooled": ra, "alpha_inert_ratio_pooled_err": ra_err,
    }
    OUT.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return out


if __name__ == "__main__":
    main()
