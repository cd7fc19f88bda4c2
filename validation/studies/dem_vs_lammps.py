"""Cross-validation of the built-in DEM engine against LAMMPS (issue 4: the DEM's accuracy anchor).

The same :class:`~cohesive_rheology.dem.Scene` (N = 2000, mu = 0.1, same seed, hence the same
initial packing) runs in both engines at one state point per regime of the paper: quasistatic
above phi_c, inertial, intermediate, cohesive with vdW (Eq. (3)), cohesive with Rognon's model
(Eq. (4)), and Hertzian contact (plain and with vdW).  Each run stops once the relative standard
errors of p and tau are below ``TARGET`` (after a minimum strain, up to a maximum).

For every scene the script prints p, eta and Z of both engines with their standard errors and
the difference in units of the combined error ``sqrt(err_b^2 + err_l^2)``; agreement within
about 2 combined errors is the bar.

Findings (see ``docs/running_at_scale.md``): all regimes agree within about 1.5 combined
errors once the slowly fluctuating states are run long enough (quasistatic above phi_c and Rognon
near banding: 12 strains) or sampled with independent packings (Hertz at phi = 0.60: three
seeds).  Their short runs differ by 3-6 blocking errors: for p that wanders by +-10 % over 1-3
strains, the blocking error of a few-strain run is too small by about 1.5-2x.

Outputs
-------
* ``data/dem_vs_lammps.csv``: one row per (scene, engine) with every field of the ShearResult,
  the scene inputs and provenance (code version, engine, seed, wall time).  Rows are appended as
  each run finishes; a rerun skips the finished (scene, engine) pairs, so the campaign can be
  stopped and resumed.
* ``data/dem_vs_lammps_summary.csv``: the comparison table.
* ``docs/figures/dem_vs_lammps.png``: LAMMPS / built-in ratios of p, eta and Z per scene with
  combined error bars.

Usage::

    nice -n 10 python validation/studies/dem_vs_lammps.py            # the campaign (resumable)
    python validation/studies/dem_vs_lammps.py --report              # table and figure from the CSV
    python validation/studies/dem_vs_lammps.py --quick             # smoke test: N = 500, short runs
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "dem_vs_lammps.csv"
SUMMARY = ROOT / "data" / "dem_vs_lammps_summary.csv"
FIGURE = ROOT / "docs" / "figures" / "dem_vs_lammps.png"
TARGET = 0.02  # relative standard error of p and tau to stop at

#: name -> (Scene keywords, minimum strain, transient strain, maximum strain)
SCENES: dict[str, tuple[dict, float, float, float]] = {
    "quasistatic": (dict(phi=0.63, gamma_hat=5e-4), 3.0, 1.0, 8.0),
    "inertial": (dict(phi=0.55, gamma_hat=1e-2), 6.0, 1.0, 20.0),
    "intermediate": (dict(phi=0.60, gamma_hat=1e-3), 4.0, 1.0, 10.0),
    "cohesive_vdw": (dict(phi=0.58, gamma_hat=1e-3, cohesion="vdw", bond=2e-3), 4.0, 1.5, 10.0),
    "cohesive_rognon": (
        dict(phi=0.58, gamma_hat=1e-3, cohesion="rognon", bond=2e-3),
        4.0,
        1.5,
        10.0,
    ),
    "hertz": (dict(phi=0.60, gamma_hat=1e-3, contact="hertz"), 4.0, 1.0, 10.0),
    "hertz_vdw": (
        dict(phi=0.58, gamma_hat=1e-3, contact="hertz", cohesion="vdw", bond=1e-3),
        4.0,
        1.5,
        10.0,
    ),
    # the quasistatic state above phi_c fluctuates over strains of order 1 (p wanders by 10 %
    # between windows of 0.25 strain), so the 3-strain run above under-resolves it: a long one
    "quasistatic_long": (dict(phi=0.63, gamma_hat=5e-4), 12.0, 2.0, 12.0),
    # likewise near banding (Rognon: velocity-profile measure 0.06 against the 0.08 bound)
    # and for Hertz, where the 4-strain runs differ by 2.5-4.5 of the blocking errors
    "cohesive_rognon_long": (
        dict(phi=0.58, gamma_hat=1e-3, cohesion="rognon", bond=2e-3),
        12.0,
        2.0,
        12.0,
    ),
    "hertz_long": (dict(phi=0.60, gamma_hat=1e-3, contact="hertz"), 16.0, 2.0, 16.0),
    # Hertz at phi = 0.60 wanders by +-10 % in p (with Z) over several strains: independent
    # packings give an honest error from their scatter (pooled in the report)
    "hertz_long_s12": (dict(phi=0.60, gamma_hat=1e-3, contact="hertz", seed=12), 16.0, 2.0, 16.0),
    "hertz_long_s13": (dict(phi=0.60, gamma_hat=1e-3, contact="hertz", seed=13), 16.0, 2.0, 16.0),
}
#: pooled comparisons: name -> scenes whose runs are independent samples of the same state
POOLS = {"hertz_pooled": ("hertz_long", "hertz_long_s12", "hertz_long_s13")}
ENGINES = ("builtin", "lammps")
COMMON = dict(mu=0.1, n_particles=2000, seed=11)


def _scene(name: str, quick: bool):
    from cohesive_rheology.dem import Scene

    kw, s_min, transient, s_max = SCENES[name]
    args = dict(COMMON, **kw)
    if quick:
        args["n_particles"] = 500
        s_min, transient, s_max = 0.6, 0.3, 0.6
    return Scene(**args), s_min, transient, s_max


def _done(path: Path) -> set[tuple[str, str]]:
    if not path.exists():
        return set()
    with open(path, newline="") as fh:
        return {(r["scene_name"], r["engine"]) for r in csv.DictReader(fh)}


def _append(path: Path, row: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    new = not path.exists()
    if not new:
        with open(path, newline="") as fh:
            header = next(csv.reader(fh))
        missing = [k for k in row if k not in header]
        if missing:  # a new column: rewrite the file with the union of columns
            with open(path, newline="") as fh:
                rows = list(csv.DictReader(fh))
            header = header + missing
            with open(path, "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=header)
                w.writeheader()
                w.writerows(rows)
    else:
        header = list(row)
    with open(path, "a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=header, extrasaction="ignore")
        if new:
            w.writeheader()
        w.writerow(row)


def run_campaign(names: list[str], engines: list[str], data: Path, quick: bool) -> None:
    from cohesive_rheology.dem import run

    done = _done(data)
    for name in names:
        for engine in engines:
            if (name, engine) in done:
                print(f"[skip] {name} / {engine}: already in {data.name}")
                continue
            scene, s_min, transient, s_max = _scene(name, quick)
            t0 = time.perf_counter()
            print(f"[run ] {name} / {engine}: {scene}", flush=True)
            res = run(
                scene,
                strain=s_min,
                average_strain=s_min - transient,
                engine=engine,
                target_rel_err=None if quick else TARGET,
                max_strain=None if quick else s_max,
                progress=False,
            )
            row = {"scene_name": name}
            row.update(res.to_row())
            row.update(
                {
                    "target_rel_err": TARGET,
                    "min_strain": s_min,
                    "transient_strain": transient,
                    "max_strain": s_max,
                    "finished_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(),
                    "campaign_wall_s": time.perf_counter() - t0,
                }
            )
            _append(data, row)
            print(f"[done] {name} / {engine}: {res.summary()}", flush=True)


def _f(row: dict, key: str) -> float:
    v = row.get(key, "")
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def report(data: Path, summary: Path, figure: Path) -> list[dict]:
    """Comparison table (printed and written) and the figure, from the campaign CSV."""
    if not data.exists():
        print(f"no data yet in {data}")
        return []
    with open(data, newline="") as fh:
        rows = list(csv.DictReader(fh))
    by = {(r["scene_name"], r["engine"]): r for r in rows}
    out = []
    names = [n for n in SCENES if (n, "builtin") in by and (n, "lammps") in by]
    quantities = (
        ("p", "pressure", "pressure_err"),
        ("eta", "stress_ratio", "stress_ratio_err"),
        ("Z", "coordination", "coordination_err"),
    )
    print(
        f"{'scene':16s} {'qty':4s} {'builtin':>22s} {'LAMMPS':>22s} "
        f"{'diff/err':>9s} {'ratio L/b':>10s}"
    )
    for n in names:
        b, lm = by[(n, "builtin")], by[(n, "lammps")]
        rec = {
            "scene_name": n,
            "phi": b["phi"],
            "gamma_hat": b["gamma_hat"],
            "contact": b["contact"],
            "cohesion": b["cohesion"],
            "bond": b["bond"],
            "n_particles": b["n_particles"],
            "strain_builtin": b["strain"],
            "strain_lammps": lm["strain"],
            "homogeneous_builtin": b["homogeneous"],
            "homogeneous_lammps": lm["homogeneous"],
            "code_version": lm["code_version"],
        }
        for q, k, ke in quantities:
            vb, eb, vl, el = _f(b, k), _f(b, ke), _f(lm, k), _f(lm, ke)
            comb = math.hypot(eb, el)
            z = (vl - vb) / comb if comb > 0 else math.nan
            rec.update(
                {
                    f"{q}_builtin": vb,
                    f"{q}_builtin_err": eb,
                    f"{q}_lammps": vl,
                    f"{q}_lammps_err": el,
                    f"{q}_diff_in_err": z,
                    f"{q}_ratio": vl / vb,
                }
            )
            print(
                f"{n:16s} {q:4s} {vb:11.5g} ± {eb:8.2g} {vl:11.5g} ± {el:8.2g} "
                f"{z:9.2f} {vl / vb:10.4f}"
            )
        out.append(rec)
    for pool, members in POOLS.items():
        have = [m for m in members if (m, "builtin") in by and (m, "lammps") in by]
        if len(have) < 2:
            continue
        rec = {
            "scene_name": pool,
            "phi": by[(have[0], "lammps")]["phi"],
            "gamma_hat": by[(have[0], "lammps")]["gamma_hat"],
            "contact": by[(have[0], "lammps")]["contact"],
            "cohesion": by[(have[0], "lammps")]["cohesion"],
            "bond": by[(have[0], "lammps")]["bond"],
            "n_particles": by[(have[0], "lammps")]["n_particles"],
            "strain_builtin": f"{len(have)} runs",
            "strain_lammps": f"{len(have)} runs",
            "homogeneous_builtin": "",
            "homogeneous_lammps": "",
            "code_version": by[(have[0], "lammps")]["code_version"],
        }
        for q, k, _ke in quantities:
            vals = {e: np.array([_f(by[(m, e)], k) for m in have]) for e in ENGINES}
            # error of the mean from the scatter of independent runs (not from blocking)
            mb, ml = vals["builtin"].mean(), vals["lammps"].mean()
            eb = vals["builtin"].std(ddof=1) / math.sqrt(len(have))
            el = vals["lammps"].std(ddof=1) / math.sqrt(len(have))
            comb = math.hypot(eb, el)
            z = (ml - mb) / comb if comb > 0 else math.nan
            rec.update(
                {
                    f"{q}_builtin": mb,
                    f"{q}_builtin_err": eb,
                    f"{q}_lammps": ml,
                    f"{q}_lammps_err": el,
                    f"{q}_diff_in_err": z,
                    f"{q}_ratio": ml / mb,
                }
            )
            print(
                f"{pool:16s} {q:4s} {mb:11.5g} ± {eb:8.2g} {ml:11.5g} ± {el:8.2g} "
                f"{z:9.2f} {ml / mb:10.4f}   (scatter of {len(have)} independent runs)"
            )
        out.append(rec)
    if out:
        summary.parent.mkdir(parents=True, exist_ok=True)
        with open(summary, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(out[0]))
            w.writeheader()
            w.writerows(out)
        print(f"wrote {summary}")
        _figure(out, figure)
    missing = [(n, e) for n in SCENES for e in ENGINES if (n, e) not in by]
    if missing:
        print("not yet run:", ", ".join(f"{n}/{e}" for n, e in missing))
    return out


def _figure(out: list[dict], figure: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharey=False)
    x = np.arange(len(out))
    for ax, (q, label) in zip(
        axes, (("p", "pressure p"), ("eta", "stress ratio eta"), ("Z", "coordination Z"))
    ):
        r = np.array([o[f"{q}_ratio"] for o in out])
        vb = np.array([o[f"{q}_builtin"] for o in out])
        eb = np.array([o[f"{q}_builtin_err"] for o in out])
        vl = np.array([o[f"{q}_lammps"] for o in out])
        el = np.array([o[f"{q}_lammps_err"] for o in out])
        err = r * np.hypot(eb / vb, el / vl)
        ax.axhline(1.0, color="0.5", lw=1)
        ax.errorbar(x, r, yerr=err, fmt="o", capsize=3)
        ax.set_xticks(x)
        ax.set_xticklabels([o["scene_name"] for o in out], rotation=45, ha="right", fontsize=8)
        ax.set_title(f"{label}: LAMMPS / built-in")
    axes[0].set_ylabel("ratio (error bar: combined standard error)")
    fig.suptitle(
        f"Same scenes in both engines (N = {out[0]['n_particles']}, mu = 0.1)", fontsize=10
    )
    fig.tight_layout()
    figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(figure, dpi=120)
    print(f"wrote {figure}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--scenes", default=",".join(SCENES), help="comma-separated subset of " + ",".join(SCENES)
    )
    ap.add_argument("--engines", default=",".join(ENGINES))
    ap.add_argument(
        "--report", action="store_true", help="only print the table and draw the figure"
    )
    ap.add_argument("--quick", action="store_true", help="smoke test: N = 500, strain 0.6, to /tmp")
    args = ap.parse_args(argv)
    names = [s for s in args.scenes.split(",") if s]
    unknown = [s for s in names if s not in SCENES]
    if unknown:
        ap.error(f"unknown scenes {unknown}; valid: {list(SCENES)}")
    data, summary, figure = DATA, SUMMARY, FIGURE
    if args.quick:
        tmp = Path("/tmp/dem_vs_lammps_quick")
        data, summary, figure = tmp / "runs.csv", tmp / "summary.csv", tmp / "fig.png"
    if not args.report:
        run_campaign(names, args.engines.split(","), data, args.quick)
    report(data, summary, figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
