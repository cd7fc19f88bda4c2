"""Do pooled replica errors predict the scatter of pooled means?  (No new DEM runs.)

``validation/dem_error_bars.py`` found that long runs (strain 12, averages over the last 10,
N = 500) at the quasistatic state (phi = 0.64, gamma_hat = 1e-3, Hookean, mu = 0.1)
understate the scatter between packings by 1.3-1.46x: the seeds differ by an extra ~1 % (p)
and ~1.7 % (tau) that one run's blocking error cannot see.  The remedy is several packings and
the error from their scatter, :func:`cohesive_rheology.dem.replicas.pool_replicas`.

This script re-uses the 24 long replicas of each state cached in
``data/dem_error_bars_series.npz`` (seeds 201-224): each replica's ShearResult is rebuilt from
its series with the installed :func:`~cohesive_rheology.dem.result.result_from_samples`, the
replicas are cut into k groups of G (6 of 4 and 8 of 3, in seed order), each group is pooled,
and the scatter of the k group means is compared with

* the pooled errors (``sem`` of each group, from the scatter inside it): ``ratio_pooled =
  std(group means) / rms(sem_j)``.  If the pooled error is honest, ``ratio_pooled^2`` is the
  one-way-ANOVA F statistic, distributed as F(k - 1, k (G - 1)): the script prints its 95 %
  band and the p-value;
* the single-run errors (``within_sem`` = rms of the runs' own errors / sqrt(G)):
  ``ratio_single = std(group means) / rms(within_sem_j)``; if those were honest,
  ``(k - 1) ratio_single^2`` would be chi-square with k - 1 degrees of freedom.

One partition of 24 values has little power (ratio uncertain by ~35 % for 6 groups), so the
same is done over 2000 random partitions, reporting how often each ratio falls inside the
95 % band its null hypothesis predicts (95 % for an honest error).  The partitions share the
same 24 replicas, so this is a description of these data, not 2000 independent tests; the
firmest single-run test is the one of all 24 replicas together, ``(M - 1) ratio^2`` against
chi-square(M - 1), also printed.  The inertial state (where the seed-to-seed part is small)
is shown as a control.

Usage::

    python validation/dem_replica_pooling.py

Writes ``data/dem_replica_pooling.json`` (results and provenance).
"""

from __future__ import annotations

import hashlib
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy import stats

from cohesive_rheology.dem import Scene
from cohesive_rheology.dem.replicas import pool_replicas
from cohesive_rheology.dem.result import code_version, result_from_samples

ROOT = Path(__file__).resolve().parents[1]
SERIES = ROOT / "data" / "dem_error_bars_series.npz"
META_IN = ROOT / "data" / "dem_error_bars.json"
OUT = ROOT / "data" / "dem_replica_pooling.json"

QUANTITIES = ("pressure", "shear_stress", "stress_ratio", "sigma_xx", "sigma_yy", "sigma_zz")
GROUPINGS = (4, 3)  # replicas per group G: 6 groups of 4, 8 groups of 3
N_PARTITIONS = 2000


def load_long_replicas(state: str) -> list[dict]:
    """The cached long-run records of ``state`` (format of ``validation/dem_error_bars.py``:
    an ``index`` JSON plus ``<state>__long__<seed>__strain`` and ``__stress`` arrays, the
    stress as xx, yy, zz, xy, xz, yz, kept so: :func:`result_from_samples` takes that form)."""
    out = []
    with np.load(SERIES, allow_pickle=False) as z:
        index = json.loads(str(z["index"]))
        for key, rec in index.items():
            if rec.get("state") != state or rec.get("runset") != "long":
                continue
            tag = key.replace("/", "__")
            out.append({**rec, "strain": np.asarray(z[tag + "__strain"], dtype=float),
                        "stress": np.asarray(z[tag + "__stress"], dtype=float)})
    out.sort(key=lambda r: r["seed"])
    return out


def rebuild(rec: dict):
    """ShearResult of one cached replica, with the installed estimator."""
    return result_from_samples(Scene.from_dict(rec["scene"]),
                               {"strain": rec["strain"], "stress": rec["stress"]},
                               average_strain=rec["average_strain"], steps=rec["steps"],
                               wall_time=rec["wall_time"], engine=rec.get("engine", "builtin"))


def group_statistics(results: list, groups: list[list[int]], q: str) -> dict:
    """Scatter of the k group means against the pooled and the single-run predictions."""
    pooled = [pool_replicas([results[i] for i in g])[q] for g in groups]
    k, g = len(groups), len(groups[0])
    gm = np.array([p.mean for p in pooled])
    s = float(gm.std(ddof=1))
    pred_pooled = float(np.sqrt(np.mean([p.sem**2 for p in pooled])))
    pred_single = float(np.sqrt(np.mean([p.within_sem**2 for p in pooled])))
    f_stat = (s / pred_pooled) ** 2  # = MS_between / MS_within of a one-way ANOVA
    d1, d2 = k - 1, k * (g - 1)
    chi_single = d1 * (s / pred_single) ** 2
    return {
        "k_groups": k, "group_size": g, "scatter_group_means": s,
        "pred_pooled": pred_pooled, "pred_single": pred_single,
        "ratio_pooled": s / pred_pooled, "ratio_single": s / pred_single,
        # 95 % band of the ratio under each null hypothesis
        "band_pooled": [math.sqrt(stats.f.ppf(0.025, d1, d2)), math.sqrt(stats.f.ppf(0.975, d1, d2))],
        "band_single": [math.sqrt(stats.chi2.ppf(0.025, d1) / d1),
                        math.sqrt(stats.chi2.ppf(0.975, d1) / d1)],
        "p_pooled": float(stats.f.sf(f_stat, d1, d2)),
        "p_single": float(stats.chi2.sf(chi_single, d1)),
    }


def partition_study(results: list, g: int, q: str, rng: np.random.Generator) -> dict:
    m = len(results)
    k = m // g
    if q.startswith("sigma_"):
        i = "xyz".index(q[-1])
        vals = np.array([r.stress[i, i] for r in results])
        errs = np.array([r.stress_err[i, i] for r in results])
    else:
        vals = np.array([getattr(r, q) for r in results])
        errs = np.array([getattr(r, q + "_err") for r in results])
    d1, d2 = k - 1, k * (g - 1)
    bp = [math.sqrt(stats.f.ppf(0.025, d1, d2)), math.sqrt(stats.f.ppf(0.975, d1, d2))]
    bs = [math.sqrt(stats.chi2.ppf(0.025, d1) / d1), math.sqrt(stats.chi2.ppf(0.975, d1) / d1)]
    rp, rs = [], []
    for _ in range(N_PARTITIONS):
        perm = rng.permutation(m)[: k * g].reshape(k, g)
        x, e = vals[perm], errs[perm]
        gm = x.mean(axis=1)
        s = gm.std(ddof=1)
        sem2 = x.var(axis=1, ddof=1) / g  # = pool_values(...).sem ** 2, vectorised
        wsem2 = np.mean(e**2, axis=1) / g
        rp.append(s / math.sqrt(sem2.mean()))
        rs.append(s / math.sqrt(wsem2.mean()))
    rp, rs = np.array(rp), np.array(rs)
    return {
        "partitions": N_PARTITIONS, "k_groups": k, "group_size": g,
        "median_ratio_pooled": float(np.median(rp)), "median_ratio_single": float(np.median(rs)),
        "frac_in_band_pooled": float(np.mean((rp >= bp[0]) & (rp <= bp[1]))),
        "frac_in_band_single": float(np.mean((rs >= bs[0]) & (rs <= bs[1]))),
        "frac_above_band_single": float(np.mean(rs > bs[1])),
    }


def analyse_state(state: str, rng: np.random.Generator) -> dict:
    recs = load_long_replicas(state)
    if len(recs) < 6:
        raise RuntimeError(f"only {len(recs)} long replicas of {state} in {SERIES}")
    results = [rebuild(r) for r in recs]
    allp = pool_replicas(results)
    out: dict = {
        "seeds": [r["seed"] for r in recs],
        "scene": {k: v for k, v in recs[0]["scene"].items() if k != "seed"},
        "strain": recs[0]["strain_target"], "average_strain": recs[0]["average_strain"],
        "code_version_runs": sorted({r["code_version"] for r in recs}),
        "all_replicas": {},
        "groups": {},
        "partitions": {},
    }
    m = allp.n_replicas
    for q in QUANTITIES:
        pq = allp[q]
        chi = (m - 1) * pq.ratio**2
        out["all_replicas"][q] = {**pq.to_dict(),
                                  "p_single_honest": float(stats.chi2.sf(chi, m - 1)),
                                  "excess_rel_err": (pq.excess_var_err / (2 * pq.excess * abs(pq.mean))
                                                     if pq.excess > 0 else math.nan)}
    for g in GROUPINGS:
        k = m // g
        groups = [list(range(j * g, (j + 1) * g)) for j in range(k)]
        out["groups"][f"{k}x{g}"] = {q: group_statistics(results, groups, q) for q in QUANTITIES}
        out["partitions"][f"{k}x{g}"] = {q: partition_study(results, g, q, rng) for q in QUANTITIES}
    return out


def main() -> int:
    t0 = time.perf_counter()
    rng = np.random.default_rng(20261212)
    states = {}
    for state in ("quasistatic", "inertial"):
        states[state] = analyse_state(state, rng)
    wall = time.perf_counter() - t0
    sha = hashlib.sha256(SERIES.read_bytes()).hexdigest()
    OUT.write_text(json.dumps({
        "script": "validation/dem_replica_pooling.py",
        "code_version": code_version(),
        "inputs": {"series": str(SERIES.relative_to(ROOT)), "series_sha256": sha,
                   "replica_provenance": str(META_IN.relative_to(ROOT)),
                   "runset": "long (strain 12, averages over the last 10)"},
        "engine": "builtin (replicas run by validation/dem_error_bars.py; no new DEM runs here)",
        "estimator": "installed result_from_samples re-applied to the cached series",
        "definitions": {
            "ratio_pooled": "std(group means, ddof=1) / rms(pooled sem of each group)",
            "ratio_single": "std(group means, ddof=1) / rms(rms within-run error / sqrt(G))",
            "band_pooled": "95 % band of ratio_pooled if pooled errors are honest: sqrt of F(k-1, k(G-1)) quantiles",
            "band_single": "95 % band of ratio_single if single-run errors were honest: sqrt(chi2(k-1)/(k-1)) quantiles",
            "p_single_honest": "all M replicas: P(chi2(M-1) > (M-1) ratio^2), small = single-run errors too small",
            "excess": "sqrt(max(scatter^2 - within_err^2, 0)), seed-to-seed sd of one run",
        },
        "partition_seed": 20261212,
        "states": states,
        "wall_time_s": wall,
        "machine": platform.platform(),
        "python": sys.version.split()[0],
    }, indent=2))
    for state, res in states.items():
        print(f"== {state}, seeds {res['seeds'][0]}-{res['seeds'][-1]} (M = {len(res['seeds'])}), "
              f"strain {res['strain']:g}, averages over {res['average_strain']:g}")
        print(f"  {'q':13s} {'mean':>10s} {'sem(pool)':>10s} {'t95':>9s} {'within':>9s} "
              f"{'scat/within':>12s} {'P(honest)':>9s} {'excess %':>10s}")
        for q, a in res["all_replicas"].items():
            print(f"  {q:13s} {a['mean']:10.4g} {a['sem']:10.3g} {a['ci95']:9.3g} "
                  f"{a['within_sem']:9.3g} {a['ratio']:6.2f}±{a['ratio_err']:.2f} "
                  f"{a['p_single_honest']:9.3f} {100 * a['excess_rel']:5.2f}±"
                  f"{100 * a['excess_rel_err']:.2f}" if a["excess"] > 0 else
                  f"  {q:13s} {a['mean']:10.4g} {a['sem']:10.3g} {a['ci95']:9.3g} "
                  f"{a['within_sem']:9.3g} {a['ratio']:6.2f}±{a['ratio_err']:.2f} "
                  f"{a['p_single_honest']:9.3f}      0")
        for key, gs in res["groups"].items():
            print(f"  groups {key} (seed order): scatter of group means / predicted")
            for q, s in gs.items():
                pp = res["partitions"][key][q]
                print(f"    {q:13s} pooled {s['ratio_pooled']:5.2f} [95 % band "
                      f"{s['band_pooled'][0]:.2f}-{s['band_pooled'][1]:.2f}, p={s['p_pooled']:.2f}]"
                      f"  single-run {s['ratio_single']:5.2f} [band {s['band_single'][0]:.2f}-"
                      f"{s['band_single'][1]:.2f}, p={s['p_single']:.3f}]"
                      f" | {pp['partitions']} random partitions: in band "
                      f"{100 * pp['frac_in_band_pooled']:.0f} % (pooled) vs "
                      f"{100 * pp['frac_in_band_single']:.0f} % (single), median ratio "
                      f"{pp['median_ratio_pooled']:.2f} vs {pp['median_ratio_single']:.2f}")
    print(f"wrote {OUT} ({wall:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
