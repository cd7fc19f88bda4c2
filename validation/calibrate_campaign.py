"""Calibrate the Hookean + vdW, mu = 0.1 constants on the project's DEM campaign and write the docs.

    python validation/calibrate_campaign.py            # fit, save, write docs/calibration.md
    python validation/calibrate_campaign.py --figures  # ... and redraw docs/figures/fig*.png

Inputs: every ``data/dem/*.csv`` (sweep output, good rows only).
Outputs:
* ``data/fits/hookean-vdw-mu0.1-N<N>.json`` -- the free fit of each system size N (values,
  errors, correlations, selections), with the honest errors (seed replicas pooled, the
  measured seed-to-seed error added to single runs);
* ``data/fits/hookean-vdw-mu0.1-N<N>-own-errors.json`` -- the fit on the runs'
  own errors (``pool_seeds=False, seed_error=None``), without the replica sweep, for the
  comparison in the docs;
* ``data/fits/hookean-vdw-mu<mu>-tableI-completion.json`` (mu = 0.1, 0.3, 0.5) -- alpha_inert
  and alpha_coh2 fitted with the other Table I constants held;
* ``data/fits/hookean-vdw-mu<mu>-rows.csv`` -- rows for cohesive_rheology/data/parameter_sets.csv
  (``--update-parameter-sets`` writes them into that file);
* ``data/fits/hookean-vdw-mu<mu>-N500.json`` (mu = 0.3, 0.5) -- free fits of the inertial step
  (N = 500) and of the critical step (N = 2000 runs at phi_c);
* ``docs/calibration.md`` -- the workflow, the dataset and its CPU cost, ours vs Table I.
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cohesive_rheology as cr  # noqa: E402
from cohesive_rheology import calibration as cal  # noqa: E402
from cohesive_rheology import sweep as sw  # noqa: E402
from cohesive_rheology.provenance import ESTIMATOR_COMMIT  # noqa: E402

FITS = ROOT / "data" / "fits"
#: free fit of each system size: data/fits/hookean-vdw-mu0.1-N<N>.json
def fit_path(n: int) -> Path:
    return FITS / f"hookean-vdw-mu0.1-N{n}.json"
#: Table I completed: alpha_inert and alpha_coh2 fitted with every other Table I constant held
def completion_path(mu: float) -> Path:
    return FITS / f"hookean-vdw-mu{mu:g}-tableI-completion.json"


def rows_path(mu: float) -> Path:
    return FITS / f"hookean-vdw-mu{mu:g}-rows.csv"


COMPLETION = completion_path(0.1)
ROWS = rows_path(0.1)
PARAMETER_FILE = cal.PARAMETER_FILE
#: friction coefficients of Table I
MUS = (0.1, 0.3, 0.5)
#: the constants Table I prints (held in the completion fit)
TABLE_I_HELD = ("phi_c", "chi", "eps", "alpha_qs", "alpha_int", "phi_a", "alpha_coh1")
DOC = ROOT / "docs" / "calibration.md"

#: Steps (dt = t_c / 50) per unit strain at gamma_hat, Hookean, e = 0.7: 1 / (gamma_hat dt).
def steps_per_strain(gamma_hat: float) -> float:
    return cr.dem.Scene(phi=0.6, gamma_hat=gamma_hat).steps_per_strain


def paper_campaign_particle_steps(strain: float = 10.0, n: int = 2000) -> tuple[float, str]:
    """A notional version of the paper's campaign, in particle-steps.

    3 friction coefficients x 3 Bo* (0, 5e-6, 5e-5) x 12 phi (0.50-0.64) x gamma_hat at half
    decades from 3.2e-6 to 0.32 (11 rates), N = 2000, ``strain`` units of strain per run.
    """
    rates = 3.2e-6 * np.sqrt(10.0) ** np.arange(11)
    per_point = sum(n * strain * steps_per_strain(g) for g in rates)
    runs = 3 * 3 * 12
    desc = (f"3 mu x 3 Bo* x 12 phi x 11 rates (3.2e-6..0.32, half decades) = {runs * 11} runs, "
            f"N = {n}, {strain:g} strain each")
    return runs * per_point, desc


def dataset():
    files = sorted(f for f in glob.glob(str(ROOT / "data" / "dem" / "*.csv")) if "dryrun" not in f)
    if not files:
        raise SystemExit("no data/dem/*.csv yet: run the sweeps first (cohesive-rheology sweep "
                         "data/dem/<name>.toml)")
    df = cal.with_error_estimators(cal.load_dataset(files), on_unknown="raise")
    return files, df


def cost_table(df: pd.DataFrame) -> tuple[str, dict]:
    lines = ["| sweep | rows | ok | not ok (failed, nonstationary) | CPU s | particle-steps | "
             "particle-steps / CPU s |",
             "|---|---|---|---|---|---|---|"]
    tot = {"rows": 0, "ok": 0, "failed": 0, "cpu": 0.0, "ps": 0.0}
    for name, g in df.groupby("sweep"):
        c = sw.campaign_cost(g)
        ok = int((g["status"] == "ok").sum())
        lines.append(f"| {name} | {len(g)} | {ok} | {len(g) - ok} | {c['cpu_time']:.0f} | "
                     f"{c['particle_steps']:.3g} | {c['particle_steps_per_cpu_s']:.3g} |")
        tot["rows"] += len(g); tot["ok"] += ok; tot["failed"] += len(g) - ok
        tot["cpu"] += c["cpu_time"]; tot["ps"] += c["particle_steps"]
    lines.append(f"| **total** | {tot['rows']} | {tot['ok']} | {tot['failed']} | "
                 f"{tot['cpu']:.0f} | {tot['ps']:.3g} | {tot['ps'] / tot['cpu']:.3g} |")
    return "\n".join(lines), tot


def failures_table(df: pd.DataFrame) -> str:
    bad = df[df["status"] != "ok"]
    if not len(bad):
        return "No run failed."
    lines = ["| sweep | mu | phi | gamma_hat | Bo* | N | seed | strain | reason |",
             "|---|---|---|---|---|---|---|---|---|"]
    for _, r in bad.iterrows():
        lines.append(f"| {r['sweep']} | {r['mu']:g} | {r['phi']:g} | {r['gamma_hat']:g} | "
                     f"{r['bond']:g} | {int(r['n_particles'])} | {int(r['seed'])} | "
                     f"{r['strain']:.3g} | {r['failure']} |")
    return "\n".join(lines)


def banding_note(df: pd.DataFrame) -> str:
    """The campaign's failures, as sentences: the banded runs (beside ``banded-mu0.1``, the
    failure-path check, and the replicas) and the nonstationary ones."""
    camp = df[~df["sweep"].isin(REPLICA_SWEEPS)]
    band = camp[camp["failure"].astype(str).str.startswith("inhomogeneous")]
    chk, oth = band[band["sweep"] == "banded-mu0.1"], band[band["sweep"] != "banded-mu0.1"]
    out = []
    if len(chk):
        out.append(f"`banded-mu0.1` holds the banded state of `validation/dem_homogeneity.py` as "
                   f"the real-run test of the failure path ({len(chk)} of "
                   f"{int((camp['sweep'] == 'banded-mu0.1').sum())} seeds band).")
    if len(oth):
        hv = oth["homogeneity_velocity"].astype(float)
        ok = camp[(camp["sweep"].isin(set(oth["sweep"]))) & (camp["status"] == "ok")]
        hok = ok["homogeneity_velocity"].astype(float)
        where = "; ".join(f"mu {r['mu']:g}, phi {r['phi']:g}, gamma_hat {r['gamma_hat']:g}, "
                          f"Bo* {r['bond']:g}" for _, r in oth.iterrows())
        out.append(f"Besides it, {len(oth)} run(s) sheared in a band ({where}; velocity-profile "
                   f"rms {hv.min():.3f}-{hv.max():.3f}, while the homogeneous runs of the same "
                   f"sweeps reach {hok.min():.3f}-{hok.max():.3f}): strongly cohesive states at "
                   "phi_c are close to the shear-banding instability.")
    ns = camp[camp["status"] == "nonstationary"]
    if len(ns):
        redo = camp[(camp.get("transient", pd.Series("fixed", index=camp.index)).astype(str)
                     == "auto") & (camp["status"] == "ok")]
        out.append(f"{len(ns)} fixed-transient run(s) drifted (status `nonstationary`); each "
                   "point was run again with `transient = \"auto\"` (a grid entry of its TOML, "
                   f"a new key), of which {len(redo)} ended stationary and are good points.")
    return " ".join(out)


def replica_failure_note(df: pd.DataFrame) -> str:
    """How many Rognon Bo* = 1e-2 replicas (replicas-mu0.1) sheared in a band, as a sentence
    to append (with its leading spaces), or "" when none did."""
    r = df[(df["sweep"].isin(REPLICA_SWEEPS)) & (df["cohesion"] == "rognon")
           & np.isclose(df["bond"].astype(float), 1e-2)]
    bad = r[r["status"] != "ok"]
    if not len(bad):
        return ""
    hv = bad["homogeneity_velocity"].astype(float)
    return (f"  The Rognon Bo* = 1e-2 replicas of `replicas-mu0.1` (phi = 0.59, gamma_hat = "
            f"1e-3, deep in the cohesive regime, eta ~ 1.1) band in {len(bad)} of {len(r)} "
            f"seeds, with velocity-profile rms {hv.min():.2f}-{hv.max():.2f}: that state too "
            "is close to the instability; the seed statistics keep them out")


def _ve(fit: cal.CalibrationResult, step: str, name: str) -> str:
    st = fit.steps.get(step)
    if st is None or name not in st.values:
        return "not fitted"
    v, e = cal.format_value_error(st.values[name], st.stderr.get(name))
    return f"{v} ± {e}" if e else v


def summary_lines(free, sizes, comp, n_c) -> list[str]:
    out = []
    for n in sizes:
        f = free[n]
        qs = f.steps.get("quasistatic")
        chk = ""
        if qs is not None and "phi_c_free" in qs.checks and "phi_c" in qs.checks["phi_c_free"]:
            c = qs.checks["phi_c_free"]
            if c.get("stderr") is not None and c["stderr"] < 0.01:
                chk = (f"; the quasistatic data alone give phi_c = {c['phi_c']:.4f} ± "
                       f"{c['stderr']:.4f}")
            else:
                chk = "; the quasistatic data alone do not constrain phi_c"
        out.append(f"- N = {n}: phi_c = {_ve(f, 'inertial', 'phi_c')}, chi = "
                   f"{_ve(f, 'inertial', 'chi')}, alpha_inert = "
                   f"{_ve(f, 'inertial', 'alpha_inert')} (Eq. 9){chk}; eps = "
                   f"{_ve(f, 'quasistatic', 'eps')}; alpha_int = {_ve(f, 'critical', 'alpha_int')},"
                   f" alpha_coh2 = {_ve(f, 'critical', 'alpha_coh2')}; phi_a = "
                   f"{_ve(f, 'cohesive', 'phi_a')}, alpha_coh1 = {_ve(f, 'cohesive', 'alpha_coh1')}"
                   f"; eta_s = {_ve(f, 'stress', 'eta_s')}; alpha_3 = "
                   f"{_ve(f, 'stress_cohesive', 'alpha_3')}, alpha_4 = "
                   f"{_ve(f, 'stress_cohesive', 'alpha_4')}.")
    out.append("- Table I: phi_c = 0.614 ± 0.001, chi = 2.08 ± 0.02, eps = 1.00 ± 0.01, "
               "alpha_int = 0.15, phi_a = 0.45 ± 0.01, alpha_coh1 = 0.15, eta_s = 0.268, "
               "alpha_3 = 0.23, alpha_4 = 0.1.")
    out.append(f"- Table I completed (mu = 0.1, N = {n_c}, other constants held): alpha_inert = "
               f"{_ve(comp, 'inertial', 'alpha_inert')}, alpha_coh2 = "
               f"{_ve(comp, 'critical', 'alpha_coh2')}.")
    return out


def _members(fit: cal.CalibrationResult) -> dict:
    """index label of a pooled point -> the labels of the rows it pools."""
    out = {}
    for g in fit.options.get("pooled", []):
        labs = [int(x) for x in str(g["index"]).split(";")]
        out[labs[0]] = labs
    return out


def contributing_files(fit: cal.CalibrationResult, df: pd.DataFrame) -> str:
    """The data files whose rows entered the steps of ``fit`` (its provenance string); a
    pooled point contributes the files of all its replicas."""
    mem = _members(fit)
    idx = sorted({j for st in fit.steps.values() for i in st.points for j in mem.get(i, [i])})
    files = sorted(set(df.loc[idx, "source_file"])) if idx else []
    return " + ".join(str(Path(f).relative_to(ROOT)) for f in files) or "<no rows>"


def completion(df: pd.DataFrame, base: cr.ParameterSet, n_particles: int | None,
               steps=("inertial", "critical")) -> cal.CalibrationResult:
    """alpha_inert (Eq. 9) and alpha_coh2 (Eq. 12) with every other Table I constant held."""
    comp = cal.calibrate(df, base, dataset="?", on_missing="skip", n_particles=n_particles,
                         steps=steps, fixed=TABLE_I_HELD)
    comp.dataset = contributing_files(comp, df)
    return comp


def completion_rows(comp: cal.CalibrationResult, base: cr.ParameterSet,
                    df: pd.DataFrame) -> list[dict[str, str]]:
    """Rows for parameter_sets.csv: the fitted constants with the notes of the data file."""
    rows = cal.parameter_rows(comp, base)
    st_in = comp.steps.get("inertial")
    n_in = (sorted(set(df.loc[list(st_in.points), "n_particles"].astype(int)))
            if st_in is not None and st_in.points else [])
    for r in rows:
        r["note"] += "; Table I value illegible"
        st = comp.steps[comp.fitted[r["name"]][2]]
        if st.redchi > 20:
            r["note"] += ("; the large chi^2 says Table I's alpha_int and exponent do not "
                          "describe our phi_c data: a rough value")
        if r["name"] == "alpha_inert" and base.mu != 0.1 and n_in == [500]:
            r["note"] += ("; N = 500 runs (at mu = 0.1 the N = 500 and N = 2000 completions "
                          "agree; a size bias through Table I's phi_c is not tested at this mu, "
                          "docs/calibration.md)")
    return rows


def completion_table(comps: dict) -> str:
    lines = ["| mu | constant | ours | Table I | step (points) | reduced chi-square | data |",
             "|---|---|---|---|---|---|---|"]
    for mu, comp in comps.items():
        for n, (v, e, s) in comp.fitted.items():
            val, unc = cal.format_value_error(v, e)
            st = comp.steps[s]
            lines.append(f"| {mu:g} | `{n}` | {val} ± {unc} | missing (illegible) | {s} "
                         f"({st.n_points}) | {st.redchi:.3g} | {comp.dataset} |")
        for s, why in comp.skipped.items():
            lines.append(f"| {mu:g} | ({s} step) | not fitted | | | | {why[:120]} |")
    return "\n".join(lines)


def _phi_c_offsets(fits: dict[float, cal.CalibrationResult]) -> dict[float, tuple[float, float]]:
    """phi_c of each free inertial fit minus Table I's, with the combined error, per mu."""
    offs: dict[float, tuple[float, float]] = {}
    for mu, f in sorted(fits.items()):
        if "inertial" not in f.steps or "phi_c" not in f.steps["inertial"].varied:
            continue
        st, t = f.steps["inertial"], cr.parameter_set("hookean-vdw", mu)
        offs[mu] = (st.values["phi_c"] - t.phi_c,
                    math.hypot(st.stderr["phi_c"], t.uncertainties.get("phi_c", 0.0)))
    return offs


def completion_n_check(comp: cal.CalibrationResult, check: cal.CalibrationResult,
                       n_c: int, free_small: dict[float, cal.CalibrationResult],
                       comps: dict[float, cal.CalibrationResult], df: pd.DataFrame,
                       free_large: dict[float, cal.CalibrationResult] | None = None) -> str:
    """Does holding Table I's phi_c bias the alpha_inert completions?  Written from the data:
    the offsets phi_c(free N = 500 inertial fit) - phi_c(Table I) per mu, the mu = 0.1
    completion repeated on the N = 500 runs, and what such an offset would do to
    (phi_c - phi)^chi at the points the mu = 0.3, 0.5 completions select."""
    if "inertial" not in comp.steps or "inertial" not in check.steps:
        return ""
    v1, e1 = comp.steps["inertial"].values["alpha_inert"], comp.steps["inertial"].stderr[
        "alpha_inert"]
    v0, e0 = check.steps["inertial"].values["alpha_inert"], check.steps["inertial"].stderr[
        "alpha_inert"]
    d = (v0 - v1) / math.hypot(e0, e1)
    offs = _phi_c_offsets(free_small)
    offs_large = _phi_c_offsets(free_large or {})

    def z0(x: float, nd: int) -> float:  # no "-0.0000"
        return 0.0 if round(x, nd) == 0 else x

    txt = ("System size of the alpha_inert completions: they hold Table I's phi_c, while the free "
           "fits of our N = 500 inertial runs put phi_c at "
           + ", ".join(f"{z0(o, 4):+.4f} ± {e:.4f} (mu = {mu:g}, {z0(o / e, 1):+.1f} combined "
                       "errors)" for mu, (o, e) in offs.items())
           + " from it.  The mu = 0.1 completion repeated on the N = 500 runs alone gives "
           f"alpha_inert = {cal.format_value_error(v0, e0)[0]} ± {cal.format_value_error(v0, e0)[1]} "
           f"({check.steps['inertial'].n_points} points) against {cal.format_value_error(v1, e1)[0]} ± "
           f"{cal.format_value_error(v1, e1)[1]} at N = {n_c} ({z0(d, 1):+.1f} combined errors)")
    if 0.1 in offs and abs(offs[0.1][0]) < offs[0.1][1]:
        txt += (": no size effect at mu = 0.1, where the N = 500 runs show no offset of phi_c "
                "either")
    min_r = min((abs(free_small[mu].steps["inertial"].correl.get("phi_c", {}).get(k, 0.0))
                 for mu in offs for k in ("chi", "alpha_inert")), default=math.nan)
    parts = []
    sizes: set[int] = set()
    for mu in sorted(m for m in comps if m != 0.1 and m in offs):
        st = comps[mu].steps.get("inertial")
        if st is None or not st.points:
            continue
        t = cr.parameter_set("hookean-vdw", mu)
        pts = df.loc[list(st.points)]
        sizes |= set(pts["n_particles"].astype(int))
        gap = t.phi_c - pts["phi"].astype(float).to_numpy()
        # the model's (phi_c - phi)^chi with phi_c moved by the free fit's offset, over Table I's
        rel = np.abs(((gap + offs[mu][0]) / gap) ** t.chi - 1.0)
        perr = np.median(pts["pressure_err"].astype(float) / pts["pressure"].astype(float))
        parts.append(f"mu = {mu:g}: {len(gap)} points {gap.min():.3f}-{gap.max():.3f} below "
                     f"phi_c, changed by {100 * rel.min():.0f}-{100 * rel.max():.0f} % against "
                     f"errors of {100 * perr:.1f} % (median), reduced chi-square of the "
                     f"completion {st.redchi:.2g}")
    if parts and sizes == {500}:
        txt += (".  The mu = 0.3 and 0.5 completions use N = 500 inertial runs (the CPU went to "
                "the N = 2000 runs at phi_c); a phi_c moved by the free fit's offset would change "
                "(phi_c - phi)^chi at their points as follows ("
                + "; ".join(parts) + ").  The free fits' phi_c correlates with chi and "
                f"alpha_inert (|r| >= {min_r:.2f}), so the offsets may be noise rather than a "
                "finite-size shift; until N = 2000 inertial runs at mu = 0.3 and 0.5 test them, "
                "these two alpha_inert values may carry a size bias that their errors do not "
                "include")
    elif parts:
        txt += (".  The mu = 0.3 and 0.5 completions use inertial runs of N = "
                + ", ".join(str(n) for n in sorted(sizes)) + "; had the N = 500 free fits' "
                "offsets been real, (phi_c - phi)^chi at their points would change as follows ("
                + "; ".join(parts) + ")")
        if offs_large:
            txt += (".  The free fits of the N = 2000 inertial runs (`inertial-mu0.1-N2000`, "
                    "`inertial-mu0.3-0.5-N2000`) put phi_c at "
                    + ", ".join(f"{z0(o, 4):+.4f} ± {e:.4f} (mu = {mu:g}, {z0(o / e, 1):+.1f} "
                                "combined errors)" for mu, (o, e) in offs_large.items())
                    + " from Table I's: at the paper's size the phi_c the completions hold "
                    + ("agrees with our runs within 2 combined errors at every mu"
                       if all(abs(o) <= 2 * e for o, e in offs_large.values())
                       else "differs from our runs by more than 2 combined errors at mu = "
                       + ", ".join(f"{mu:g}" for mu, (o, e) in offs_large.items()
                                   if abs(o) > 2 * e)))
    return txt + "."


def plateau_check(df: pd.DataFrame) -> str:
    """Rate independence on the cohesive plateau: p at two rates below alpha_4 sqrt(Bo*)."""
    good = cal.good_points(df)
    good = good[good["contact"] == "hookean"]
    good = cal.replica_errors(good, cr.parameter_set("hookean-vdw", 0.1), seed_error=None)
    co = good[(good["bond"].astype(float) > 0)
              & (good["gamma_hat"].astype(float) <= 0.1 * np.sqrt(good["bond"].astype(float)))]
    out = []
    near: dict[int, list[float]] = {}
    far: list[float] = []
    for (coh, mu, phi, bo, n), g in co.groupby(["cohesion", "mu", "phi", "bond", "n_particles"]):
        if g["gamma_hat"].nunique() < 2:
            continue
        g = g.sort_values("gamma_hat")
        lo = g.iloc[0]
        cells = []
        for _, hi in g.iloc[1:].iterrows():
            r = hi["pressure"] / lo["pressure"]
            e = r * math.hypot(hi["pressure_err"] / hi["pressure"],
                               lo["pressure_err"] / lo["pressure"])
            if hi["gamma_hat"] <= 0.35 * 0.1 * math.sqrt(bo):
                near.setdefault(int(n), []).append(r)
            else:
                far.append(r)
            cells.append(f"{hi['gamma_hat']:g} ({hi['gamma_hat'] / (0.1 * math.sqrt(bo)):.2g}): "
                         f"{r:.3f} ± {e:.3f}")
        out.append(f"| {coh} | {mu:g} | {phi:g} | {bo:g} | {int(n)} | {lo['gamma_hat']:g} | "
                   f"{'; '.join(cells)} |")
    if not out:
        return ""
    return "\n".join(["Rate independence of the cohesive points: p at each higher rate over p at "
                      "the lowest, all below alpha_4 sqrt(Bo*) (Table I's alpha_4 = 0.1; in "
                      "brackets the rate in units of it).  Up to 0.35 alpha_4 sqrt(Bo*) the "
                      "ratios range over "
                      + ", ".join(f"{min(v):.2f}-{max(v):.2f} at N = {k}" for k, v in
                                  sorted(near.items()))
                      + (f"; closer to the transition p rises by {100 * (min(far) - 1):.0f}-"
                         f"{100 * (max(far) - 1):.0f} %" if far else "")
                      + ".  The fits go through the "
                      "blend of Eq. (10), so this intermediate share is modelled, not ignored:",
                      "",
                      "| cohesion | mu | phi | Bo* | N | lowest gamma_hat | gamma_hat (/ alpha_4 "
                      "sqrt(Bo*)): p / p(lowest) |", "|---|---|---|---|---|---|---|",
                      *out])


#: the fits of the honest-error comparison.  "before": the fit on the runs'
#: own errors and no replica sweep; "seed": the seed-to-seed error added, still without the
#: replica sweep; the saved fits add the replicas pooled.
REPLICA_SWEEPS = ("replicas-mu0.1",)
BEFORE = {"pool_seeds": False, "seed_error": None}


def before_path(n: int) -> Path:
    return FITS / f"hookean-vdw-mu0.1-N{n}-own-errors.json"


def seed_table_md() -> str:
    t = cal.load_seed_scatter()
    lines = ["| errors | contact | cohesion | regime | quantity | state (phi, gamma_hat, Bo*) | "
             "replicas | scatter / own error | missing sd (%) | status |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in t.iterrows():
        if r["quantity"] == "shear_stress":
            continue
        lines.append(f"| {r['errors']} | {r['contact']} | {r['cohesion']} | {r['regime']} | "
                     f"{r['quantity']} | "
                     f"{r['state']} ({r['phi']:g}, {r['gamma_hat']:g}, {r['bond']:g}) | "
                     f"{int(r['n_replicas'])} | {r['ratio']:.2f} ± {r['ratio_err']:.2f} | "
                     f"{100 * r['rel_sd']:.2f} ± {100 * r['rel_sd_err']:.2f} | {r['status']} |")
    return "\n".join(lines)


def estimator_note(df: pd.DataFrame) -> str:
    """Which error estimator made the dataset's rows (column ``error_estimator``)."""
    c = df["error_estimator"].value_counts()
    n_v0, n = int(c.get("v0", 0)), len(df)
    if n_v0 == 0:
        return (f"all {n} rows ran with the current estimator, so only the `current` entries "
                "apply here; the `v0` ones serve datasets run before it (such as the campaign's "
                "first run, `data/dem_v0`).")
    v0_sweeps = sorted(set(df.loc[df["error_estimator"] == "v0", "sweep"]))
    return (f"{n_v0} of {n} rows ran before that commit (sweeps "
            + ", ".join(f"`{x}`" for x in v0_sweeps) + ") and take the `v0` values.")


COVERAGE = ROOT / "data" / "calibration_replica_coverage.json"


def coverage_note() -> str:
    """How often the pooled errors cover the true constant on synthetic data (the file of
    ``validation/calibration_replica_coverage.py``), as a clause; "" without the file."""
    if not COVERAGE.exists():
        return ""
    c = json.loads(COVERAGE.read_text())
    su = c["setup"]

    def rates(mode: str) -> str:
        return ", ".join(f"{100 * r['covered']:.0f} ± {100 * r['covered_err']:.0f} % at M = "
                         f"{r['replicas']}" for r in c["results"] if r["mode"] == mode)

    n = c["results"][0]["trials"]
    return (f"; on synthetic data, `validation/calibration_replica_coverage.py`: a seed part of "
            f"{100 * su['seed_part']:g} % that the runs' errors miss, {len(su['phis'])} phi of "
            f"the quasistatic step, {n} fits each, the scatter error alone puts the true eps "
            f"within one standard error in {rates('scatter')}, against the nominal "
            f"{100 * c['nominal']:.0f} % of Student-t with {len(su['phis']) - 2} degrees of "
            f"freedom; the larger of it and the model error in {rates('model')}")


SEED_N_SUMMARY = ROOT / "data" / "replicas_n2000" / "summary.json"


def n_scaling_note() -> str:
    """The 1/N scaling of the seed part (``seed_scale_with_n``), with its measurement."""
    txt = ("The table was measured at N = 500; for a run of N particles the `current` "
           "variances are scaled by 500/N (`seed_scale_with_n=True`, the default; the `v0` "
           "entries, whose estimator deficit was not measured at other N, are not scaled)")
    if not SEED_N_SUMMARY.exists():
        return txt
    s = json.loads(SEED_N_SUMMARY.read_text())["pressure"]
    return (txt + ": 24 replicas of the vdW state (0.59, 1e-3, 1e-3) at N = 2000 "
            f"(`validation/dem_seed_scatter_n.py`) gave a seed part of p of "
            f"{100 * s['2000']['seed_rel']:.2f} ± {100 * s['2000']['seed_rel_err']:.2f} % against "
            f"{100 * s['500']['seed_rel']:.2f} ± {100 * s['500']['seed_rel_err']:.2f} % at N = 500, "
            f"and 1/sqrt(N) predicts {100 * s['seed_rel_2000_expected_1_over_sqrt_n']:.2f} ± "
            f"{100 * s['seed_rel_2000_expected_err']:.2f} %")


def honest_comparison(now: dict, seed: dict, before: dict, sizes: list[int]) -> str:
    """Constants, errors and reduced chi-square: before (own errors, no replica sweep), with
    the seed-to-seed error, and now (also the replicas pooled)."""
    lines = ["| N | step (points before / now) | constant | before | + missing part | "
             "now (+ pooled replicas) | shift now - before / error now | error now / before | "
             "reduced chi-square before / + missing / now |", "|---|---|---|---|---|---|---|---|---|"]
    big = []

    def ve(st, k):
        if st is None or k not in st.values or st.stderr.get(k) is None:
            return "-"
        v, e = cal.format_value_error(st.values[k], st.stderr[k])
        return f"{v} ± {e}"

    for n in sizes:
        for s in cal.STEPS:
            a, m, b = now[n].steps.get(s), seed[n].steps.get(s), before[n].steps.get(s)
            if a is None or b is None:
                continue
            for k in a.varied:
                ea, eb = a.stderr.get(k), b.stderr.get(k)
                if ea is None or eb is None or k not in b.values:
                    continue
                shift = (a.values[k] - b.values[k]) / ea
                if abs(shift) > 1:
                    big.append(f"N = {n} `{k}` ({shift:+.1f})")
                rc = f"{b.redchi:.3g} / {m.redchi:.3g} / {a.redchi:.3g}" if m is not None else \
                    f"{b.redchi:.3g} / - / {a.redchi:.3g}"
                lines.append(f"| {n} | {s} ({b.n_points} / {a.n_points}) | `{k}` | {ve(b, k)} | "
                             f"{ve(m, k)} | {ve(a, k)} | {shift:+.2f} | {ea / eb:.2f} | {rc} |")
    note = ("No constant moves by more than its standard error." if not big else
            "Moves beyond one standard error: " + ", ".join(big) + ".")
    note += ("  Where the point counts differ (before / now) a point near a selection "
             "threshold (regime share 0.8, |phi - phi_c| <= 0.005) crossed it because the "
             "constants of the earlier steps moved a little: such a shift is a selection "
             "effect, not one of the weights.")
    return "\n".join(lines) + "\n\n" + note


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", action="store_true", help="also redraw docs/figures/fig*.png")
    ap.add_argument("--update-parameter-sets", action="store_true",
                    help="write the completion rows into cohesive_rheology/data/parameter_sets.csv")
    args = ap.parse_args()
    files, df = dataset()
    rel = [str(Path(f).relative_to(ROOT)) for f in files]
    base = cr.parameter_set("hookean-vdw", 0.1).published()
    good01 = cal.good_points(df, mu=0.1)
    # system sizes with a campaign of good mu = 0.1 rows (the two N = 1000 rows of
    # banded-mu0.1, the failure-path check, get no fit of their own)
    counts = good01["n_particles"].astype(int).value_counts()
    sizes = sorted(int(n) for n, c in counts.items() if c >= 10)
    free: dict[int, cal.CalibrationResult] = {}
    before: dict[int, cal.CalibrationResult] = {}
    seed_only: dict[int, cal.CalibrationResult] = {}
    for n in sizes:
        files_n = sorted(set(df.loc[df["n_particles"] == n, "source_file"]))
        name = " + ".join(str(Path(f).relative_to(ROOT)) for f in files_n)
        fit = cal.calibrate(df, base, dataset=name, on_missing="skip", n_particles=n)
        print(f"--- N = {n}")
        print(fit.summary())
        fit.save(fit_path(n))
        free[n] = fit
        old_df = df[~df["sweep"].isin(REPLICA_SWEEPS)]
        before[n] = cal.calibrate(old_df, base, dataset=name, on_missing="skip",
                                  n_particles=n, **BEFORE)
        before[n].save(before_path(n))
        seed_only[n] = cal.calibrate(old_df, base, dataset=name, on_missing="skip",
                                     n_particles=n)
    # the completion of Table I: the largest N whose inertial and critical steps both worked
    n_c = max((n for n in sizes if {"inertial", "critical"} <= set(free[n].steps)),
              default=sizes[0])
    comps: dict[float, cal.CalibrationResult] = {}
    bases: dict[float, cr.ParameterSet] = {0.1: base}
    comps[0.1] = completion(df, base, n_c)
    # N = 500 check of the inertial completion at mu = 0.1 (the mu = 0.3, 0.5 completions use
    # N = 500 inertial runs): same constants held, N = 500 rows only
    check500 = completion(df, base, 500, steps=("inertial",))
    # the completions at mu = 0.3, 0.5: critical rows N = 2000; inertial rows N = 2000 where
    # the sweep inertial-mu0.3-0.5-N2000 has them (as at mu = 0.1), else N = 500
    by_mu: dict[float, cal.CalibrationResult] = {}
    by_mu_large: dict[float, cal.CalibrationResult] = {}
    for mu in MUS[1:]:
        sub = df[np.isclose(df["mu"], mu)]
        if not len(sub):
            continue
        bases[mu] = cr.parameter_set("hookean-vdw", mu).published()
        large_inert = sub[(sub["n_particles"].astype(int) == 2000)
                          & np.isclose(sub["bond"].astype(float), 0.0)
                          & sub["sweep"].astype(str).str.startswith("inertial")]
        # free fit (phi_c, chi, alpha_inert; alpha_int, alpha_coh2): what the data say alone;
        # inertial step on the N = 500 runs
        by_mu[mu] = cal.calibrate(sub.drop(index=large_inert.index), bases[mu],
                                  on_missing="skip", steps=("inertial", "critical"),
                                  dataset="?")
        by_mu[mu].dataset = contributing_files(by_mu[mu], df)
        print(f"--- mu = {mu} (free, inertial N = 500)")
        print(by_mu[mu].summary())
        by_mu[mu].save(FITS / f"hookean-vdw-mu{mu:g}-N500.json")
        if len(large_inert):
            by_mu_large[mu] = cal.calibrate(sub, bases[mu], on_missing="skip", n_particles=2000,
                                            steps=("inertial", "critical"), dataset="?")
            by_mu_large[mu].dataset = contributing_files(by_mu_large[mu], df)
            print(f"--- mu = {mu} (free, N = 2000)")
            print(by_mu_large[mu].summary())
            by_mu_large[mu].save(FITS / f"hookean-vdw-mu{mu:g}-N2000.json")
        comps[mu] = completion(sub, bases[mu], 2000 if len(large_inert) else None)
    rows: list[dict[str, str]] = []
    for mu, comp in comps.items():
        print(f"--- Table I completion, mu = {mu:g}")
        print(comp.summary())
        comp.save(completion_path(mu))
        r = completion_rows(comp, bases[mu], df)
        cal.write_parameter_rows(r, rows_path(mu))
        rows += r
    print(f"wrote {FITS}/*.json and {FITS}/hookean-vdw-mu*-rows.csv")
    if args.update_parameter_sets:
        cal.update_parameter_sets(rows)
        print(f"updated {PARAMETER_FILE}; regenerate docs/parameters.md with "
              "`cohesive-rheology params --markdown > docs/parameters.md`")
    comp = comps[0.1]
    costs, tot = cost_table(df)
    paper_ps, paper_desc = paper_campaign_particle_steps()
    rate = tot["ps"] / tot["cpu"] if tot["cpu"] else math.nan
    paper_cpu_h = paper_ps / rate / 3600 if rate else math.nan

    md = ["# Calibration: the project's DEM dataset and the Appendix B fits", "",
          "Generated by `python validation/calibrate_campaign.py` from `data/dem/*.csv`; do not "
          "edit by hand.", "",
          "## Workflow", "",
          "1. Sweeps (`cohesive-rheology sweep data/dem/<name>.toml`, `cohesive_rheology.sweep`)"
          " run the scenes of a TOML file in parallel (local processes, or a Dask cluster with "
          "`--scheduler`), append one row per finished scene to `data/dem/<name>.csv` with its "
          "provenance (code version, engine, seed, N, strain, wall and CPU time, status, failure "
          "reason), skip finished scenes on a rerun and resume an interrupted one from its "
          "checkpoint.  Run lengths are set by `target_rel_err` (p and tau to a relative "
          "standard error from block averaging), bounded by `max_strain`.",
          "2. `cohesive-rheology calibrate data/dem/*.csv --set hookean-vdw --mu 0.1` "
          "(`cohesive_rheology.calibration.calibrate`) runs the steps of Appendix B with lmfit "
          "models that wrap the closure functions: (1) phi_c, chi, alpha_inert from inertial "
          "points, Eq. (9); (2) eps, alpha_QS from quasistatic points with phi_c fixed, Eq. (7);"
          " (3) phi_a, alpha_coh1 from cohesive points, Eq. (11); (4) alpha_int, alpha_coh2 at "
          "phi = phi_c, Eqs. (8), (12); (5) eta_s, alpha_1, I_0, alpha_2 of Eqs. (13)-(15); "
          "(6) alpha_3, alpha_4 of Eq. (19).  Pressures are fitted as log p.",
          "3. Point selection: a point enters the fit of a term when that term carries at least "
          "80 % of the blended pressure (Eq. 10) under the current parameters "
          "(`calibration.regime_shares`); failed, inhomogeneous and nonstationary runs never enter.  By "
          "default the selected points are fitted through the blend with the other constants "
          "held (two passes), because the pure-term fit of Appendix B is biased by the up to "
          "20 % share of the other terms (on synthetic data it returns alpha_coh1 15 % low, "
          "six standard errors; `tests/test_calibration.py`).",
          "4. Standard errors are lmfit's, scaled by the reduced chi-square; a step that the "
          "data cannot constrain is skipped with the reason below (the API raises "
          "`CalibrationError` naming the constants and the runs that would constrain them).",
          "5. Honest errors (`calibration.replica_errors`, section below): runs that differ only "
          "in the seed are pooled into one point whose error comes from their scatter "
          "(`pool_seeds=True`), and a single run's error gets the measured seed-to-seed part "
          "of its regime added in quadrature (`seed_error=\"measured\"`, from "
          "`cohesive_rheology/data/seed_scatter.csv`); `--no-pool-seeds` and `--seed-error off`"
          " (API: `pool_seeds=False`, `seed_error=None`) give the fit on the runs' own errors; "
          "the table, measured at N = 500, is scaled to each run's N as 1/N in variance "
          "(`--no-seed-scale-with-n`, `seed_scale_with_n=False`: unscaled). "
          "Seed replicas of a state point: `replicas = n` in the sweep TOML.",
          "",
          "### Your own particles", "",
          "```toml",
          "# my-sweep.toml",
          "name = \"my-sweep\"",
          "output = \"data/dem/my-sweep.csv\"",
          "replicas = 4          # seeds 0..3 of every point: calibrate pools them",
          "[run]",
          "strain = 4.0",
          "average_strain = 2.0",
          "target_rel_err = 0.03",
          "max_strain = 15.0",
          "[scene]",
          "mu = 0.2",
          "n_particles = 2000",
          "[[grid]]",
          "phi = [0.55, 0.57, 0.59, 0.60]",
          "gamma_hat = [3e-4, 1e-3, 3e-3]",
          "```", "",
          "```",
          "cohesive-rheology sweep my-sweep.toml --workers 8      # kill it and rerun: it resumes",
          "cohesive-rheology sweep my-sweep.toml --scheduler tcp://host:8786   # on a Dask cluster",
          "cohesive-rheology calibrate data/dem/my-sweep.csv --set hookean-vdw --mu 0.1 "
          "--skip-missing --out data/fits/mine.json --table",
          "```", "",
          "```python",
          "import dataclasses, cohesive_rheology as cr",
          "from cohesive_rheology import calibration as cal",
          "df = cal.load_dataset([\"data/dem/my-sweep.csv\"])",
          "base = dataclasses.replace(cr.parameter_set(\"hookean-vdw\", 0.1), name=\"mine\", mu=0.2)",
          "fit = cal.calibrate(df, base, dataset=\"data/dem/my-sweep.csv\", on_missing=\"skip\")",
          "print(fit.summary()); fit.save(\"data/fits/mine.json\")",
          "ps = cal.fitted_parameter_set(\"data/fits/mine.json\", base=base)",
          "cr.pressure(0.58, 1e-3, 0.0, ps)",
          "```", "",
          "## Dataset", "",
          f"Files: {', '.join(f'`{r}`' for r in rel)} (the sweep definitions are the `.toml` "
          "files beside them).  Hookean contact (`replicas-mu0.1` also holds Hertz and Rognon "
          "replicas, which the Hookean + vdW fits leave out), e = 0.7, k_t/k_n = 2/7, dt = t_c/50, "
          "theta = 4e-5, s_max = d/4, built-in engine, N = "
          + " and ".join(str(n) for n in sorted(set(int(x) for x in df["n_particles"])))
          + ".", "",
          costs, "",
          f"CPU time of the dataset: **{tot['cpu']:.0f} CPU s ({tot['cpu'] / 3600:.2f} CPU h)** "
          f"for {tot['ps']:.3g} particle-steps ({rate:.3g} particle-steps per CPU second, one "
          "core per scene).", "",
          "Scaling to the paper's campaign: the cost of a run is N x strain / (gamma_hat dt) "
          f"particle-steps; dt = t_c/50 gives {steps_per_strain(1.0):.3g}/gamma_hat steps per "
          f"unit strain.  A notional version of the paper's campaign ({paper_desc}) is "
          f"{paper_ps:.3g} particle-steps, i.e. about **{paper_cpu_h:.3g} CPU hours** at our "
          f"rate ({paper_cpu_h / max(tot['cpu'] / 3600, 1e-9):.3g} times this dataset); the "
          "runs at gamma_hat = 3.2e-6 alone are "
          f"{100 / sum(10 ** (-k / 2) for k in range(11)):.0f} % of it.  That is why the cohesive points "
          "here use Bo* = 1e-3..1e-2: the cohesive transition sits at gamma_hat ~ alpha_4 "
          "sqrt(Bo*) = 3e-3..1e-2, so the rate-independent plateau is reached at gamma_hat "
          "3e-4..1e-3 (30 to 100 times fewer steps per strain than the paper's 3.2e-6).  The "
          "price is an extrapolation: the paper's Bo* reach 5e-5, and we assume that its "
          "scalings Bo*^(eps/(eps+chi)) and sqrt(Bo*) still hold at 1e-3..1e-2.", "",
          "N = 500 instead of 2000: the standard error of p scales like 1/sqrt(N x strain), so "
          "at a fixed target error the cost is about the same, while the minimum run (transient "
          "plus averaging window) is four times cheaper; the price is a finite-size shift of "
          "phi_c and larger fluctuations, which is why our phi_c is fitted, not taken from "
          "Table I.", "",
          plateau_check(df), "",
          "Runs not ok (failed or nonstationary; recorded, excluded from every fit).  The "
          "Appendix A check "
          "(`cohesive_rheology.dem.result.homogeneity`) fails a run whose time-averaged velocity "
          "profile deviates from the linear one by more than 0.08 (rms, in units of gdot H) or "
          "whose phi profile varies by more than 8 %; a run whose averaging window still "
          "drifts (the Geweke test of `drift_test`, status `nonstationary`) is set aside too.  "
          + banding_note(df)
          + replica_failure_note(df) + ":", "",
          failures_table(df), "",
          "Rows excluded by `good_points`: "
          + "; ".join(f"N = {n}: {free[n].excluded or 'none'}" for n in sizes) + ".", "",
          "## Honest errors: seed replicas and the seed-to-seed part", "",
          "One run's blocking error sees the time fluctuations of its own packing only; "
          "packings of one state differ by more (`docs/validation/dem.md`, \"Standard errors: are "
          "they honest?\").  Before the steps, the calibration pools the runs that differ only in "
          "the seed (every Scene field but the seed equal, same engine) into one point with "
          "`dem.replicas.pool_replicas`: the replica mean and, as its error, std(ddof=1)/sqrt(M)"
          " from the scatter; below 8 replicas the larger of that and the model error "
          "sqrt(mean(e_i^2) + (s x)^2)/sqrt(M) (the scatter of few values is too noisy to "
          "weight a fit: `tests/test_calibration_replicas.py`" + coverage_note() + ").  "
          "Every single run gets the "
          "seed-to-seed relative sd s of its regime (arg-max of Eq. 10 under Table I) added in "
          "quadrature to its p and eta errors, so its log-p weight is "
          "1/sqrt((e/p)^2 + s_p^2 + rel_floor^2).  The values, measured with seed replicas "
          "(`validation/dem_replica_pooling.py`, N = 500; the intermediate regime is not "
          "measured and takes the quasistatic value; Hertz and Rognon points fall back to the "
          "Hookean values of a regime they lack), come in two kinds (column `errors`): "
          "`current`, the seed-to-seed part that the errors of the estimator since commit "
          f"{ESTIMATOR_COMMIT} miss; `v0`, what the errors of the estimator before it miss at the "
          "campaign's run length (its deficit on short series and the seed part together; the "
          "same replicas, the old estimator re-applied to their series).  This script marks "
          "each row's `error_estimator` from its code version (git ancestry of the commit): "
          + estimator_note(df) + "  " + n_scaling_note() + ":", "",
          seed_table_md(), "",
          "Pooled points: " + "; ".join(
              f"N = {n}: " + (", ".join(
                  f"{g['n_replicas']} replicas (seeds {g['seeds'].split(',')[0]}, "
                  f"{g['seeds'].split(',')[1]}, ...)" for g in free[n].options['pooled'])
                  if free[n].options.get('pooled') else "none")
              for n in sizes) + ".  The missing parts used (s_p, s_eta) "
          "by regime: " + "; ".join(
              f"N = {n}: " + ", ".join(f"{k} {100 * v[0]:.2g} %, {100 * v[1]:.2g} %" for k, v in
                                       free[n].options.get('seed_rel_by_regime', {}).items())
              for n in sizes) + ".", "",
          "What the honest errors change.  *Before*: the fit on the runs' own errors "
          "(`pool_seeds=False, seed_error=None`, without the `replicas-mu0.1` sweep; "
          "saved as `data/fits/hookean-vdw-mu0.1-N<N>-own-errors.json`); *+ missing part*: "
          "the same data with what each run's error misses added (for `v0` rows the "
          "estimator's deficit and the seed part together); *now*: also the replica sweep, "
          "pooled with the seed-1 runs of the same scenes (the fits in "
          "`data/fits/hookean-vdw-mu0.1-N<N>.json`).  Shift in units of the standard error "
          "now:", "",
          honest_comparison(free, seed_only, before, sizes), "",
          "## Summary", "",
          *summary_lines(free, sizes, comp, n_c),
          *[f"- Table I completed (mu = {mu:g}, other constants held): alpha_inert = "
            f"{_ve(c, 'inertial', 'alpha_inert')}, alpha_coh2 = {_ve(c, 'critical', 'alpha_coh2')}."
            for mu, c in comps.items() if mu != 0.1], "",
          "## Ours against Table I (mu = 0.1)", "",
          "Free fits (every constant of the steps fitted) for each system size, against "
          "Table I.  Differences in units of the combined standard error "
          "sqrt(e_ours^2 + e_TableI^2); Table I prints uncertainties only for phi_c, chi, eps "
          "and phi_a.", "",
          cal.comparison_table_multi({f"N = {n}": free[n] for n in sizes}, base), "",
          "### Table I completed (mu = 0.1, 0.3, 0.5)", "",
          "The two constants the transcription lost, fitted with every other Table I constant "
          f"held ({', '.join(TABLE_I_HELD)} at their Table I values of that mu), so that they "
          "are consistent with the rest of the set.  These are the rows of "
          "`cohesive_rheology/data/parameter_sets.csv` (copies in "
          "`data/fits/hookean-vdw-mu<mu>-rows.csv`); with them every Hookean + vdW closure "
          "works at mu = 0.1, 0.3 and 0.5.", "",
          completion_table(comps), "",
          completion_n_check(comps[0.1], check500, n_c,
                             {**({0.1: free[500]} if 500 in free else {}), **by_mu}, comps, df,
                             {**({0.1: free[2000]} if 2000 in free else {}), **by_mu_large}),
          ""]
    if by_mu:
        md += ["### phi_c(mu) and the free fits at mu = 0.3, 0.5", "",
               "Free fits at the other friction coefficients (nothing held but the constants of "
               "the other terms): inertial step (Eq. 9) on the N = 500 runs of "
               "`inertial-mu0.3-0.5` (and on the N = 2000 runs of `inertial-mu0.3-0.5-N2000` "
               "in the N = 2000 rows), critical step (Eqs. 8 + 12) on the N = 2000 runs at "
               "Table I's phi_c of `critical-mu0.3-0.5-N2000` (the selection |phi - phi_c| <= "
               "0.005 uses the fitted phi_c; the blend of Eq. (10) absorbs the offset).  mu = 0.1:"
               " the free fits of the campaign (N = 500 and N = 2000).", "",
               "| mu | phi_c ours | phi_c Table I | chi ours | chi Table I | alpha_inert ours | "
               "points | alpha_int ours | alpha_int Table I | alpha_coh2 ours | points |",
               "|---|---|---|---|---|---|---|---|---|---|---|"]
        allm = [(f"{0.1:g} (N = {sizes[0]})", 0.1, free[sizes[0]])] + [
            (f"{mu:g} (N = 500)", mu, f) for mu, f in by_mu.items()]
        if 2000 in free and by_mu_large:
            allm += [(f"{0.1:g} (N = 2000)", 0.1, free[2000])] + [
                (f"{mu:g} (N = 2000)", mu, f) for mu, f in by_mu_large.items()]
        for label, mu, f in allm:
            t = cr.parameter_set("hookean-vdw", mu)
            if "inertial" not in f.steps:
                md.append(f"| {label} | skipped: {f.skipped.get('inertial', '')[:80]} |" + " |" * 9)
                continue
            st = f.steps["inertial"]
            v = {k: cal.format_value_error(st.values[k], st.stderr[k]) for k in st.varied}
            crit = f.steps.get("critical")
            if crit is not None:
                c = {k: cal.format_value_error(crit.values[k], crit.stderr[k]) for k in crit.varied}
                ai = f"{c['alpha_int'][0]} ± {c['alpha_int'][1]}" if "alpha_int" in c else "-"
                ac = f"{c['alpha_coh2'][0]} ± {c['alpha_coh2'][1]}" if "alpha_coh2" in c else "-"
                cn = str(crit.n_points)
            else:
                ai = ac = "not fitted"
                cn = "0"
            md.append(f"| {label} | {v['phi_c'][0]} ± {v['phi_c'][1]} | {t.phi_c:g} ± "
                      f"{t.uncertainties.get('phi_c', 0):g} | {v['chi'][0]} ± {v['chi'][1]} | "
                      f"{t.chi:g} ± {t.uncertainties.get('chi', 0):g} | {v['alpha_inert'][0]} ± "
                      f"{v['alpha_inert'][1]} | {st.n_points} | {ai} | {t.alpha_int:g} | {ac} | "
                      f"{cn} |")
        md.append("")
    for n in sizes:
        if free[n].skipped:
            md += [f"Steps the N = {n} data could not constrain (base values kept):", ""]
            md += [f"- **{k}**: {why}" for k, why in free[n].skipped.items()]
            md.append("")
    for mu, c in comps.items():
        if c.skipped:
            md += [f"Completion steps skipped at mu = {mu:g}:", ""] + [
                f"- **{k}**: {why}" for k, why in c.skipped.items()] + [""]
    md += ["## Step details", ""]
    for s, st in [(f"N={n} {k}", v) for n in sizes for k, v in free[n].steps.items()] + \
            [(f"mu={mu:g} free {k}", v) for mu, f in by_mu.items() for k, v in f.steps.items()] + \
            [(f"mu={mu:g} N=2000 free {k}", v) for mu, f in by_mu_large.items()
             for k, v in f.steps.items()] + \
            [(f"completion mu={mu:g} {k}", v) for mu, c in comps.items() for k, v in c.steps.items()]:
        md.append(f"- **{s}, {st.label}**: {st.n_points} points; selection: {st.selection}; "
                  f"reduced chi-square {st.redchi:.3g}.")
        cor = [f"{a}/{b} {v:+.2f}" for a, d in st.correl.items() for b, v in d.items() if a < b]
        if cor:
            md.append(f"  Correlations: {', '.join(cor)}.")
        if st.checks:
            md.append(f"  Checks: {json.dumps(st.checks)}.")
    md += ["", "## Data-file rows for the lead", "",
           "`data/fits/hookean-vdw-mu<mu>-rows.csv` (mu = 0.1, 0.3, 0.5) hold the rows (source "
           "\"fitted: data/dem/<files>, <step>\") that complete the Hookean + vdW sets; "
           "`python validation/calibrate_campaign.py --update-parameter-sets` writes them into "
           "`cohesive_rheology/data/parameter_sets.csv` (then regenerate `docs/parameters.md` "
           "with `cohesive-rheology params --markdown > docs/parameters.md`).  "
           "`cohesive_rheology.calibration.fitted_parameter_set(\"data/fits/"
           "hookean-vdw-mu<mu>-tableI-completion.json\")` gives the same complete set from the "
           "fit file.", "",
           "## Figures", "",
           "`python validation/fig_all.py` (or each `validation/fig*.py`) redraws Figs. 1, 3, 6, "
           "7, 9, 10, 11 and 12 of the paper into `docs/figures/` with our DEM points and the "
           "model lines of the fitted set (solid) and Table I (dashed; Table I's illegible "
           "alpha_inert and alpha_coh2 taken from our fit).  A panel with no DEM points says so "
           "in its title.", ""]
    for f in ("fig01_pressure_regimes", "fig03_coordination", "fig06_regime_collapse",
              "fig07_pressure_collapse", "fig09_cohesive_pressure", "fig10_pressure_at_phic",
              "fig11_stress_ratio", "fig12_stress_ratio_collapse"):
        md.append(f"![{f}](figures/{f}.png)")
    DOC.parent.mkdir(parents=True, exist_ok=True)
    DOC.write_text("\n".join(md) + "\n")
    print(f"wrote {DOC}")
    if args.figures:
        sys.path.insert(0, str(ROOT / "validation"))
        import fig_all  # noqa: F401  (draws on import)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
