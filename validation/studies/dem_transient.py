"""Averages after a transient: how often the drift test fires, and what ``transient="auto"`` does.

Issue 3 asks for "averages after a transient, with an honest standard error".  The error-bar
validation (``validation/studies/dem_error_bars.py``) found a slow transient at the inertial state
(phi = 0.55, gamma_hat = 1e-2, mu = 0.1, Hookean, N = 500): the ensemble p falls by 3.8 +- 1.8 %
from strain 2-4 to strain 10-12, which a fixed 2-strain transient does not remove.  This script

1. **synthetic**: the false-alarm rate of :func:`cohesive_rheology.dem.stationarity.drift_test` on
   stationary AR(1) series 4-200 correlation times long (many seeds) and on a damped
   oscillation (AR(2), ``rho ~ r^t cos(omega t / T)``, omega 1 and 2: the second correlation
   structure, not used to set the test's constants), the scatter of its fitted error against
   the exact sd of the difference (``n_eff_var_ln_err = n_eff Var(ln(err / exact))``, which
   sets :data:`~cohesive_rheology.dem.stationarity.DRIFT_ERR_LOGVAR`), its detection rate on an
   exponential decay, and where the MSER-5 rule truncates it against the minimum-MSE point;
   the results of the test with its earlier degrees of freedom (``nu = n_eff - 1``) are kept
   as ``synthetic_before_dof_change``;
2. **replicas**: applies the test to the cached DEM series of the error-bar validation
   (``data/dem_error_bars_series.npz``: 48 short replicas, strain 4, and 24 long ones, strain 12,
   per state; nothing is rerun) with the fixed transient, and emulates ``run(scene, strain=4,
   average_strain=2, transient="auto", max_strain=12)`` on the 24 long series: the auto run
   samples exactly like the long run (same trajectory, same ``sample_every``, since both have a
   strain limit of 12), checks its stop rule (:func:`~cohesive_rheology.dem.stationarity.stop_check`)
   at the first sample past strain 4 and then on the engine's schedule
   (:func:`~cohesive_rheology.dem.stationarity.check_due`), and stops on the first stationary
   window; the result is :func:`~cohesive_rheology.dem.result.result_from_samples` with
   ``transient="auto"`` of the series up to there.  The fixed runs are the same series cut at
   strain 4.  Compared: how often the test fires, the mean p against the late ensemble value
   (strain 10-12), and the replica scatter over the mean reported error.

Usage::

    nice -n 10 python validation/studies/dem_transient.py           # writes data/dem_transient.json
    python validation/studies/dem_transient.py --seeds 400          # fewer synthetic seeds (faster)
    python validation/studies/dem_transient.py --reuse-synthetic     # redo the replica part only

Writes ``data/dem_transient.json`` (results and provenance); the synthetic part is
checkpointed in ``data/dem_transient.partial.json`` and resumes there if killed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq
from scipy.signal import lfilter

from cohesive_rheology.dem import Scene
from cohesive_rheology.dem.result import result_from_samples
from cohesive_rheology.dem.stationarity import (
    DRIFT_ALPHA,
    DRIFT_ERR_LOGVAR,
    DRIFT_FIRST,
    DRIFT_LAST,
    DRIFT_MIN_DOF,
    MSER_BATCH,
    check_due,
    choose_window,
    drift_test,
    stop_check,
)
from cohesive_rheology.provenance import code_version

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from dem_error_bars import SERIES, STATES, load_cache

OUT = ROOT / "data" / "dem_transient.json"
PARTIAL = ROOT / "data" / "dem_transient.partial.json"


def ar1(n: int, tau_int: float, rng: np.random.Generator) -> np.ndarray:
    """Stationary unit-variance AR(1) series with integrated time ``tau_int`` samples."""
    a = (tau_int - 1.0) / (tau_int + 1.0)
    e = rng.standard_normal(n + 2000) * math.sqrt(1.0 - a * a)
    return lfilter([1.0], [1.0, -a], e)[2000:]


def ar2_coef(tau_int: float, omega: float) -> tuple[float, float]:
    """AR(2) ``y_t = a1 y_{t-1} + a2 y_{t-2} + e_t`` with complex roots ``r exp(+-i w)``,
    ``w = omega / T``, ``T = -1 / ln r``: a damped oscillation ``rho(t) ~ r^t cos(w t + c)``
    (anticorrelated lobe), with ``r`` chosen so that the integrated time is ``tau_int``."""
    def tint(r: float) -> float:
        w = -omega * math.log(r)
        a1, a2 = 2.0 * r * math.cos(w), -r * r
        g0 = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2) ** 2 - a1**2))
        return 1.0 / (1.0 - a1 - a2) ** 2 / g0

    r = brentq(lambda r: tint(r) - tau_int, 0.05, 0.99999)
    w = -omega * math.log(r)
    return 2.0 * r * math.cos(w), -r * r


def ar2(n: int, tau_int: float, rng: np.random.Generator, omega: float = 1.0) -> np.ndarray:
    """Stationary unit-variance AR(2) series (:func:`ar2_coef`), burnt in."""
    a1, a2 = ar2_coef(tau_int, omega)
    g0 = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2) ** 2 - a1**2))
    e = rng.standard_normal(n + 4000)
    return lfilter([1.0], [1.0, -a1, -a2], e)[4000:] / math.sqrt(g0)


def exact_delta_sd(process: str, n: int, tau_int: float, sigma: float) -> float:
    """Exact sd of ``mean(last 50 %) - mean(first 10 %)`` for the stationary process."""
    t = np.arange(n, dtype=float)
    if process == "ar1":
        rho = ((tau_int - 1.0) / (tau_int + 1.0)) ** t
    else:
        a1, a2 = ar2_coef(tau_int, float(process.split("=")[1]))
        rho = np.empty(n)
        rho[0], rho[1] = 1.0, a1 / (1.0 - a2)
        for k in range(2, n):
            rho[k] = a1 * rho[k - 1] + a2 * rho[k - 2]

    def s(m: int) -> float:  # sum_{i,j < m} rho(|i - j|)
        return float(m + 2.0 * np.sum((m - t[1:m]) * rho[1:m])) if m > 0 else 0.0

    a, nb = max(1, round(DRIFT_FIRST * n)), max(1, round(DRIFT_LAST * n))
    b = n - nb
    cov = 0.5 * (s(n) - s(b) - s(n - a) + s(b - a))
    return sigma * math.sqrt(s(a) / a**2 + s(nb) / nb**2 - 2.0 * cov / (a * nb))


# ------------------------------------------------------------------------------ synthetic
FALSE_ALARM_CASES = [("ar1", 240, 30.0), ("ar1", 300, 20.0), ("ar1", 1000, 20.0),
                     ("ar1", 1000, 5.0), ("ar1", 120, 30.0), ("ar1", 600, 20.0),
                     ("ar1", 1000, 10.0)]
# the second correlation structure, not used to set DRIFT_ERR_LOGVAR / DRIFT_MIN_DOF
FALSE_ALARM_CASES += [(f"ar2 omega={om:g}", n, tau) for om in (1.0, 2.0)
                      for n, tau in ((240, 30.0), (300, 20.0), (1000, 20.0), (1000, 5.0))]


def noise(process: str, n: int, tau_int: float, rng: np.random.Generator) -> np.ndarray:
    """A unit-variance stationary series: ``"ar1"`` or ``"ar2 omega=<w>"``."""
    if process == "ar1":
        return ar1(n, tau_int, rng)
    return ar2(n, tau_int, rng, float(process.split("=")[1]))


def synthetic(n_seeds: int) -> dict:
    done = json.loads(PARTIAL.read_text()) if PARTIAL.exists() else {}
    out: dict = {"false_alarm": done.get("false_alarm", []), "decay": done.get("decay", [])}
    have = {(r.get("process", "ar1"), r["n"], r["tau_int"]) for r in out["false_alarm"]}
    sig = 0.05
    for proc, n, tau in FALSE_ALARM_CASES:
        if (proc, n, tau) in have:
            continue
        rng = np.random.default_rng(1000 + n + int(tau) + (0 if proc == "ar1" else 7 * len(proc)))
        tests = [drift_test(1.0 + sig * noise(proc, n, tau, rng)) for _ in range(n_seeds)]
        z = np.array([t.z for t in tests])
        rate = float(np.mean([t.stationary is False for t in tests]))
        exact = exact_delta_sd(proc, n, tau, sig)
        ratio = np.array([t.delta_err for t in tests]) / exact
        n_eff = np.array([t.n_eff for t in tests])
        out["false_alarm"].append({
            "process": proc, "n": n, "tau_int": tau, "correlation_times": n / tau,
            "seeds": n_seeds, "rate": rate, "rate_err": math.sqrt(rate * (1 - rate) / n_seeds),
            "nominal": DRIFT_ALPHA,
            "rate_at_gaussian_3sigma": float(np.mean(np.abs(z) > 3.0)),
            "median_z_crit": float(np.median([t.z_crit for t in tests])),
            "median_dof": float(np.median([t.dof for t in tests])),
            "robust_sd_z": float(np.median(np.abs(z)) / 0.6745), "sd_z": float(z.std()),
            # how well the fitted error is determined: err / exact sd of delta, its scatter
            # in logs, and n_eff Var(ln err), which sets DRIFT_ERR_LOGVAR (AR(1) cases)
            "exact_delta_sd": exact,
            "err_ratio_q01_q05_q50_q95": [float(q)
                                          for q in np.percentile(ratio, [1, 5, 50, 95])],
            "sd_ln_err": float(np.log(ratio).std()),
            "median_n_eff": float(np.median(n_eff)),
            "n_eff_var_ln_err": float(np.median(n_eff) * np.log(ratio).var()),
            "flagged_err_ratio_median": float(np.median(
                ratio[[t.stationary is False for t in tests]])) if rate > 0 else None})
        PARTIAL.write_text(json.dumps(out, indent=1))
        print(f"false alarms, {proc}, {n / tau:.0f} correlation times: {rate:.4f} "
              f"(n_eff Var(ln err) {out['false_alarm'][-1]['n_eff_var_ln_err']:.2f})",
              flush=True)
    have = {(r["amplitude"], r["decay_samples"]) for r in out["decay"]}
    n, tau, sig = 1000, 10.0, 0.05
    for amp, t_dec in ((0.3, 50.0), (0.1, 50.0), (0.3, 20.0), (0.05, 100.0)):
        if (amp, t_dec) in have:
            continue
        d = np.arange(n // 2)
        m = n - d
        bias = amp * t_dec * np.exp(-d / t_dec) * (1 - np.exp(-m / t_dec)) / m
        d_opt = int(d[np.argmin(bias**2 + sig**2 * tau / m)])
        rng = np.random.default_rng(7 + int(100 * amp) + int(t_dec))
        flagged, cuts, dev_fixed, dev_auto, still, zs = [], [], [], [], [], []
        s = np.arange(n) * 0.01
        for _ in range(max(n_seeds // 10, 40)):
            x = 1.0 + amp * np.exp(-np.arange(n) / t_dec) + sig * ar1(n, tau, rng)
            fx = choose_window(s, x, x, transient_strain=0.0)
            au = choose_window(s, x, x, transient_strain=0.0, transient="auto")
            flagged.append(fx.drift_pressure.stationary is False)
            zs.append((fx.drift_pressure.z, fx.drift_pressure.z_crit))
            if au.truncated:
                cuts.append(au.start)
                still.append(au.drift_pressure.stationary is False)
            dev_fixed.append((fx.pressure.mean - 1) / fx.pressure.sem)
            dev_auto.append((au.pressure.mean - 1) / au.pressure.sem)
        out["decay"].append({
            "amplitude": amp, "decay_samples": t_dec, "n": n, "tau_int": tau, "noise_sd": sig,
            "seeds": len(flagged), "flagged": float(np.mean(flagged)),
            "median_z": float(np.median([z for z, _ in zs])),
            "median_z_crit": float(np.median([c for _, c in zs])),
            "mse_optimal_cut": d_opt, "mser_cut_median": float(np.median(cuts)) if cuts else None,
            "mser_cut_p05_p95": [float(np.percentile(cuts, 5)), float(np.percentile(cuts, 95))]
            if cuts else None,
            "still_flagged_after_cut": float(np.mean(still)) if still else None,
            "bias_in_errors_fixed": float(np.mean(dev_fixed)),
            "bias_in_errors_auto": float(np.mean(dev_auto))})
        PARTIAL.write_text(json.dumps(out, indent=1))
        print(f"decay A={amp} T={t_dec}: flagged {np.mean(flagged):.2f}, MSER cut median "
              f"{np.median(cuts) if cuts else 0} (MSE optimum {d_opt})", flush=True)
    return out


# ------------------------------------------------------------------------------ replicas
def _pt(rec: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    st = rec["stress"]
    return rec["strain"], np.trace(st, axis1=1, axis2=2) / 3.0, -st[:, 0, 2]


def _result(rec: dict, upto: int, average_strain: float, transient: str):
    s = rec["strain"]
    return result_from_samples(Scene.from_dict(rec["scene"]),
                               {"strain": s[:upto], "stress": rec["stress"][:upto]},
                               average_strain=average_strain, steps=0, wall_time=0.0,
                               transient=transient,
                               extra={"nominal_transient": float(s[upto - 1] - average_strain)})


def emulate_auto(rec: dict, strain: float, average_strain: float, max_strain: float) -> int:
    """Number of samples an ``transient="auto"`` run would have stopped at."""
    s, p, tau = _pt(rec)
    t_min = strain - average_strain
    for k in range(1, s.size + 1):
        if s[k - 1] < strain - 1e-12:
            continue
        if s[k - 1] >= max_strain - 1e-9:
            return k
        first = k < 2 or s[k - 2] < strain - 1e-12
        if first or check_due(k):
            stop, _, _ = stop_check(s[:k], p[:k], tau[:k], transient_strain=t_min,
                                    target_rel_err=None, transient="auto")
            if stop:
                return k
    return s.size


def summary(results: list, late: float) -> dict:
    x = np.array([r.pressure for r in results])
    zp = np.array([r.drift_pressure_z for r in results])
    zt = np.array([r.drift_shear_stress_z for r in results])
    e = np.array([r.pressure_err for r in results])
    m = len(results)
    ratio = float(x.std(ddof=1) / e.mean())
    return {
        "replicas": m, "p_mean": float(x.mean()), "p_mean_err": float(x.std(ddof=1) / math.sqrt(m)),
        "p_rel_to_late": float(x.mean() / late - 1.0),
        "p_rel_to_late_err": float(x.std(ddof=1) / math.sqrt(m) / late),
        "scatter": float(x.std(ddof=1)), "mean_err": float(e.mean()), "ratio": ratio,
        "ratio_unc": ratio / math.sqrt(2 * (m - 1)),
        "fired": float(np.mean([r.stationary is False for r in results])),
        "fired_count": int(sum(r.stationary is False for r in results)),
        "mean_z_p": float(zp.mean()), "mean_z_tau": float(zt.mean()),
        # the drift of the ensemble, which one run cannot resolve: Stouffer's combination
        # sum z / sqrt(M) (assumes unit-variance z), and the t statistic of the z-scores
        # mean(z) / (sd(z) / sqrt(M)) (robust to their heavier tails)
        "pooled_z_p": float(zp.sum() / math.sqrt(m)), "pooled_z_tau": float(zt.sum() / math.sqrt(m)),
        "t_of_z_p": float(zp.mean() / (zp.std(ddof=1) / math.sqrt(m))),
        "t_of_z_tau": float(zt.mean() / (zt.std(ddof=1) / math.sqrt(m))),
        "sd_z_p": float(zp.std(ddof=1)), "sd_z_tau": float(zt.std(ddof=1)),
        "mean_drift_p": float(np.mean([r.drift_pressure for r in results])),
        "mean_strain_run": float(np.mean([r.strain for r in results])),
        "mean_transient_strain": float(np.mean([r.transient_strain for r in results])),
        # auto runs whose window starts later than the minimum transient
        "truncated": int(sum(r.transient == "auto"
                             and r.transient_strain > r.extra["nominal_transient"] + 1e-9
                             for r in results)),
    }


def replicas() -> dict:
    cache = load_cache()
    out: dict = {}
    for state in ("inertial", "quasistatic"):
        longs = sorted((r for r in cache.values() if r["state"] == state and r["runset"] == "long"),
                       key=lambda r: r["seed"])
        shorts = sorted((r for r in cache.values()
                         if r["state"] == state and r["runset"] == "short"),
                        key=lambda r: r["seed"])
        late_vals = []
        for r in longs:
            s, p, _ = _pt(r)
            late_vals.append(p[s >= 10.0 - 1e-9].mean())
        late = float(np.mean(late_vals))
        st: dict = {"late_p_strain_10_12": late,
                    "late_p_err": float(np.std(late_vals, ddof=1) / math.sqrt(len(late_vals)))}
        # the campaign's run (strain 4, average 2) from the long trajectories, fixed and auto
        fixed, auto = [], []
        for r in longs:
            s, _, _ = _pt(r)
            k4 = int(np.searchsorted(s, 4.0 - 1e-9)) + 1
            fixed.append(_result(r, k4, 2.0, "fixed"))
            k = emulate_auto(r, 4.0, 2.0, 12.0)
            auto.append(_result(r, k, s[k - 1] - 2.0, "auto"))
        st["long_cut_at_4_fixed"] = summary(fixed, late)
        st["long_auto_strain4_max12"] = summary(auto, late)
        st["auto_stop_strains"] = [float(r.strain) for r in auto]
        st["auto_transient_strains"] = [float(r.transient_strain) for r in auto]
        st["auto_ended_nonstationary"] = int(sum(r.stationary is False for r in auto))
        # the long runs as run (average over the last 10) and the short replicas (strain 4)
        st["long_as_run_avg10"] = summary([_result(r, r["strain"].size, 10.0, "fixed")
                                           for r in longs], late)
        st["short_fixed"] = summary([_result(r, r["strain"].size, 2.0, "fixed") for r in shorts],
                                    late)
        st["short_auto_truncation_only"] = summary(
            [_result(r, r["strain"].size, 2.0, "auto") for r in shorts], late)
        # averaged from the start of shear (no transient): how often it is flagged
        for hi in (2.0, 4.0):
            zs = []
            for r in longs:
                s, p, tau = _pt(r)
                k = int(np.searchsorted(s, hi - 1e-9)) + 1
                w = choose_window(s[:k], p[:k], tau[:k], transient_strain=0.0)
                zs.append(w.stationary is False)
            st[f"from_start_to_{hi:g}_fired"] = float(np.mean(zs))
        out[state] = st
        a, f = st["long_auto_strain4_max12"], st["long_cut_at_4_fixed"]
        print(f"{state}: fixed (strain 4, avg 2) fired {f['fired_count']}/{f['replicas']}, "
              f"p {100 * f['p_rel_to_late']:+.2f} +- {100 * f['p_rel_to_late_err']:.2f} % vs "
              f"late, ratio {f['ratio']:.2f}; auto fired {a['fired_count']}, p "
              f"{100 * a['p_rel_to_late']:+.2f} %, ratio {a['ratio']:.2f}, mean strain "
              f"{a['mean_strain_run']:.2f}", flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=1000,
                    help="synthetic seeds per false-alarm case (a tenth, at least 40, per decay "
                         "case); data/dem_transient.json has 1000")
    ap.add_argument("--reuse-synthetic", action="store_true",
                    help="keep the synthetic part of an existing data/dem_transient.json")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    prev = json.loads(OUT.read_text()) if OUT.exists() else None
    old = prev if args.reuse_synthetic else None
    # the synthetic results of the test before its degrees of freedom were changed
    # (nu = n_eff - 1 up to code version 0.1.0+git.4ae811e), kept for comparison
    before = (prev or {}).get("synthetic_before_dof_change")
    if before is None and prev is not None and "critical" in prev.get("drift_test", {}) \
            and "n_eff - 1" in prev["drift_test"]["critical"]:
        before = {"code_version": prev.get("synthetic_code_version"),
                  "critical": prev["drift_test"]["critical"], **prev["synthetic"]}
    if old is not None:
        syn = old["synthetic"]
        syn_wall = old["wall_time_s"]["synthetic"]
        syn_version = old.get("synthetic_code_version", old["code_version"])
    else:
        syn = synthetic(args.seeds)
        syn_wall = time.perf_counter() - t0
        syn_version = code_version()
    t1 = time.perf_counter()
    rep = replicas()
    meta = {
        "script": "validation/studies/dem_transient.py",
        "code_version": code_version(),
        "drift_test": {"alpha": DRIFT_ALPHA,
                       "critical": f"Student t, nu = max(n_eff / (2 x {DRIFT_ERR_LOGVAR:g}), "
                                   f"{DRIFT_MIN_DOF:g}) of the reference",
                       "err_logvar": DRIFT_ERR_LOGVAR, "min_dof": DRIFT_MIN_DOF,
                       "first": DRIFT_FIRST, "last": DRIFT_LAST,
                       "reference": "window after its first 10 %, quadratic trend removed, detrended blocking expectation"},
        "mser_batch": MSER_BATCH,
        "replica_series": str(SERIES.relative_to(ROOT)),
        "replica_series_code_version": sorted({r["code_version"] for r in load_cache().values()}),
        "states": {k: v.to_dict() for k, v in STATES.items()},
        "auto_emulation": {"strain": 4.0, "average_strain": 2.0, "max_strain": 12.0},
        "synthetic": syn,
        "synthetic_code_version": syn_version,
        "synthetic_before_dof_change": before,
        "replicas": rep,
        "wall_time_s": {"synthetic": syn_wall, "replicas": time.perf_counter() - t1},
        "machine": platform.node(), "python": platform.python_version(),
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    tmp = OUT.with_name(OUT.name + ".tmp")
    tmp.write_text(json.dumps(meta, indent=1))
    os.replace(tmp, OUT)
    PARTIAL.unlink(missing_ok=True)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
