"""Do pooled replica errors predict the scatter of pooled means?  (No new DEM runs.)

``validation/studies/dem_error_bars.py`` found that long runs (strain 12, averages over the last 10,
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

    python validation/studies/dem_replica_pooling.py

Writes ``data/dem_replica_pooling.json`` (results and provenance).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy import stats

from cohesive_rheology.calibration import (SEED_SCATTER_FILE, rel_sd_error, row_as_replica,
                                           seed_table_row, write_seed_scatter)
from cohesive_rheology.dem import Scene
from cohesive_rheology.dem.replicas import pool_replicas, pool_values
from cohesive_rheology.dem import result_from_samples
from cohesive_rheology.provenance import code_version

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # validation/: series_cache
import series_cache  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SERIES = ROOT / "data" / "dem_error_bars_series.npz"
#: record fields kept as arrays in SERIES and STATE_SERIES, with their names in the files
SERIES_ARRAYS = {"strain": "strain", "stress": "stress"}
META_IN = ROOT / "data" / "dem_error_bars.json"
OUT = ROOT / "data" / "dem_replica_pooling.json"

#: New replica states (``--run``): seed replicas at the campaign's run length (the
#: ``quasistatic-cohesive-mu0.1`` sweep: strain 3, averages over the last 1.5, target relative
#: error 0.03, at most strain 9), N = 500, mu = 0.1, e = 0.7, dt = t_c/50.
STATE_SERIES = ROOT / "data" / "dem_replica_states_series.npz"
RUN_SETTINGS = {"strain": 3.0, "average_strain": 1.5, "target_rel_err": 0.03, "max_strain": 9.0}
SWEEP_NAME = "replicas-mu0.1"
NEW_STATES: dict[str, Scene] = {
    # Rognon cohesion (Eq. 4), Bo* = N_A/(k d) = 1e-2, at the vdW rate-scan point phi = 0.59
    # (deep in the cohesive regime, eta ~ 1.1; some replicas shear in a band and are kept out)
    "rognon": Scene(phi=0.59, gamma_hat=1e-3, mu=0.1, contact="hookean", cohesion="rognon",
                    bond=1e-2, n_particles=500, seed=1),
    # the same at Bo* = 1e-3
    "rognon_weak": Scene(phi=0.59, gamma_hat=1e-3, mu=0.1, contact="hookean", cohesion="rognon",
                         bond=1e-3, n_particles=500, seed=1),
    # Hertz contact, the quasistatic state of dem_error_bars.py (phi = 0.64, gamma_hat = 1e-3)
    "hertz": Scene(phi=0.64, gamma_hat=1e-3, mu=0.1, contact="hertz", cohesion="none",
                   n_particles=500, seed=1),
    # cohesive vdW below phi_c at Bo* = 1e-3: the quasistatic-cohesive sweep's rate-scan point
    # (gamma_hat = 1e-3 = 0.32 alpha_4 sqrt(Bo*), p within 5 % of its rate-independent value)
    "cohesive_vdw": Scene(phi=0.59, gamma_hat=1e-3, mu=0.1, contact="hookean", cohesion="vdw",
                          bond=1e-3, n_particles=500, seed=1),
    # cohesive vdW on the rate-independent plateau, an Eq. (11) point of the same sweep
    # (phi = 0.58, Bo* = 1e-3, gamma_hat = 3e-4 = 0.1 alpha_4 sqrt(Bo*))
    "cohesive_vdw_plateau": Scene(phi=0.58, gamma_hat=3e-4, mu=0.1, contact="hookean",
                                  cohesion="vdw", bond=1e-3, n_particles=500, seed=1),
}
#: replicas per new state (seeds 301, 302, ...), run round-robin over the states, seed by seed
N_REPLICAS: dict[str, int] = {"rognon": 24, "rognon_weak": 24, "hertz": 24, "cohesive_vdw": 24,
                              "cohesive_vdw_plateau": 24}

QUANTITIES = ("pressure", "shear_stress", "stress_ratio", "sigma_xx", "sigma_yy", "sigma_zz")
GROUPINGS = (4, 3)  # replicas per group G: 6 groups of 4, 8 groups of 3
N_PARTITIONS = 2000


def load_long_replicas(state: str) -> list[dict]:
    """The cached long-run records of ``state`` (format of ``validation/studies/dem_error_bars.py``:
    an ``index`` JSON plus ``<state>__long__<seed>__strain`` and ``__stress`` arrays, the
    stress as xx, yy, zz, xy, xz, yz, kept so: :func:`result_from_samples` takes that form)."""
    out = [rec for rec in series_cache.load(SERIES, SERIES_ARRAYS).values()
           if rec.get("state") == state and rec.get("runset") == "long"]
    out.sort(key=lambda r: r["seed"])
    return out


def rebuild(rec: dict):
    """ShearResult of one cached replica, with the installed estimator."""
    return result_from_samples(Scene.from_dict(rec["scene"]),
                               {"strain": rec["strain"], "stress": rec["stress"]},
                               average_strain=rec["average_strain"], steps=rec["steps"],
                               wall_time=rec["wall_time"], engine=rec.get("engine", "builtin"))


def all_replica_stats(pooled) -> dict[str, dict]:
    """Per quantity of :data:`QUANTITIES`: the pooled statistics of all M replicas, the
    chi-square p-value of the runs' own errors being complete (``p_single_honest``) and the
    standard error of ``excess_rel`` (nan for an unresolved excess)."""
    m = pooled.n_replicas
    out = {}
    for q in QUANTITIES:
        pq = pooled[q]
        chi = (m - 1) * pq.ratio**2
        out[q] = {**pq.to_dict(), "p_single_honest": float(stats.chi2.sf(chi, m - 1)),
                  "excess_rel_err": (pq.excess_var_err / (2 * pq.excess * abs(pq.mean))
                                     if pq.excess > 0 else math.nan)}
    return out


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
    out["all_replicas"] = all_replica_stats(allp)
    m = allp.n_replicas
    for g in GROUPINGS:
        k = m // g
        groups = [list(range(j * g, (j + 1) * g)) for j in range(k)]
        out["groups"][f"{k}x{g}"] = {q: group_statistics(results, groups, q) for q in QUANTITIES}
        out["partitions"][f"{k}x{g}"] = {q: partition_study(results, g, q, rng) for q in QUANTITIES}
    return out


# ------------------------------------------------------------------------------ new states
def load_state_cache() -> dict[str, dict]:
    """``{"<state>/<seed>": record}`` of the new-state replicas (series as (n, 6) stress)."""
    return series_cache.load(STATE_SERIES, SERIES_ARRAYS)


def save_state_cache(cache: dict[str, dict]) -> None:
    series_cache.save(STATE_SERIES, cache,
                      {"strain": ("strain", float), "stress": ("stress", np.float32)})


def _six(st: np.ndarray) -> np.ndarray:
    """(n, 3, 3) -> (n, 6) xx, yy, zz, xy, xz, yz; (n, 6) unchanged."""
    st = np.asarray(st, dtype=float)
    if st.ndim == 2:
        return st
    return np.stack([st[:, 0, 0], st[:, 1, 1], st[:, 2, 2], st[:, 0, 1], st[:, 0, 2],
                     st[:, 1, 2]], axis=1)


_LAST_SERIES: dict[str, np.ndarray] = {}


def _series_runner(point, checkpoint: Path | None, **_kw):
    """:func:`cohesive_rheology.sweep.default_runner`, keeping the sample series of the run
    (read from its final checkpoint) for the cache."""
    from cohesive_rheology.sweep import default_runner

    res = default_runner(point, checkpoint)
    with np.load(checkpoint, allow_pickle=False) as z:
        _LAST_SERIES["strain"] = np.array(z["sample_strain"], dtype=float)
        _LAST_SERIES["stress"] = _six(np.array(z["sample_stress"], dtype=float))
    return res


def _plain(v):
    """JSON-able scalar (numpy scalars to Python; nan stays a float)."""
    if isinstance(v, np.generic):
        return v.item()
    return v


def simulate_state(state: str, seed: int, workdir: Path) -> dict:
    """One replica of a new state at the campaign's run length, run as a sweep point
    (:func:`cohesive_rheology.sweep.run_point`: the same row, status and provenance as a sweep
    CSV row); returns the cache record (the row under ``"row"``, the series)."""
    import cohesive_rheology
    from cohesive_rheology.sweep import SweepPoint, run_point

    scene = NEW_STATES[state].replace(seed=seed)
    point = SweepPoint(scene=scene, **RUN_SETTINGS)
    workdir.mkdir(parents=True, exist_ok=True)
    ck = workdir / f"{state}-{seed}.npz"
    t0, c0 = time.perf_counter(), time.process_time()
    _LAST_SERIES.clear()
    row = run_point(point, str(ck), _series_runner, SWEEP_NAME, {"keep_checkpoint": True})
    if row["status"] != "ok" and not _LAST_SERIES:
        raise RuntimeError(f"{state} seed {seed}: {row['failure']}")
    rec = {
        "state": state, "seed": seed, "scene": scene.to_dict(), **RUN_SETTINGS,
        "strain_run": float(row["strain"]), "average_strain_run": float(row["average_strain"]),
        "code_version": row["code_version"], "engine": row["engine"],
        "package_path": str(Path(cohesive_rheology.__file__).parent),
        "wall_time": float(row["wall_time"]), "wall_time_this_call": time.perf_counter() - t0,
        "cpu_time_this_call": time.process_time() - c0,
        "steps": int(row["steps"]), "n_samples": int(row["n_samples"]),
        "converged": bool(row["converged"]),
        "homogeneous": None if row.get("homogeneous") is None else bool(row["homogeneous"]),
        "status": row["status"], "failure": row["failure"],
        "row": {k: _plain(v) for k, v in row.items()},
        "strain": _LAST_SERIES["strain"], "stress": _LAST_SERIES["stress"],
    }
    for q in ("pressure", "shear_stress", "stress_ratio", "coordination"):
        rec[q] = float(row[q])
        rec[q + "_err"] = float(row[q + "_err"])
    ck.unlink(missing_ok=True)
    return rec


def run_campaign(states: list[str], max_replicas: int | None, workdir: Path,
                 budget_s: float) -> None:
    """Run the missing replicas round-robin over ``states`` (seed by seed), saving the cache
    after each; stop starting new ones once ``budget_s`` CPU seconds have been spent in this
    call."""
    cache = load_state_cache()
    spent = 0.0
    n_max = max(N_REPLICAS[s] for s in states)
    for seed in range(301, 301 + n_max):
        for state in states:
            n = N_REPLICAS[state] if max_replicas is None else min(N_REPLICAS[state], max_replicas)
            if seed >= 301 + n:
                continue
            key = f"{state}/{seed}"
            want = NEW_STATES[state].replace(seed=seed).to_dict()
            if key in cache and cache[key]["scene"] == want and "row" in cache[key]:
                continue
            if spent > budget_s:
                print(f"budget {budget_s:.0f} CPU s spent; stopping before {key}", flush=True)
                return
            rec = simulate_state(state, seed, workdir)
            spent += rec["cpu_time_this_call"]
            cache[key] = rec
            save_state_cache(cache)
            print(f"{key}: p={rec['pressure']:.5g}+-{rec['pressure_err']:.2g} "
                  f"tau={rec['shear_stress']:.5g}+-{rec['shear_stress_err']:.2g} "
                  f"eta={rec['stress_ratio']:.4f}+-{rec['stress_ratio_err']:.2g} "
                  f"strain {rec['strain_run']:.2f} wall {rec['wall_time_this_call']:.0f} s "
                  f"cpu {rec['cpu_time_this_call']:.0f} s (total {spent:.0f}) "
                  f"homog {rec['homogeneous']} [{rec['code_version']} {rec['package_path']}]",
                  flush=True)


#: regime of each measured state in the seed-to-seed table (arg-max of Eq. 10 under Table I,
#: checked by closures.regime), contact and cohesion keys of the table
STATE_REGIME: dict[str, tuple[str, str, str]] = {
    "quasistatic": ("hookean", "none", "quasistatic"),
    "inertial": ("hookean", "none", "inertial"),
    "hertz": ("hertz", "none", "quasistatic"),
    "rognon": ("hookean", "rognon", "cohesive"),
    "rognon_weak": ("hookean", "rognon", "cohesive"),
    "cohesive_vdw": ("hookean", "vdw", "cohesive"),
    "cohesive_vdw_plateau": ("hookean", "vdw", "cohesive"),
}
SEED_TABLE = SEED_SCATTER_FILE
TABLE_QUANTITIES = ("pressure", "shear_stress", "stress_ratio")


def analyse_new_state(state: str, cache: dict[str, dict]) -> dict | None:
    """Pool the cached replicas of a new state (inhomogeneous ones kept out)."""
    want = NEW_STATES[state]
    recs = sorted((r for k, r in cache.items() if k.startswith(state + "/")
                   and "row" in r and r["scene"] == want.replace(seed=r["seed"]).to_dict()),
                  key=lambda r: r["seed"])
    if len(recs) < 3:
        return None
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pooled = pool_replicas([row_as_replica(r["row"]) for r in recs], on_bad="exclude")
    out: dict = {
        "seeds": list(pooled.seeds), "excluded": [list(x) for x in pooled.excluded],
        "scene": {k: v for k, v in want.to_dict().items() if k != "seed"},
        "run_settings": RUN_SETTINGS,
        "strain_run": {"mean": float(np.mean([r["strain_run"] for r in recs])),
                       "min": float(np.min([r["strain_run"] for r in recs])),
                       "max": float(np.max([r["strain_run"] for r in recs]))},
        "cpu_time_s": float(sum(r["cpu_time_this_call"] for r in recs)),
        "wall_time_s": float(sum(r["wall_time_this_call"] for r in recs)),
        "code_version_runs": sorted({r["code_version"] for r in recs}),
        "package_path_runs": sorted({r["package_path"] for r in recs}),
        "all_replicas": all_replica_stats(pooled),
    }
    return out


def _v0_errors(strain: np.ndarray, six: np.ndarray, window: float) -> dict[str, tuple]:
    """(mean, error) of p, tau and eta of the last ``window`` strain with the estimator the
    campaign's runs used (the blocking plateau alone, ``blocking_plateau_sem``)."""
    from cohesive_rheology.dem.statistics import blocking_plateau_sem

    sel = strain >= strain[-1] - window - 1e-12
    p = six[sel, :3].mean(axis=1)
    tau = -six[sel, 4]
    r = tau.mean() / p.mean()
    lin = (tau - r * p) / p.mean()
    return {"pressure": (p.mean(), blocking_plateau_sem(p)),
            "shear_stress": (tau.mean(), blocking_plateau_sem(tau)),
            "stress_ratio": (r, blocking_plateau_sem(lin))}


def v0_states(cache: dict[str, dict]) -> dict[str, dict]:
    """The seed-to-seed statistics against the errors of the pre-b433889 estimator ("v0") at
    the campaign's run length: the short replicas of dem_error_bars.py (strain 4, averages over
    2; seeds 1-24 and 101-124) and the new states' replicas, their errors re-estimated from the
    cached series.  What a run of the campaign's first pass (data/dem_v0/*.csv, all run before
    b433889) misses: the estimator's deficit at short windows and the seed-to-seed part
    together."""
    out: dict[str, dict] = {}
    groups: dict[str, list[dict]] = {}
    for rec in series_cache.load(SERIES, SERIES_ARRAYS).values():
        if rec.get("runset", "short") != "short":
            continue
        groups.setdefault(rec["state"], []).append(
            _v0_errors(rec["strain"], _six(rec["stress"]), float(rec.get("average_strain", 2.0))))
    for state, recs in cache_groups(cache).items():
        groups[state] = [_v0_errors(r["strain"], r["stress"], r["average_strain_run"])
                         for r in recs]
    for state, items in groups.items():
        res: dict = {"n": len(items), "all_replicas": {}}
        for q in TABLE_QUANTITIES:
            vals = [it[q][0] for it in items]
            errs = [it[q][1] for it in items]
            res["all_replicas"][q] = pool_values(q, vals, errs).to_dict()
        out[state] = res
    return out


def cache_groups(cache: dict[str, dict]) -> dict[str, list[dict]]:
    """Homogeneous, current new-state replicas by state."""
    out: dict[str, list[dict]] = {}
    for r in cache.values():
        st = r["state"]
        if ("row" in r and r["scene"] == NEW_STATES[st].replace(seed=r["seed"]).to_dict()
                and r.get("homogeneous") is not False and r.get("status") == "ok"):
            out.setdefault(st, []).append(r)
    return out


def _table_row(state: str, q: str, a: dict, sc: dict) -> dict:
    """The keys and statistics of one seed-table row: state ``state``, quantity ``q``, its
    pooled statistics ``a`` (:meth:`PooledQuantity.to_dict`), scene dict ``sc``."""
    contact, cohesion, regime = STATE_REGIME[state]
    return dict(pooled=a, contact=contact, cohesion=cohesion, regime=regime, quantity=q,
                state=state, scene=sc)


def write_seed_table(states: dict[str, dict], code_ver: str,
                     v0: dict[str, dict] | None = None) -> list[dict]:
    """cohesive_rheology/data/seed_scatter.csv (:func:`cohesive_rheology.calibration.
    write_seed_scatter`): one row per measured state and quantity, plus the intermediate regime
    (not measured: taken equal to the quasistatic state, stated)."""
    rows = []
    for state, res in states.items():
        if state not in STATE_REGIME or res is None:
            continue
        sc = res["scene"]
        if state in ("quasistatic", "inertial"):
            length = f"strain {res['strain']:g}, averages over the last {res['average_strain']:g}"
            src = "data/dem_error_bars_series.npz (validation/studies/dem_error_bars.py, long runs)"
        else:
            length = (f"campaign length: strain {RUN_SETTINGS['strain']:g} (averages over the last "
                      f"{RUN_SETTINGS['average_strain']:g}) to {RUN_SETTINGS['max_strain']:g} at "
                      f"target_rel_err {RUN_SETTINGS['target_rel_err']:g}")
            src = ("data/dem_replica_states_series.npz "
                   "(validation/studies/dem_replica_pooling.py --run)")
        for q in TABLE_QUANTITIES:
            rows.append(seed_table_row(**_table_row(state, q, res["all_replicas"][q], sc),
                                       run_length=length, status="measured", source=src,
                                       code_version=code_ver, errors="current"))
    for state, res in (v0 or {}).items():
        sc = (states[state]["scene"] if state in states and states[state] is not None
              else NEW_STATES[state].to_dict())
        for q in TABLE_QUANTITIES:
            rows.append(seed_table_row(
                **_table_row(state, q, res["all_replicas"][q], sc),
                run_length=("strain 4, averages over the last 2 (dem_error_bars short runs)"
                            if state in ("quasistatic", "inertial")
                            else "campaign length (as the current rows)"),
                status="measured",
                source=("errors re-estimated from the cached series with the estimator before "
                        "b433889 (validation/studies/dem_error_bars.py block_average_v0)"),
                code_version=code_ver, errors="v0"))
    rows = write_seed_scatter(rows, SEED_TABLE, intermediate_from="quasistatic")
    return rows


SWEEP_CSV = ROOT / "data" / "dem" / f"{SWEEP_NAME}.csv"


def write_sweep_csv(cache: dict[str, dict]) -> int:
    """``data/dem/replicas-mu0.1.csv``: the sweep rows of every cached new-state replica (the
    format of :func:`cohesive_rheology.sweep.run_sweep`; ``data/dem/replicas-mu0.1.toml`` lists
    the same points, so ``cohesive-rheology sweep data/dem/replicas-mu0.1.toml --list`` shows
    them done).  The calibration pools them with the seed-1 rows of the same scenes."""
    from cohesive_rheology.sweep import write_results

    rows = [cache[k]["row"] for k in sorted(cache, key=lambda k: (cache[k]["state"],
                                                                  cache[k]["seed"]))
            if "row" in cache[k]
            and cache[k]["scene"] == NEW_STATES[cache[k]["state"]].replace(
                seed=cache[k]["seed"]).to_dict()]
    if rows:
        write_results(SWEEP_CSV, rows)
    return len(rows)


def _git_describe(path: Path) -> str:
    import subprocess

    r = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=path,
                       capture_output=True, text=True, check=False)
    return r.stdout.strip() or "unknown"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", action="store_true",
                    help="run the missing replicas of the new states first (background job)")
    ap.add_argument("--states", default=",".join(NEW_STATES),
                    help="new states to run, comma-separated (default: all)")
    ap.add_argument("--max-replicas", type=int, default=None,
                    help="at most this many replicas per new state (default N_REPLICAS)")
    ap.add_argument("--budget", type=float, default=3600.0,
                    help="CPU seconds after which --run starts no new replica (default 3600)")
    ap.add_argument("--workdir", type=Path, default=Path("/tmp/dem_replica_states"),
                    help="engine checkpoints of the replica in flight")
    args = ap.parse_args(argv)
    if args.run:
        states = [s for s in args.states.split(",") if s]
        bad = [s for s in states if s not in NEW_STATES]
        if bad:
            raise SystemExit(f"--states: unknown {bad}; valid: {sorted(NEW_STATES)}")
        run_campaign(states, args.max_replicas, args.workdir, args.budget)
    t0 = time.perf_counter()
    rng = np.random.default_rng(20261212)
    states = {}
    for state in ("quasistatic", "inertial"):
        states[state] = analyse_state(state, rng)
    cache = load_state_cache()
    new_states = {s: analyse_new_state(s, cache) for s in NEW_STATES}
    new_states = {k: v for k, v in new_states.items() if v is not None}
    v0 = v0_states(cache)
    table = write_seed_table({**states, **new_states}, code_version(), v0)
    n_csv = write_sweep_csv(cache)
    wall = time.perf_counter() - t0
    sha = hashlib.sha256(SERIES.read_bytes()).hexdigest()
    OUT.write_text(json.dumps({
        "script": "validation/studies/dem_replica_pooling.py",
        "code_version": code_version(),
        "code_version_note": ("code_version is that of the imported package (run with "
                              "PYTHONPATH=<frozen worktree> it is the engine snapshot the "
                              "replicas ran with); script_version is this script's checkout"),
        "script_version": _git_describe(ROOT),
        "inputs": {"series": str(SERIES.relative_to(ROOT)), "series_sha256": sha,
                   "replica_provenance": str(META_IN.relative_to(ROOT)),
                   "runset": "long (strain 12, averages over the last 10)"},
        "engine": ("builtin (replicas run by validation/studies/dem_error_bars.py; no new DEM "
                   "runs here)"),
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
        "new_states": {
            "description": ("seed replicas at the campaign's run length, run by "
                            "validation/studies/dem_replica_pooling.py --run from a frozen "
                            "snapshot of the engine (package_path_runs, code_version_runs); "
                            "values as the engine reported them; inhomogeneous replicas kept "
                            "out (excluded)"),
            "series": str(STATE_SERIES.relative_to(ROOT)),
            "series_sha256": (hashlib.sha256(STATE_SERIES.read_bytes()).hexdigest()
                              if STATE_SERIES.exists() else None),
            "states": new_states,
        },
        "seed_table": {"file": str(SEED_TABLE.relative_to(ROOT)), "rows": len(table)},
        "v0_states": {"description": ("scatter against the errors of the estimator before "
                                      "b433889 (block_average_v0) at the campaign's run length"),
                      "states": v0},
        "sweep_csv": {"file": str(SWEEP_CSV.relative_to(ROOT)), "rows": n_csv},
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
    for state, res in new_states.items():
        print(f"== {state} (new), seeds {res['seeds'][0]}-{res['seeds'][-1]} (M = "
              f"{len(res['seeds'])}, kept out {len(res['excluded'])}), strain "
              f"{res['strain_run']['min']:.2f}-{res['strain_run']['max']:.2f}, CPU "
              f"{res['cpu_time_s']:.0f} s")
        for q in QUANTITIES:
            a = res["all_replicas"][q]
            print(f"  {q:13s} mean {a['mean']:10.4g} scatter/within {a['ratio']:5.2f}±"
                  f"{a['ratio_err']:.2f} P(honest) {a['p_single_honest']:6.3f} seed part "
                  f"{100 * a['excess_rel']:5.2f}±{100 * rel_sd_error(a):.2f} % (one run's own "
                  f"{100 * a['within_err'] / abs(a['mean']):.2f} %)")
    print("== against the pre-b433889 estimator (v0) at campaign length: scatter / v0 error, "
          "missing relative sd")
    for state, res in v0.items():
        print(f"  {state:22s} M={res['n']:3d} " + "  ".join(
            f"{q[:5]} {a['ratio']:.2f}±{a['ratio_err']:.2f} {100 * a['excess_rel']:.2f}±"
            f"{100 * rel_sd_error(a):.2f} %" for q, a in res["all_replicas"].items()))
    print(f"wrote {OUT}, {SEED_TABLE} ({wall:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
