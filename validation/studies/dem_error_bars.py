"""Are the DEM's error bars honest?  Independent replicas against the reported standard errors.

Issue 3 asks for "averages after a transient, with an honest standard error".  This script
runs M independent replicas (different seeds, i.e. different random packings) of short runs
like the calibration campaign's (strain 4, averages over the last 2) at two state points,

* ``quasistatic``: phi = 0.64, gamma_hat = 1e-3, mu = 0.1, Hookean, no cohesion (above phi_c,
  rate independent, slowly wandering stresses: the worst case the cross-validation found);
* ``inertial``: phi = 0.55, gamma_hat = 1e-2, mu = 0.1, Hookean, no cohesion (Bagnold regime),

N = 500, and compares the scatter of the replica means of p, tau and eta with the standard
errors each replica reports:

* ``ratio = std(x_i, ddof=1) / rms(err_i)`` (1 for honest errors; uncertainty from the
  chi-square distribution of the sample variance of M values, ``ratio / sqrt(2 (M - 1))``);
* ``chi2 = mean(((x_i - mean) / err_i)^2) * M / (M - 1)`` (1 for honest errors with exactly
  known sigma; a little above 1 when each err_i is itself estimated from few blocks).

The time series of every replica (strain and the stress components xx, yy, zz, xy, xz, yz in
float32) are kept in ``data/dem_error_bars_series.npz`` (the cache: a
killed run resumes with the replicas not yet done; the replica in flight resumes from its
engine checkpoint in ``--workdir``), so that any estimator can be re-applied to the same data.
Three estimators are compared on the same series: ``as_run`` (the errors the engine reported
when the replica ran, stored next to the series), ``v0`` (the blocking plateau alone,
:func:`cohesive_rheology.dem.statistics.blocking_plateau_sem`) and ``new`` (the installed
:func:`cohesive_rheology.dem.result.result_from_samples`).  Seeds below 100 are the set the
estimator was diagnosed on, seeds 101-124 an independent check, ``both`` pools them; the
``long`` run set (strain 12, averages over the last 10) shows errors of ~30-correlation-time
windows and the slow transient.

Usage::

    python validation/studies/dem_error_bars.py                      # run missing replicas, analyse
    python validation/studies/dem_error_bars.py --analyse           # analyse the cached series only
    python validation/studies/dem_error_bars.py --seeds 101-124      # a second, independent set
    python validation/studies/dem_error_bars.py --seeds 201-224 --runset long --states inertial

Writes ``data/dem_error_bars.csv`` (one row per state, quantity, estimator and seed set),
``data/dem_error_bars.json`` (provenance) and ``docs/figures/dem_error_bars.png``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

from cohesive_rheology.dem import Scene, run
from cohesive_rheology.dem.result import result_from_samples
from cohesive_rheology.dem.statistics import blocking_plateau_sem
from cohesive_rheology.provenance import code_version

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # validation/: series_cache
import series_cache  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SERIES = ROOT / "data" / "dem_error_bars_series.npz"
#: record fields kept as arrays in SERIES, with their names in the file
SERIES_ARRAYS = {"strain": "strain", "stress": "stress"}
DATA = ROOT / "data" / "dem_error_bars.csv"
META = ROOT / "data" / "dem_error_bars.json"
FIG = ROOT / "docs" / "figures" / "dem_error_bars.png"

#: run sets: (strain, average_strain).  "short" is the campaign's run length; "long" shows
#: how the errors behave once the window holds ~30 correlation times.
RUNSETS: dict[str, tuple[float, float]] = {"short": (4.0, 2.0), "long": (12.0, 10.0)}

STATES: dict[str, Scene] = {
    "quasistatic": Scene(phi=0.64, gamma_hat=1e-3, mu=0.1, contact="hookean", cohesion="none",
                         n_particles=500, seed=1),
    "inertial": Scene(phi=0.55, gamma_hat=1e-2, mu=0.1, contact="hookean", cohesion="none",
                      n_particles=500, seed=1),
}
QUANTITIES = (("pressure", "p"), ("shear_stress", "tau"), ("stress_ratio", "eta"))


def parse_seeds(text: str) -> list[int]:
    """``"1-24"`` or ``"1,2,5"`` -> list of ints."""
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out += list(range(int(a), int(b) + 1))
        elif part.strip():
            out.append(int(part))
    if not out:
        raise ValueError(f"--seeds must name at least one seed, got {text!r}")
    return out


# ------------------------------------------------------------------------------ cache
def _full_tensor(st: np.ndarray) -> np.ndarray:
    """(n, 6) xx, yy, zz, xy, xz, yz -> (n, 3, 3); (n, 3, 3) unchanged."""
    if st.ndim == 3:
        return st
    full = np.empty((st.shape[0], 3, 3))
    for (i, j), c in zip(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)), range(6)):
        full[:, i, j] = full[:, j, i] = st[:, c]
    return full


def load_cache() -> dict[str, dict]:
    """``{key: record}`` with key ``"<state>/<runset>/<seed>"``; record: strain, stress
    (n, 3, 3) and the values the engine reported ("as run")."""
    out: dict[str, dict] = {}
    for key, rec in series_cache.load(SERIES, SERIES_ARRAYS).items():
        rec["stress"] = _full_tensor(rec["stress"])
        if key.count("/") == 1:  # first format: state/seed, all of the short set
            rec.setdefault("runset", "short")
            key = f"{rec['state']}/short/{rec['seed']}"
        out[key] = rec
    return out


def save_cache(cache: dict[str, dict]) -> None:
    # xx, yy, zz, xy, xz, yz in float32: 7 significant digits are plenty for the statistics
    six = {key: {**rec, "stress": _six(rec["stress"])} for key, rec in cache.items()}
    series_cache.save(SERIES, six, {"strain": ("strain", float), "stress": ("stress", np.float32)})


def _six(st: np.ndarray) -> np.ndarray:
    """(n, 3, 3) -> (n, 6) xx, yy, zz, xy, xz, yz."""
    st = np.asarray(st, dtype=float)
    return np.stack([st[:, 0, 0], st[:, 1, 1], st[:, 2, 2], st[:, 0, 1], st[:, 0, 2],
                     st[:, 1, 2]], axis=1)


def simulate(state: str, runset: str, seed: int, workdir: Path) -> dict:
    """One replica; returns the cache record (series from the engine's final checkpoint)."""
    scene = STATES[state].replace(seed=seed)
    strain_target, avg = RUNSETS[runset]
    workdir.mkdir(parents=True, exist_ok=True)
    ck = workdir / f"{state}-{runset}-{seed}.npz"
    t0 = time.perf_counter()
    res = run(scene, strain=strain_target, average_strain=avg, progress=False,
              checkpoint=ck, checkpoint_every=60.0)
    with np.load(ck, allow_pickle=False) as z:
        strain = np.array(z["sample_strain"], dtype=float)
        stress = np.array(z["sample_stress"], dtype=float)
    rec = {
        "state": state, "runset": runset, "seed": seed, "scene": scene.to_dict(),
        "strain_target": strain_target, "average_strain": avg,
        "code_version": res.code_version, "engine": res.engine,
        "wall_time": res.wall_time, "wall_time_this_call": time.perf_counter() - t0,
        "steps": res.steps, "n_samples": res.n_samples,
        "sample_every": res.extra.get("sample_every"),
        "converged": bool(res.converged),
        "strain": strain, "stress": stress,
    }
    for q, _ in QUANTITIES:
        rec[q] = float(getattr(res, q))
        rec[q + "_err"] = float(getattr(res, q + "_err"))
    ck.unlink(missing_ok=True)
    return rec


# ------------------------------------------------------------------------------ estimators
def window_series(rec: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Strain, p and tau of the averaging window of a replica (as result_from_samples)."""
    s = rec["strain"]
    sel = s >= s[-1] - rec.get("average_strain", 2.0) - 1e-12
    p = np.trace(rec["stress"][sel], axis1=1, axis2=2) / 3.0
    return s[sel], p, -rec["stress"][sel, 0, 2]


def replica_estimates(rec: dict) -> dict[str, dict[str, tuple[float, float]]]:
    """``{estimator: {quantity: (mean, err)}}`` for one replica: "v0" (the previous
    estimator), "new" (the installed :func:`result_from_samples`), "as_run" (as reported by
    the engine when the replica ran)."""
    _, p, tau = window_series(rec)
    r = tau.mean() / p.mean()
    lin = (tau - r * p) / p.mean()
    out = {"v0": {"pressure": (p.mean(), blocking_plateau_sem(p)),
                  "shear_stress": (tau.mean(), blocking_plateau_sem(tau)),
                  "stress_ratio": (r, blocking_plateau_sem(lin))}}
    scene = Scene.from_dict(rec["scene"])
    res = result_from_samples(scene, {"strain": rec["strain"], "stress": rec["stress"]},
                              average_strain=rec.get("average_strain", 2.0),
                              steps=rec["steps"], wall_time=rec["wall_time"])
    out["new"] = {q: (getattr(res, q), getattr(res, q + "_err")) for q, _ in QUANTITIES}
    out["as_run"] = {q: (rec[q], rec[q + "_err"]) for q, _ in QUANTITIES}
    return out


def seed_set(seed: int) -> str:
    """Seeds 1-99 were the set the estimator was diagnosed on, 100+ the independent check."""
    return "diagnosis" if seed < 100 else "validation"


def correlation_diagnostics(recs: list[dict]) -> dict:
    """Ensemble transient and integrated correlation times (in strain) of p and tau,
    from the autocorrelation of all replicas about their grand mean (no per-run bias)."""
    s_full = recs[0]["strain"]
    out: dict = {}
    ptr = np.array([np.trace(r["stress"], axis1=1, axis2=2) / 3.0 for r in recs])
    edges = np.linspace(0.0, s_full[-1], 9)
    out["transient"] = [
        {"strain_lo": float(a), "strain_hi": float(b),
         "p_mean": float(ptr[:, (s_full >= a) & (s_full < b)].mean()),
         "p_err": float(ptr[:, (s_full >= a) & (s_full < b)].mean(axis=1).std(ddof=1)
                        / math.sqrt(len(recs)))}
        for a, b in zip(edges[:-1], edges[1:])]
    ds = float(s_full[1] - s_full[0])
    for q in ("pressure", "shear_stress"):
        ys = []
        for r in recs:
            _, p, tau = window_series(r)
            ys.append(p if q == "pressure" else tau)
        y = np.array(ys)
        dev = y - y.mean()
        n = dev.shape[1]
        c = np.array([np.mean(dev[:, : n - t] * dev[:, t:]) for t in range(n // 2)])
        rho = c / c[0]
        w = min(len(rho), int(round(1.0 / ds)) + 1)  # window: 1 strain
        tau_int = 1.0 + 2.0 * float(rho[1:w].sum())
        out[q] = {"tau_int_samples": tau_int, "tau_int_strain": tau_int * ds,
                  "window_over_tau": n / tau_int, "sample_strain": ds, "n_window": n}
    return out


def drift_table(recs: list[dict], width: float = 2.0) -> list[dict]:
    """Slow transient: the mean p of each replica in consecutive strain windows relative to
    its own last window, averaged over the replicas (paired, so the error is the scatter of
    the per-replica differences / sqrt(M))."""
    s_end = recs[0]["strain"][-1]
    edges = np.arange(0.0, s_end - width + 1e-9, width)
    out = []
    m = len(recs)
    for a in edges:
        d = []
        for r in recs:
            s = r["strain"]
            p = np.trace(r["stress"], axis1=1, axis2=2) / 3.0
            last = p[s >= s_end - width - 1e-12].mean()
            d.append(p[(s >= a) & (s < a + width)].mean() / last - 1.0)
        d = np.array(d)
        out.append({"strain_lo": float(a), "strain_hi": float(a + width),
                    "p_rel_to_last": float(d.mean()),
                    "p_rel_to_last_err": float(d.std(ddof=1) / math.sqrt(m))})
    return out


def aggregate(recs: list[dict]) -> list[dict]:
    """Replica scatter against reported errors, per quantity and estimator."""
    est = [replica_estimates(r) for r in recs]
    m = len(recs)
    rows = []
    for q, short in QUANTITIES:
        for name in ("as_run", "v0", "new"):
            x = np.array([e[name][q][0] for e in est])
            err = np.array([e[name][q][1] for e in est])
            sc = float(x.std(ddof=1))
            rel = 1.0 / math.sqrt(2.0 * (m - 1))  # relative uncertainty of a sample std
            chi2 = float(np.mean(((x - x.mean()) / err) ** 2) * m / (m - 1))
            rows.append({
                "quantity": short, "estimator": name, "replicas": m, "mean": float(x.mean()),
                "scatter": sc, "mean_err": float(err.mean()),
                "median_err": float(np.median(err)), "rms_err": float(np.sqrt(np.mean(err**2))),
                "ratio": sc / float(err.mean()), "ratio_unc": sc / float(err.mean()) * rel,
                "ratio_median": sc / float(np.median(err)),
                "ratio_rms": sc / float(np.sqrt(np.mean(err**2))),
                "chi2": chi2, "chi2_unc": math.sqrt(2.0 / (m - 1)),
                "frac_beyond_2sigma": float(np.mean(np.abs(x - x.mean()) / err > 2.0)),
            })
    return rows


def analyse_main() -> int:
    cache = load_cache()
    groups: dict[tuple[str, str, str], list[dict]] = {}
    for rec in cache.values():
        groups.setdefault((rec["state"], rec.get("runset", "short"), seed_set(rec["seed"])),
                          []).append(rec)
    for (state, runset, sset), recs in list(groups.items()):  # both seed sets together
        if sset == "validation" and (state, runset, "diagnosis") in groups:
            groups[(state, runset, "both")] = groups[(state, runset, "diagnosis")] + recs
    rows: list[dict] = []
    diags: dict = {}
    for (state, runset, sset), recs in sorted(groups.items()):
        recs.sort(key=lambda r: r["seed"])
        if len(recs) < 3:
            continue
        dg = correlation_diagnostics(recs)
        if runset == "long":
            dg["drift"] = drift_table(recs)
        diags[f"{state}/{runset}/{sset}"] = dg
        for row in aggregate(recs):
            q = {"p": "pressure", "tau": "shear_stress"}.get(row["quantity"])
            rows.append({"state": state, "runset": runset, "seed_set": sset,
                         "seeds": f"{recs[0]['seed']}-{recs[-1]['seed']}",
                         "strain": recs[0].get("strain_target", 4.0),
                         "average_strain": recs[0].get("average_strain", 2.0),
                         "n_window": dg["pressure"]["n_window"],
                         "window_over_tau_int": dg[q]["window_over_tau"] if q else math.nan,
                         "code_version_runs": ";".join(sorted({r["code_version"] for r in recs})),
                         **row})
    if not rows:
        print("no replicas cached yet")
        return 1
    keys = list(rows[0])
    DATA.parent.mkdir(parents=True, exist_ok=True)
    with open(DATA, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    META.write_text(json.dumps({
        "script": "validation/studies/dem_error_bars.py",
        "code_version_analysis": code_version(),
        "code_version_runs": sorted({r["code_version"] for r in cache.values()}),
        "engine": "builtin",
        "states": {k: v.to_dict() for k, v in STATES.items()},
        "runsets": {k: {"strain": a, "average_strain": b} for k, (a, b) in RUNSETS.items()},
        "seeds": {f"{s}/{r}/{t}": sorted(x["seed"] for x in v) for (s, r, t), v in groups.items()},
        "estimators": {"as_run": "errors the engine reported when the replica ran",
                       "v0": "previous estimator (commit 681b999), re-applied",
                       "new": "installed result_from_samples, re-applied"},
        "ratio": "std(x_i, ddof=1) / mean(err_i); ratio_unc = ratio / sqrt(2 (M - 1))",
        "chi2": "mean(((x_i - mean) / err_i)^2) M / (M - 1)",
        "diagnostics": diags,
        "wall_time_runs_s": float(sum(r["wall_time"] for r in cache.values())),
        "machine": platform.platform(),
        "python": sys.version.split()[0],
    }, indent=2))
    print(f"{'state':12s} {'runset':6s} {'seeds':10s} {'q':4s} {'est':7s} {'M':>3s} "
          f"{'ratio':>12s} {'median':>7s} {'chi2':>6s} {'>2sig':>6s} {'win/tau':>7s}")
    for r in rows:
        print(f"{r['state']:12s} {r['runset']:6s} {r['seeds']:10s} {r['quantity']:4s} "
              f"{r['estimator']:7s} {r['replicas']:3d} {r['ratio']:6.2f}±{r['ratio_unc']:.2f} "
              f"{r['ratio_median']:7.2f} {r['chi2']:6.2f} {r['frac_beyond_2sigma']:6.2f} "
              f"{r['window_over_tau_int']:7.1f}")
    for k, dg in diags.items():
        print(f"{k}: tau_int(p) = {dg['pressure']['tau_int_strain']:.3f} strain, "
              f"tau_int(tau) = {dg['shear_stress']['tau_int_strain']:.3f} strain; ensemble p by "
              "strain: " + " ".join(f"{t['p_mean']:.4g}" for t in dg["transient"]))
    for k, dg in diags.items():
        if "drift" in dg:
            print(f"{k}: p relative to the last 2 strains: " + ", ".join(
                f"[{t['strain_lo']:g},{t['strain_hi']:g}] {100 * t['p_rel_to_last']:+.1f}"
                f"±{100 * t['p_rel_to_last_err']:.1f} %" for t in dg["drift"]))
    plot(rows, diags)
    print(f"wrote {DATA}, {META}, {FIG}")
    return 0


def plot(rows: list[dict], diags: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw={"width_ratios": [2.2, 1]})
    groups = sorted({(r["state"], r["runset"], r["seed_set"]) for r in rows
                     if r["seed_set"] == "both" or r["runset"] == "long"})
    xt, xl = [], []
    x = 0
    for g in groups:
        for q, _ in QUANTITIES:
            short = dict(QUANTITIES)[q]
            for dx, (est, c, m) in zip((-0.15, 0.15), (("v0", "C3", "v"), ("new", "C0", "o"))):
                r = [r for r in rows if (r["state"], r["runset"], r["seed_set"]) == g
                     and r["quantity"] == short and r["estimator"] == est]
                if r:
                    ax.errorbar(x + dx, r[0]["ratio"], yerr=r[0]["ratio_unc"], fmt=m, color=c,
                                label=("previous estimator" if est == "v0" else "new estimator")
                                if x == 0 else None, capsize=2)
            xt.append(x)
            xl.append(f"{short}\n{g[0][:5]}\n{g[1]}, M={r[0]['replicas'] if r else 0}")
            x += 1
        x += 0.5
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(xt)
    ax.set_xticklabels(xl, fontsize=6.5)
    ax.set_ylabel("replica scatter / mean reported error")
    ax.set_title("Honest errors: ratio 1 (bars: uncertainty from M replicas)", fontsize=10)
    ax.legend(fontsize=8)
    for k, dg in diags.items():
        if "/short/both" not in k:
            continue
        t = dg["transient"]
        mid = [0.5 * (a["strain_lo"] + a["strain_hi"]) for a in t]
        p0 = np.mean([a["p_mean"] for a in t[len(t) // 2:]])
        ax2.errorbar(mid, [a["p_mean"] / p0 for a in t], yerr=[a["p_err"] / p0 for a in t],
                     fmt="o-", capsize=2, label=k.split("/")[0])
    ax2.axvspan(2.0, 4.0, color="0.9", zorder=0)
    ax2.set_xlabel("strain")
    ax2.set_ylabel("ensemble mean p / mean over the window")
    ax2.set_title("Transient (grey: averaging window)", fontsize=10)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    FIG.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIG, dpi=120)


def run_missing(states: list[str], runset: str, seeds: list[int], workdir: Path) -> dict[str, dict]:
    """Run every (state, seed) not yet in the cache, saving the cache after each replica."""
    cache = load_cache()
    todo = [(s, k) for s in states for k in seeds if f"{s}/{runset}/{k}" not in cache]
    for i, (state, seed) in enumerate(todo):
        t0 = time.perf_counter()
        key = f"{state}/{runset}/{seed}"
        cache[key] = simulate(state, runset, seed, workdir)
        save_cache(cache)
        r = cache[key]
        print(f"[{i + 1}/{len(todo)}] {state} seed {seed}: p={r['pressure']:.4g}"
              f"±{r['pressure_err']:.2g} eta={r['stress_ratio']:.4f}±{r['stress_ratio_err']:.4f}"
              f" ({time.perf_counter() - t0:.1f} s)", flush=True)
    return cache


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1-24", help="seed range, e.g. 1-24 or 101-124")
    ap.add_argument("--states", default="inertial,quasistatic")
    ap.add_argument("--runset", default="short", choices=sorted(RUNSETS))
    ap.add_argument("--analyse", action="store_true", help="no runs: analyse the cached series")
    ap.add_argument("--workdir", default="/tmp/dem_error_bars", help="engine checkpoints in flight")
    args = ap.parse_args(argv)
    states = [s for s in args.states.split(",") if s]
    for s in states:
        if s not in STATES:
            raise ValueError(f"unknown state {s!r}; valid: {sorted(STATES)}")
    seeds = parse_seeds(args.seeds)
    if not args.analyse:
        run_missing(states, args.runset, seeds, Path(args.workdir))
    return analyse_main()


if __name__ == "__main__":
    raise SystemExit(main())
