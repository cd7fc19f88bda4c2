"""Model no more than needed: DEM error against wall time over time step, vdW cutoff and N.

Issue 3, "speed against accuracy".  Two state points at phi = 0.58, gamma_hat = 1e-2,
mu = 0.1, Hookean (intermediate regime, inertial number I ~ 0.25, where a unit of strain costs
only ~3000 time steps, so that a 1 % statistical error is affordable):

* ``inertial``: no cohesion;
* ``cohesive``: van der Waals, Bo* = 2e-3 (cohesion raises p by ~15 % and Z from 2.7 to 4.5).

One setting at a time is coarsened from a fine reference:

* time step ``dt_fraction`` = t_c/200 (reference) ... t_c/10, and on to t_c/2 to find where it
  fails (both states);
* vdW cutoff ``s_max`` = d/4 (reference, the paper's value) down to 3 s_min (cohesive state);
* particle number N = 250 ... 8000 (reference: 8000; both states).

Every run is long enough for a ~1 % standard error of p and tau (``target_rel_err``; N = 2000
needs about 20 strains; a smaller N runs longer, the cost per point is about the same), the
references to ~0.7 %.  Each finished point is cached (series and result) in
``data/dem_speed_accuracy_series.npz``; a killed script resumes with the points not yet done
(the one in flight from its engine checkpoint in ``--workdir``).  The errors are re-computed
from the cached series with the installed estimator
(:func:`cohesive_rheology.dem.result.result_from_samples`) whenever the script is run, so
``--replot`` after an estimator change needs no new runs.

The verdict: per sweep, the cheapest setting that, together with every finer one, deviates
from the reference by less than 3 combined standard errors OR by less than 1 % (p and eta);
a point whose own error stayed above 3 % (the run could not reach the target) stops it.
The s_max and the inertial N references are pooled from two independent packings.

Usage::

    python validation/bench/dem_speed_accuracy.py          # run what is missing, write data + chart
    python validation/bench/dem_speed_accuracy.py --replot    # no runs: re-analyse the cache
    python validation/bench/dem_speed_accuracy.py --plan      # list the points and the cache state
    python validation/bench/dem_speed_accuracy.py --throughput  # particle-steps/s over s_max
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

from cohesive_rheology.dem import Scene, run
from cohesive_rheology.dem.builtin import DEMBlowUpError
from cohesive_rheology.dem.result import result_from_samples
from cohesive_rheology.provenance import code_version

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # validation/: series_cache
import series_cache  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SERIES = ROOT / "data" / "dem_speed_accuracy_series.npz"
#: record fields kept as arrays in SERIES: (name in the file, dtype)
SERIES_ARRAYS = {"strain_series": ("strain", float), "stress_series": ("stress", float)}
DATA = ROOT / "data" / "dem_speed_accuracy.csv"
META = ROOT / "data" / "dem_speed_accuracy.json"
FIG = ROOT / "docs" / "figures" / "dem_speed_accuracy.png"

STATES = {
    "inertial": Scene(phi=0.58, gamma_hat=1e-2, mu=0.1, contact="hookean", cohesion="none",
                      n_particles=2000, seed=11),
    "cohesive": Scene(phi=0.58, gamma_hat=1e-2, mu=0.1, contact="hookean", cohesion="vdw",
                      bond=2e-3, n_particles=2000, seed=11),
}
TRANSIENT = 2.0  # strain discarded before averaging
TARGET = 0.01  # relative standard error of p and tau asked of every run
TARGET_REF = 0.007  # ... of the references
NSIGMA = 3.0  # a deviation is significant beyond NSIGMA combined standard errors (3, not 2:
#               each sweep makes 6-7 comparisons, 33 in all)
TOL = {"pressure": 0.01, "stress_ratio": 0.01}  # ... and practically relevant beyond these
UNRESOLVED = 3.0  # a point whose own error exceeds 3 x TARGET cannot be certified
DTS = [1 / 200, 1 / 100, 1 / 50, 1 / 20, 1 / 10, 1 / 5, 1 / 3, 1 / 2]
NS = [250, 500, 1000, 2000, 4000, 8000]
EXTRA_REF_SEEDS = {("s_max", "cohesive"): (12,), ("n_particles", "inertial"): (12,)}


def smaxes() -> list[float]:
    s_min = STATES["cohesive"].s_min
    return [0.25, 0.1, 0.03, 0.01, 0.003, 10 * s_min, 3 * s_min]


def plan() -> list[tuple[str, str, float, Scene, bool]]:
    """(sweep, state, setting, scene, is_reference) in run order (cheap sweeps first)."""
    pts: list[tuple[str, str, float, Scene, bool]] = []
    for st in ("inertial", "cohesive"):
        for f in DTS:
            pts.append(("dt_fraction", st, f, STATES[st].replace(dt_fraction=f), f == DTS[0]))
    for s in smaxes():
        pts.append(("s_max", "cohesive", s, STATES["cohesive"].replace(s_max=s), s == 0.25))
    for st in ("inertial", "cohesive"):
        for n in NS:
            pts.append(("n_particles", st, n, STATES[st].replace(n_particles=n), n == NS[-1]))
    # second, independent references (another packing), pooled with the first: the first
    # s_max reference ran 2.6 % below all six coarser cut-offs (which agree with each other),
    # the first inertial N = 8000 run 0.9-2.4 % below all smaller N
    for (sweep, st), seeds in EXTRA_REF_SEEDS.items():
        setting = {"s_max": 0.25, "n_particles": NS[-1]}[sweep]
        base = STATES[st].replace(**{sweep: setting})
        for seed in seeds:
            pts.append((sweep, st, setting, base.replace(seed=seed), True))
    return pts


def run_params(scene: Scene, ref: bool) -> dict:
    """Run lengths: a ~1 % error needs about 18 strains of averaging at N = 2000 (scaling as
    1/N); the engine stops as soon as ``target_rel_err`` is reached."""
    max_avg = min(250.0, 60.0 * 2000.0 / scene.n_particles)
    return {"strain": TRANSIENT + 2.0, "average_strain": 2.0,
            "target_rel_err": TARGET_REF if ref else TARGET,
            "max_strain": TRANSIENT + max_avg}


def key_of(scene: Scene, params: dict) -> str:
    blob = json.dumps({"scene": scene.to_dict(), "run": params}, sort_keys=True)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


# ------------------------------------------------------------------------------ cache
def load_cache() -> dict[str, dict]:
    """``{key: record}`` of the simulated points (a failed one without its series)."""
    return series_cache.load(SERIES, {f: a for f, (a, _) in SERIES_ARRAYS.items()})


def save_cache(cache: dict[str, dict]) -> None:
    series_cache.save(SERIES, cache, SERIES_ARRAYS)


def simulate(scene: Scene, params: dict, workdir: Path, key: str) -> dict:
    workdir.mkdir(parents=True, exist_ok=True)
    ck = workdir / f"{key}.npz"
    t0 = time.perf_counter()
    rec: dict = {"scene": scene.to_dict(), "run": params}
    try:
        res = run(scene, progress=False, checkpoint=ck, checkpoint_every=60.0, **params)
    except DEMBlowUpError as exc:
        rec.update(failed=True, error=str(exc)[:300], wall_time=time.perf_counter() - t0,
                   code_version=code_version())
        ck.unlink(missing_ok=True)
        return rec
    with np.load(ck, allow_pickle=False) as z:
        rec["strain_series"] = np.array(z["sample_strain"], dtype=float)
        rec["stress_series"] = np.array(z["sample_stress"], dtype=float)
    rec.update(failed=False, error="", wall_time=res.wall_time,
               shear_wall_time=res.extra["shear_wall_time"], steps=res.steps,
               strain_run=res.strain, average_strain_run=res.average_strain,
               particle_steps_per_s=res.particle_steps_per_s, code_version=res.code_version,
               engine=res.engine, stop_reason=res.extra.get("stop_reason"),
               homogeneous=bool(res.homogeneous), coordination=res.coordination,
               as_run={q: getattr(res, q) for q in ("pressure", "pressure_err", "stress_ratio",
                                                    "stress_ratio_err", "shear_stress",
                                                    "shear_stress_err")})
    ck.unlink(missing_ok=True)
    return rec


# ------------------------------------------------------------------------------ analysis
def analyse_point(rec: dict) -> dict:
    """Averages and errors of a cached point with the installed estimator."""
    if rec.get("failed"):
        return {}
    scene = Scene.from_dict(rec["scene"])
    s = rec["strain_series"]
    res = result_from_samples(scene, {"strain": s, "stress": rec["stress_series"]},
                              average_strain=float(s[-1] - TRANSIENT), steps=rec["steps"],
                              wall_time=rec["wall_time"])
    return {"pressure": res.pressure, "pressure_err": res.pressure_err,
            "stress_ratio": res.stress_ratio, "stress_ratio_err": res.stress_ratio_err,
            "shear_stress": res.shear_stress, "shear_stress_err": res.shear_stress_err,
            "converged": res.converged, "n_samples": res.n_samples}


def build_rows(cache: dict[str, dict]) -> list[dict]:
    rows = []
    for sweep, st, setting, scene, ref in plan():
        params = run_params(scene, ref)
        key = key_of(scene, params)
        rec = cache.get(key)
        if rec is None:
            continue
        row = {"sweep": sweep, "state": st, "setting": setting, "reference": ref, "key": key,
               **scene.to_dict(), "target_rel_err": params["target_rel_err"],
               "failed": bool(rec.get("failed")), "error": rec.get("error", ""),
               "wall_time": rec.get("wall_time")}
        if not rec.get("failed"):
            row.update(analyse_point(rec))
            for k in ("shear_wall_time", "steps", "strain_run", "average_strain_run",
                      "particle_steps_per_s", "stop_reason", "homogeneous", "coordination",
                      "code_version"):
                row[k] = rec.get(k)
            row["pressure_err_as_run"] = rec["as_run"]["pressure_err"]
            row["stress_ratio_err_as_run"] = rec["as_run"]["stress_ratio_err"]
        rows.append(row)
    for sweep in ("dt_fraction", "s_max", "n_particles"):
        for st in STATES:
            rr = [r for r in rows if r["sweep"] == sweep and r["state"] == st]
            refs = [r for r in rr if r["reference"] and not r["failed"]]
            if not refs:
                continue
            ref = {}  # inverse-variance pool of the reference runs (independent seeds)
            for q in ("pressure", "stress_ratio"):
                w = np.array([1.0 / r[q + "_err"] ** 2 for r in refs])
                ref[q] = float(np.sum(w * [r[q] for r in refs]) / w.sum())
                ref[q + "_err"] = float(1.0 / math.sqrt(w.sum()))
            for r in rr:
                if r["failed"]:
                    continue
                for q in ("pressure", "stress_ratio"):
                    d = r[q] - ref[q]
                    s = math.hypot(r[q + "_err"], ref[q + "_err"])
                    r[q + "_dev"] = d / abs(ref[q])
                    r[q + "_dev_sigma"] = d / s if len(refs) > 1 or not r["reference"] else 0.0
                    r[q + "_stat_rel"] = r[q + "_err"] / abs(r[q])
                    r[q + "_ref_pooled"] = ref[q]
                    r[q + "_ref_pooled_err"] = ref[q + "_err"]
    return rows


def verdict(rows: list[dict]) -> dict:
    """Per sweep and state: the cheapest setting that, with every finer one, deviates from the
    reference by less than NSIGMA combined standard errors or less than TOL (relative)."""
    out: dict = {}
    for sweep in ("dt_fraction", "s_max", "n_particles"):
        for st in STATES:
            rr = [r for r in rows if r["sweep"] == sweep and r["state"] == st]
            if not rr:
                continue
            # order fine -> coarse: dt ascending, s_max descending, N descending
            rr.sort(key=lambda r: r["setting"], reverse=(sweep != "dt_fraction"))
            if not rr[0]["reference"] or "pressure_dev" not in rr[0]:
                continue  # reference not run yet
            best = rr[0]["setting"]
            why = "reference"
            for r in rr[1:]:
                if r["reference"]:
                    continue
                if r["failed"]:
                    why = f"{r['setting']:g} fails"
                    break
                unresolved = [q for q in ("pressure", "stress_ratio")
                              if r[q + "_stat_rel"] > UNRESOLVED * TARGET]
                if unresolved:
                    why = (f"{r['setting']:g} unresolved: " + ", ".join(
                        f"{q} {100 * r[q + '_dev']:+.1f} % with a {100 * r[q + '_stat_rel']:.1f} %"
                        " error" for q in unresolved))
                    break
                bad = [q for q in ("pressure", "stress_ratio")
                       if abs(r[q + "_dev_sigma"]) > NSIGMA and abs(r[q + "_dev"]) > TOL[q]]
                if bad:
                    why = (f"{r['setting']:g} deviates: " + ", ".join(
                        f"{q} {100 * r[q + '_dev']:+.2f} % ({r[q + '_dev_sigma']:+.1f} sigma)"
                        for q in bad))
                    break
                best = r["setting"]
                why = "all coarser settings tested pass"
            out[f"{sweep}/{st}"] = {"cheapest_ok": best, "stops_at": why}
    return out


def write_outputs(rows: list[dict], cache: dict[str, dict], wall_total: float) -> dict:
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    DATA.parent.mkdir(parents=True, exist_ok=True)
    with open(DATA, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    v = verdict(rows)
    versions = sorted({str(r.get("code_version")) for r in cache.values()})
    META.write_text(json.dumps({
        "script": "validation/bench/dem_speed_accuracy.py",
        "code_version_runs": versions,
        "code_version_analysis": code_version(),
        "engine": "builtin",
        "states": {k: s.to_dict() for k, s in STATES.items()},
        "transient_strain": TRANSIENT,
        "target_rel_err": TARGET, "target_rel_err_reference": TARGET_REF,
        "references": {"dt_fraction": DTS[0], "s_max": 0.25, "n_particles": NS[-1]},
        "verdict_rule": f"cheapest setting that, with every finer one, keeps p and eta within "
                        f"{NSIGMA} combined standard errors of the reference or within "
                        f"{TOL['pressure']:.0%} (p) / {TOL['stress_ratio']:.0%} (eta) of it; a "
                        f"point with its own error above {UNRESOLVED * TARGET:.0%} stops it",
        "verdict": v,
        "seeds": [STATES["inertial"].seed],
        "wall_time_runs_s": float(sum(r.get("wall_time") or 0.0 for r in cache.values())),
        "wall_time_this_invocation_s": wall_total,
        "machine": platform.platform(),
        "python": sys.version.split()[0],
        "nice": "runs under nice -n 10 on a shared 2-core machine: wall times include contention",
    }, indent=2))
    return v


def plot(rows: list[dict], v: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    panels = [("dt_fraction", "inertial"), ("dt_fraction", "cohesive"), ("s_max", "cohesive"),
              ("n_particles", "inertial"), ("n_particles", "cohesive")]
    lab = {"dt_fraction": lambda s: f"t_c/{1 / s:.0f}", "s_max": lambda s: f"{s:.2g}d",
           "n_particles": lambda s: f"N={s:g}"}
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5))
    for ax, (sweep, st) in zip(axes.flat, panels):
        rr = [r for r in rows if r["sweep"] == sweep and r["state"] == st]
        good = [r for r in rr if not r["failed"] and not r["reference"] and "pressure_dev" in r]
        ref = [r for r in rr if r["reference"] and not r["failed"]]
        if not good or not ref:
            ax.set_title(f"{st}: {sweep}: not run yet", fontsize=9)
            continue
        for q, c, m, name, dx in (("pressure", "C0", "o", "p", 0.97), ("stress_ratio", "C3", "s", "eta", 1.03)):
            x = np.array([r["wall_time"] for r in good]) * dx
            y = np.array([100 * r[q + "_dev"] for r in good])
            e = np.array([100 * math.hypot(r[q + "_err"], r[q + "_ref_pooled_err"])
                          / abs(r[q + "_ref_pooled"]) for r in good])
            ax.errorbar(x, y, yerr=e, fmt=m, color=c, mfc="none", capsize=2,
                        label=f"{name} - {name}_ref (1 sigma)")
        for r in good:
            ax.annotate(lab[sweep](r["setting"]), (r["wall_time"], 100 * r["pressure_dev"]),
                        fontsize=7, textcoords="offset points", xytext=(4, 4))
        for r in rr:
            if r["failed"]:
                ax.text(0.02, 0.04, f"{lab[sweep](r['setting'])}: blow-up detected, run stopped",
                        transform=ax.transAxes, fontsize=8)
        if ref:
            ax.axvline(ref[0]["wall_time"], color="0.7", lw=0.8, ls=":")
        ax.axhspan(-100 * TOL["pressure"], 100 * TOL["pressure"], color="0.9", zorder=0)
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("wall time of the run (s)")
        ax.set_ylabel("deviation from the reference (%)")
        k = f"{sweep}/{st}"
        best = v.get(k, {}).get("cheapest_ok")
        nref = f" x{len(ref)} seeds" if len(ref) > 1 else ""
        ax.set_title(f"{st}: {sweep} (ref {lab[sweep](ref[0]['setting'])}{nref}, dotted); "
                     f"cheapest OK: {lab[sweep](best) if best is not None else '?'}", fontsize=9)
        ax.legend(fontsize=7, loc="upper left")
    ax = axes.flat[-1]
    ax.axis("off")
    sc = STATES["cohesive"]
    ax.text(0.0, 0.95, "Built-in DEM, Hookean, mu = 0.1,\n"
            f"phi = {sc.phi}, gamma_hat = {sc.gamma_hat:g};\n"
            f"cohesive: vdW Bo* = {sc.bond:g}.\n"
            f"Each run: transient {TRANSIENT:g} strains, then until the\n"
            f"standard errors of p and tau are < {TARGET:.0%}\n"
            f"(references < {TARGET_REF:.1%}).\n"
            "Grey band: +-1 %. Bars: combined 1-sigma error.\n"
            "Wall times on a shared 2-core machine (nice 10).", va="top", fontsize=9)
    fig.tight_layout()
    FIG.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIG, dpi=110)


THROUGHPUT = ROOT / "data" / "dem_speed_accuracy_throughput.csv"


def throughput(repeats: int = 2, strain: float = 0.6) -> list[dict]:
    """Particle-steps per second of the cohesive state for each s_max and of both states at
    N = 2000, t_c/50, one after the other in one process (best of ``repeats``): the wall times
    of the sweep runs are not comparable on a shared machine, these are."""
    rows = []
    cases = [("cohesive", s) for s in smaxes()] + [("inertial", None)]
    for st, sm in cases:
        scene = STATES[st] if sm is None else STATES[st].replace(s_max=sm)
        best = 0.0
        for _ in range(repeats):
            res = run(scene, strain=strain, average_strain=strain / 2, progress=False)
            best = max(best, res.particle_steps_per_s)
        rows.append({"state": st, "s_max": scene.s_max, "n_particles": scene.n_particles,
                     "dt_fraction": scene.dt_fraction, "steps": res.steps,
                     "particle_steps_per_s": best, "coordination": res.coordination,
                     "n_pairs": res.extra.get("n_pairs"), "code_version": res.code_version})
        print(f"  {st:9s} s_max={scene.s_max:<8.3g} {best:.3g} particle-steps/s "
              f"(pairs in the Verlet list: {res.extra.get('n_pairs')})", flush=True)
    with open(THROUGHPUT, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--replot", action="store_true", help="no runs: re-analyse the cache")
    ap.add_argument("--plan", action="store_true", help="list the points and exit")
    ap.add_argument("--throughput", action="store_true",
                    help="only measure particle-steps/s over s_max (same process, best of 2)")
    ap.add_argument("--workdir", default="/tmp/dem_speed_accuracy",
                    help="engine checkpoints of the point in flight")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    cache = load_cache()
    pts = plan()
    if args.throughput:
        throughput()
        return 0
    if args.plan:
        for sweep, st, setting, scene, ref in pts:
            k = key_of(scene, run_params(scene, ref))
            print(f"{sweep:12s} {st:9s} {setting:10.4g} ref={ref!s:5s} {k} "
                  f"{'cached' if k in cache else 'todo'}")
        return 0
    if not args.replot:
        todo = []
        for sweep, st, setting, scene, ref in pts:
            params = run_params(scene, ref)
            k = key_of(scene, params)
            if k not in cache and k not in [t[0] for t in todo]:
                todo.append((k, sweep, st, setting, scene, params))
        for i, (k, sweep, st, setting, scene, params) in enumerate(todo):
            rec = simulate(scene, params, Path(args.workdir), k)
            cache[k] = rec
            save_cache(cache)
            if rec["failed"]:
                print(f"[{i + 1}/{len(todo)}] {st} {sweep}={setting:g}: FAILED "
                      f"({rec['error'][:100]}...)", flush=True)
            else:
                a = rec["as_run"]
                print(f"[{i + 1}/{len(todo)}] {st} {sweep}={setting:g}: p={a['pressure']:.5g}"
                      f"±{a['pressure_err']:.2g} eta={a['stress_ratio']:.4f}"
                      f"±{a['stress_ratio_err']:.4f} strain={rec['strain_run']:.1f} "
                      f"wall={rec['wall_time']:.0f}s", flush=True)
    rows = build_rows(cache)
    v = write_outputs(rows, cache, time.perf_counter() - t_start)
    plot(rows, v)
    print(f"wrote {DATA}, {META}, {FIG}")
    for r in rows:
        if r["failed"]:
            print(f"  {r['state']:9s} {r['sweep']:12s} {r['setting']:10.4g}  FAILED")
            continue
        print(f"  {r['state']:9s} {r['sweep']:12s} {r['setting']:10.4g}  "
              f"p {100 * r.get('pressure_dev', 0):+6.2f}% ({r.get('pressure_dev_sigma', 0):+5.1f} s) "
              f"eta {100 * r.get('stress_ratio_dev', 0):+6.2f}% ({r.get('stress_ratio_dev_sigma', 0):+5.1f} s) "
              f"stat p {100 * r.get('pressure_stat_rel', 0):.2f}% eta {100 * r.get('stress_ratio_stat_rel', 0):.2f}% "
              f"wall {r['wall_time']:.0f}s {r.get('particle_steps_per_s', 0):.3g} ps/s")
    print("cheapest settings that (with every finer one) keep p and eta within "
          f"{NSIGMA} sigma or {TOL['pressure']:.0%} of the reference:")
    for k, val in v.items():
        print(f"  {k}: {val['cheapest_ok']}  ({val['stops_at']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
