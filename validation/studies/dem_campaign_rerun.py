"""The calibration campaign rerun with the current engine and error estimator: old against new.

Every ``data/dem`` sweep but ``replicas-mu0.1`` first ran before commit b433889, with the
blocking estimator that is biased low on short series (docs/validation/dem.md, "The old
estimator"), and
with a slower engine (the spring store, cell numbering and list build of 8557b6d-15cc504 and the
blocked pair loop of f5df3ad came after it; the pair loop alone is x1.4 on frozen states).  On
2026-12-12 the sweeps were rerun from their TOML files (same scenes, seeds, run lengths and stop
rules; five TOMLs gained ``transient = "auto"`` entries for the six points that drifted) with
the code of 8cbe2bc; the old rows are kept in ``data/dem_v0/`` for this comparison.

The same seed gives the same initial packing, but the trajectories part after a few thousand
steps (the blocked force loop sums in another order: chaos), so an old and a new run of a scene
are two runs of one state that share their start.  Their difference should be within the
errors of both, the seed-to-seed part of each included as the calibration includes it: each
row's estimator from its code version (``cohesive_rheology.provenance.error_estimator``: ``v0`` for
every old row, ``current`` for every new one), the table's ``current`` entry scaled to the
row's N as 1/N, the ``v0`` entry unscaled, the regime classified under the Table I set of the
row's mu.  The shared start makes the test lenient (the part of the seed-to-seed scatter
that the initial packing fixes cancels in the difference, while the denominator counts it).  Only scenes whose key is in both files
and whose status is ``ok`` in both are compared (the ``transient = "auto"`` reruns have new
keys); ``replicas-mu0.1`` (run after b433889, not rerun) is never compared.  The script prints,
per sweep, the rows and their status, the CPU time and particle-steps per CPU second old and
new, and over the scenes that are good in both: the median ratio new / old of p, the new
relative error over the old, and the z-scores of p with and without the seed part.  Writes
``data/dem_campaign_rerun.json``.

Usage::

    python validation/studies/dem_campaign_rerun.py
"""

from __future__ import annotations

import glob
import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import cohesive_rheology as cr  # noqa: E402
from cohesive_rheology import calibration as cal  # noqa: E402
from cohesive_rheology import sweep as sw  # noqa: E402
from cohesive_rheology.provenance import code_version, error_estimator  # noqa: E402



def error_estimator_of(version: str) -> str:
    """The estimator of a row's errors (:func:`cohesive_rheology.provenance.error_estimator`)."""
    return error_estimator(version, on_unknown="raise")


OLD = ROOT / "data" / "dem_v0"
NEW = ROOT / "data" / "dem"
OUT = ROOT / "data" / "dem_campaign_rerun.json"


#: sweeps never compared: run after b433889 and not rerun
NOT_RERUN = ("replicas-mu0.1",)


def _seed_rel(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Relative seed-to-seed sd of p and eta of every row, as the calibration adds it: the
    estimator from the row's code version, the regime under the Table I set of its mu,
    ``current`` entries scaled to the row's N (calibration.seed_scatter)."""
    d = df.copy()
    d["error_estimator"] = [error_estimator_of(v) for v in d["code_version"]]
    if "bond" not in d:
        d["bond"] = 0.0
    sp, se = np.zeros(len(d)), np.zeros(len(d))
    mus = d["mu"].astype(float).to_numpy()
    for mu in sorted(set(mus)):
        sel = np.isclose(mus, mu)
        _, sp[sel], se[sel] = cal.seed_scatter(d[sel], cr.parameter_set("hookean-vdw", mu))
    return sp, se


def _side(m: pd.DataFrame, cols, suffix: str, other) -> pd.DataFrame:
    """One side of ``old.merge(new, on="key", suffixes=("_old", "_new"))`` with its own column
    names: a column of both frames carries the suffix, one of this frame only does not."""
    return pd.DataFrame({c: m[c + suffix] if (c != "key" and c in other) else m[c]
                         for c in cols}, index=m.index)


def _z(a: pd.Series, ea: pd.Series, b: pd.Series, eb: pd.Series) -> np.ndarray:
    return ((b - a) / np.sqrt(ea ** 2 + eb ** 2)).to_numpy(float)


def compare() -> dict:
    out: dict = {"script": "validation/studies/dem_campaign_rerun.py",
                 "code_version": code_version(),
                 "sweeps": {}}
    zs_own, zs_all, ratios, err_ratios = [], [], [], []
    tot = {"old_cpu": 0.0, "new_cpu": 0.0, "old_ps": 0.0, "new_ps": 0.0}
    for f in sorted(glob.glob(str(OLD / "*.csv"))):
        name = Path(f).stem
        nf = NEW / f"{name}.csv"
        if name in NOT_RERUN:
            print(f"{name}: not rerun, skipped")
            continue
        if not nf.exists():
            print(f"{name}: no new CSV, skipped")
            continue
        old, new = pd.read_csv(f), pd.read_csv(nf)
        co, cn = sw.campaign_cost(old), sw.campaign_cost(new)
        for k, c in (("old", co), ("new", cn)):
            tot[f"{k}_cpu"] += c["cpu_time"]
            tot[f"{k}_ps"] += c["particle_steps"]
        m = old.merge(new, on="key", suffixes=("_old", "_new"))
        good = m[(m["status_old"] == "ok") & (m["status_new"] == "ok")]
        g_old = _side(good, old.columns, "_old", set(new.columns))
        g_new = _side(good, new.columns, "_new", set(old.columns))
        est_old = sorted({error_estimator_of(v) for v in g_old["code_version"]})
        est_new = sorted({error_estimator_of(v) for v in g_new["code_version"]})
        sp_o, se_o = _seed_rel(g_old)
        sp_n, se_n = _seed_rel(g_new)
        po, pn = good["pressure_old"], good["pressure_new"]
        eo, en = good["pressure_err_old"], good["pressure_err_new"]
        z_own = _z(po, eo, pn, en)
        z_all = _z(po, np.hypot(eo, sp_o * po), pn, np.hypot(en, sp_n * pn))
        zs_own += list(z_own)
        zs_all += list(z_all)
        ratios += list((pn / po).to_numpy(float))
        err_ratios += list((en / pn / (eo / po)).to_numpy(float))
        rec = {
            "rows_old": len(old), "rows_new": len(new),
            "status_old": {k: int(v) for k, v in old["status"].value_counts().items()},
            "status_new": {k: int(v) for k, v in new["status"].value_counts().items()},
            "code_versions_old": sorted(set(old["code_version"].astype(str))),
            "code_versions_new": sorted(set(new["code_version"].astype(str))),
            "cpu_s_old": co["cpu_time"], "cpu_s_new": cn["cpu_time"],
            "particle_steps_old": co["particle_steps"], "particle_steps_new": cn["particle_steps"],
            "particle_steps_per_cpu_s_old": co["particle_steps_per_cpu_s"],
            "particle_steps_per_cpu_s_new": cn["particle_steps_per_cpu_s"],
            "matched_good": len(good),
            "error_estimator_old": est_old, "error_estimator_new": est_new,
            "p_ratio_median": float(np.median(pn / po)) if len(good) else math.nan,
            "rel_err_ratio_median": (float(np.median(en / pn / (eo / po))) if len(good)
                                     else math.nan),
            "z_own_rms": float(np.sqrt(np.mean(z_own ** 2))) if len(good) else math.nan,
            "z_with_seed_rms": float(np.sqrt(np.mean(z_all ** 2))) if len(good) else math.nan,
            "not_ok_new": [{"phi": float(r["phi"]), "gamma_hat": float(r["gamma_hat"]),
                            "bond": float(r.get("bond", 0.0)), "mu": float(r["mu"]),
                            "n_particles": int(r["n_particles"]), "status": r["status"],
                            "failure": str(r.get("failure", ""))[:160]}
                           for _, r in new[new["status"] != "ok"].iterrows()],
        }
        out["sweeps"][name] = rec
        print(f"{name:28s} rows {len(old):3d} -> {len(new):3d}  ok {rec['status_old'].get('ok', 0)}"
              f" -> {rec['status_new'].get('ok', 0)}  CPU {co['cpu_time']:7.0f} -> "
              f"{cn['cpu_time']:6.0f} s  ps/CPU s {co['particle_steps_per_cpu_s']:.3g} -> "
              f"{cn['particle_steps_per_cpu_s']:.3g}  p new/old {rec['p_ratio_median']:.3f}  "
              f"rms z {rec['z_own_rms']:.2f} (own) {rec['z_with_seed_rms']:.2f} (+ seed)")
    zo, za = np.asarray(zs_own), np.asarray(zs_all)
    out["all"] = {
        "matched_good": int(zo.size),
        "p_ratio_median": float(np.median(ratios)),
        "p_ratio_p16_p84": [float(np.percentile(ratios, 16)), float(np.percentile(ratios, 84))],
        "rel_err_ratio_median": float(np.median(err_ratios)),
        "z_own_rms": float(np.sqrt(np.mean(zo ** 2))),
        "z_own_frac_above_2": float(np.mean(np.abs(zo) > 2)),
        "z_own_frac_above_3": float(np.mean(np.abs(zo) > 3)),
        "z_with_seed_rms": float(np.sqrt(np.mean(za ** 2))),
        "z_with_seed_frac_above_2": float(np.mean(np.abs(za) > 2)),
        "z_with_seed_frac_above_3": float(np.mean(np.abs(za) > 3)),
        "z_with_seed_mean": float(np.mean(za)),
        "z_with_seed_mean_err": float(np.std(za, ddof=1) / math.sqrt(za.size)),
        **tot,
        "particle_steps_per_cpu_s_old": tot["old_ps"] / tot["old_cpu"],
        "particle_steps_per_cpu_s_new": tot["new_ps"] / tot["new_cpu"],
    }
    a = out["all"]
    print(f"all: {a['matched_good']} scenes good in both; p new/old median "
          f"{a['p_ratio_median']:.3f} (16-84 %: {a['p_ratio_p16_p84'][0]:.3f}-"
          f"{a['p_ratio_p16_p84'][1]:.3f}); relative error new/old median "
          f"{a['rel_err_ratio_median']:.2f}")
    print(f"  z (own errors): rms {a['z_own_rms']:.2f}, |z| > 2 in "
          f"{100 * a['z_own_frac_above_2']:.0f} %, > 3 in {100 * a['z_own_frac_above_3']:.0f} %")
    print(f"  z (+ seed part): rms {a['z_with_seed_rms']:.2f}, |z| > 2 in "
          f"{100 * a['z_with_seed_frac_above_2']:.0f} %, > 3 in "
          f"{100 * a['z_with_seed_frac_above_3']:.0f} % (Gaussian: 4.6 %, 0.27 %); mean z "
          f"{a['z_with_seed_mean']:+.2f} ± {a['z_with_seed_mean_err']:.2f}")
    print(f"  CPU {a['old_cpu']:.0f} -> {a['new_cpu']:.0f} s; particle-steps "
          f"{a['old_ps']:.3g} -> {a['new_ps']:.3g}; per CPU s "
          f"{a['particle_steps_per_cpu_s_old']:.3g} -> {a['particle_steps_per_cpu_s_new']:.3g}")
    return out


def _finite(x):
    """nan -> None (null), so that the file is strict JSON."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def main() -> int:
    if not any(OLD.glob("*.csv")):
        raise SystemExit(f"no old rows in {OLD}")
    out = compare()
    OUT.write_text(json.dumps(_finite(out), indent=1, allow_nan=False) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
