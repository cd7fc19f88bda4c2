"""Model no more than needed: DEM error against wall time over time step, vdW cutoff and N.

Issue 3, "speed against accuracy".  One cohesive state point (Hookean + vdW, mu = 0.1,
Bo* = 5e-4, phi = 0.60, gamma_hat = 3e-3 by default) is run with the built-in engine while
one setting at a time is coarsened from a fine reference:

* time step ``dt_fraction`` = t_c/200 (reference) ... t_c/10, and on to t_c/2 to find where it fails;
* vdW cutoff ``s_max`` = d/4 (reference, the paper's value) down to 10 s_min;
* particle number N = 250 ... 2000 (8000 with ``--full``; reference: the largest N).

For each run the script records p and eta with their block-averaged standard errors, the
deviation from the reference, and the wall time, writes ``data/dem_speed_accuracy.csv`` (+ a
JSON provenance sidecar) and ``docs/figures/dem_speed_accuracy.png``, and prints the cheapest
setting of each kind whose deviation (with that of every finer setting) stays within the
statistical error (3 sigma of the difference).  Every setting runs two seeds (independent
packings), pooled.

Usage::

    python validation/dem_speed_accuracy.py            # quick: N = 500, strain 5, 2 seeds (~12 min)
    python validation/dem_speed_accuracy.py --full     # N up to 8000, strain 8 (hours)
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
from cohesive_rheology.dem.engine import DEMBlowUpError
from cohesive_rheology.dem.result import code_version

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "dem_speed_accuracy.csv"
META = ROOT / "data" / "dem_speed_accuracy.json"
FIG = ROOT / "docs" / "figures" / "dem_speed_accuracy.png"


def base_scene(n: int) -> Scene:
    return Scene(phi=0.60, gamma_hat=3e-3, mu=0.1, contact="hookean", cohesion="vdw",
                 bond=5e-4, n_particles=n, seed=11)


SEEDS = (11, 12)
NSIGMA = 3.0


def one(sweep: str, setting: float, scene: Scene, strain: float, avg: float) -> dict:
    """Run ``scene`` with each of :data:`SEEDS` (independent packings) and pool: the mean of
    the seeds, its error from the block-averaged errors; the wall time is per run (mean)."""
    t0 = time.perf_counter()
    row = {"sweep": sweep, "setting": setting, **scene.to_dict()}
    row["seed"] = "+".join(str(s) for s in SEEDS)
    res = []
    for seed in SEEDS:
        try:
            res.append(run(scene.replace(seed=seed), strain=strain, average_strain=avg,
                           progress=False))
        except DEMBlowUpError as exc:
            row.update(failed=True, error=str(exc)[:200],
                       wall_time=(time.perf_counter() - t0) / len(SEEDS))
            print(f"  {sweep}={setting:g}: FAILED ({str(exc)[:90]}...)", flush=True)
            return row
    k = len(res)
    pool = {}
    for q in ("pressure", "stress_ratio"):
        pool[q] = float(np.mean([getattr(r, q) for r in res]))
        pool[q + "_err"] = float(math.sqrt(sum(getattr(r, q + "_err") ** 2 for r in res)) / k)
        pool[q + "_seed_spread"] = float(np.std([getattr(r, q) for r in res], ddof=1))
    row.update(failed=False, error="", **pool,
               coordination=float(np.mean([r.coordination for r in res])),
               homogeneous=all(bool(r.homogeneous) for r in res),
               converged=all(r.converged for r in res), steps=res[0].steps,
               wall_time=float(np.mean([r.wall_time for r in res])),
               shear_wall_time=float(np.mean([r.extra["shear_wall_time"] for r in res])),
               particle_steps_per_s=float(np.mean([r.particle_steps_per_s for r in res])))
    print(f"  {sweep}={setting:g}: p={row['pressure']:.4g}±{row['pressure_err']:.2g} "
          f"eta={row['stress_ratio']:.4f}±{row['stress_ratio_err']:.3f} "
          f"wall/run={row['wall_time']:.1f}s", flush=True)
    return row


def add_errors(rows: list[dict], ref: dict) -> None:
    for r in rows:
        if r.get("failed"):
            continue
        for q in ("pressure", "stress_ratio"):
            d = r[q] - ref[q]
            s = math.hypot(r[q + "_err"], ref[q + "_err"]) if r is not ref else r[q + "_err"]
            r[q + "_dev"] = abs(d) / abs(ref[q])
            r[q + "_dev_sigma"] = abs(d) / s if (s > 0 and r is not ref) else 0.0
            r[q + "_stat_rel"] = r[q + "_err"] / abs(r[q])


def cheapest(dt_rows: list[dict], sm_rows: list[dict], n_rows: list[dict]) -> dict:
    """Per sweep, the cheapest setting that, with every finer one, keeps p and eta within
    NSIGMA (= 3) combined standard errors of the reference (3, not 2: each sweep makes about
    ten comparisons).  Rows are ordered fine to coarse
    (N: the reference, the largest, last)."""
    verdict = {}
    for name, rr in (("dt_fraction", dt_rows), ("s_max", sm_rows), ("n_particles", n_rows[::-1])):
        best = rr[0]["setting"]
        for r in rr[1:]:
            if r.get("failed") or r["pressure_dev_sigma"] > NSIGMA or r["stress_ratio_dev_sigma"] > NSIGMA:
                break
            best = r["setting"]
        verdict[name] = best
    return verdict


def load_rows(path: Path) -> list[dict]:
    """Rows of a previous run (``--replot``), numbers converted back."""
    out = []
    with open(path) as fh:
        for r in csv.DictReader(fh):
            row: dict = {}
            for k, v in r.items():
                if v in ("True", "False"):
                    row[k] = v == "True"
                else:
                    try:
                        row[k] = float(v)
                    except ValueError:
                        row[k] = v
            out.append(row)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--full", action="store_true", help="N up to 8000 and longer runs")
    ap.add_argument("--replot", action="store_true",
                    help="redraw the figure and verdict from the existing CSV, no runs")
    args = ap.parse_args(argv)
    n0 = 1000 if args.full else 500
    strain, avg = (8.0, 6.0) if args.full else (5.0, 4.0)
    t_start = time.perf_counter()
    rows: list[dict] = []

    if args.replot:
        rows = load_rows(DATA)
        meta_old = json.loads(META.read_text())
        strain, avg = meta_old["strain"], meta_old["average_strain"]
        n0 = meta_old["base_scene"]["n_particles"]
        dt_rows = [r for r in rows if r["sweep"] == "dt_fraction"]
        sm_rows = [r for r in rows if r["sweep"] == "s_max"]
        n_rows = [r for r in rows if r["sweep"] == "n_particles"]
        ns = [int(r["setting"]) for r in n_rows]
        wall_runs = meta_old["wall_time_s"]
    else:
        print(f"time step sweep (N = {n0})", flush=True)
        dts = [1 / 200, 1 / 100, 1 / 50, 1 / 20, 1 / 10, 1 / 5, 1 / 3, 1 / 2]
        dt_rows = [one("dt_fraction", f, base_scene(n0).replace(dt_fraction=f), strain, avg)
                   for f in dts]
        add_errors(dt_rows, dt_rows[0])
        rows += dt_rows

        print(f"vdW cutoff sweep (N = {n0}, dt = t_c/50)", flush=True)
        s_min = base_scene(n0).s_min
        smaxes = [0.25, 0.1, 0.03, 0.01, 0.003, 10 * s_min]
        sm_rows = [one("s_max", s, base_scene(n0).replace(s_max=s), strain, avg) for s in smaxes]
        add_errors(sm_rows, sm_rows[0])
        rows += sm_rows

        ns = [250, 500, 1000, 2000] + ([4000, 8000] if args.full else [])
        print(f"system size sweep (N = {ns})", flush=True)
        n_rows = [one("n_particles", n, base_scene(n), strain, avg) for n in ns]
        add_errors(n_rows, n_rows[-1])
        rows += n_rows
        wall_runs = time.perf_counter() - t_start

    DATA.parent.mkdir(parents=True, exist_ok=True)
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    with open(DATA, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)

    verdict = cheapest(dt_rows, sm_rows, n_rows)
    META.write_text(json.dumps({
        "script": "validation/dem_speed_accuracy.py",
        "code_version": code_version(),
        "engine": "builtin",
        "full": args.full,
        "strain": strain,
        "average_strain": avg,
        "base_scene": base_scene(n0).to_dict(),
        "references": {"dt_fraction": 1 / 200, "s_max": 0.25, "n_particles": ns[-1]},
        "cheapest_within_2sigma": verdict,
        "verdict_rule": "cheapest setting that, with every finer one, keeps p and eta within 3 "
                        "sigma of the reference (sigma: combined block-averaging errors of the "
                        "seed-pooled means)",
        "seeds": list(SEEDS),
        "wall_time_s": wall_runs,
        "machine": platform.platform(),
        "python": sys.version.split()[0],
    }, indent=2))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, (name, rr, label) in zip(axes, (
            ("dt_fraction", dt_rows, lambda s: f"t_c/{1 / s:.0f}"),
            ("s_max", sm_rows, lambda s: f"{s:.3g} d"),
            ("n_particles", n_rows, lambda s: f"N={s:g}"))):
        good = [r for r in rr if not r.get("failed")]
        ref = rr[0] if name != "n_particles" else rr[-1]
        for q, c, m in (("pressure", "C0", "o"), ("stress_ratio", "C3", "s")):
            x = [r["wall_time"] for r in good if r is not ref]
            y = [max(r[q + "_dev"], 1e-5) for r in good if r is not ref]
            ax.loglog(x, y, m, color=c, mfc="none", label=f"|error| of {'p' if q == 'pressure' else 'eta'}")
            stat = [NSIGMA * math.hypot(r[q + "_err"], ref[q + "_err"]) / abs(ref[q])
                    for r in good if r is not ref]
            ax.loglog(x, stat, "_", color=c, ms=12, label=f"3 sigma statistical ({'p' if q == 'pressure' else 'eta'})")
        for r in good:
            if r is ref:
                continue
            ax.annotate(label(r["setting"]), (r["wall_time"], max(r["pressure_dev"], 1e-5)),
                        fontsize=7, textcoords="offset points", xytext=(3, 3))
        for r in rr:
            if r.get("failed"):
                ax.text(0.98, 0.96, f"{label(r['setting'])}: blow-up detected (run stopped)",
                        transform=ax.transAxes, fontsize=8, color="k", ha="right", va="top")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("wall time per run (s)")
        ax.set_ylabel("relative deviation from the reference")
        ax.set_title(f"{name} (reference {label(ref['setting'])}); cheapest OK: "
                     f"{label(verdict[name]) if verdict[name] is not None else 'none'}", fontsize=9)
        ax.legend(fontsize=7)
    sc = base_scene(n0)
    fig.suptitle(f"Built-in DEM, Hookean + vdW, Bo*={sc.bond:g}, phi={sc.phi}, "
                 f"gamma_hat={sc.gamma_hat:g}, mu={sc.mu}; strain {strain}, averaged over {avg}",
                 fontsize=10)
    fig.tight_layout()
    FIG.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIG, dpi=120)
    print(f"wrote {DATA}, {META}, {FIG}")
    print("cheapest settings that (with all finer ones) keep p and eta within 3 sigma of the "
          "reference:")
    for k, v in verdict.items():
        print(f"  {k}: {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
