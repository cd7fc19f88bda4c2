"""Does the slow inertial transient bias the calibration's inertial data?

docs/dem.md ("Transients") shows on 24 replicas at phi 0.55, gamma_hat 1e-2 (N = 500) that the
ensemble p still falls by about 3 % after strain 2, below what a single run's drift test can
resolve.  The calibration's inertial runs (``data/dem/inertial-mu0.1.csv``) average after a
2-strain transient.  This script compares them, state by state, with the same states run after
a 6-strain transient (``data/transient_bias/inertial-mu0.1-transient6.toml``, run it with
``cohesive-rheology sweep``), and refits alpha_inert (Eq. 9, phi_c and chi held at the N = 500
fit) to each set of matched states.

Prints per state p(2) and p(6) with errors, their ratio and z-score, the error-weighted mean
log-ratio, and the two alpha_inert; writes ``data/transient_bias/summary.json``.

Usage::

    cohesive-rheology sweep data/transient_bias/inertial-mu0.1-transient6.toml --workers 1
    python validation/dem_transient_bias.py
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

import cohesive_rheology as cr
from cohesive_rheology import calibration as cal

ROOT = Path(__file__).resolve().parents[1]
ORIG = ROOT / "data" / "dem" / "inertial-mu0.1.csv"
LONG = ROOT / "data" / "transient_bias" / "inertial-mu0.1-transient6.csv"
FIT = ROOT / "data" / "fits" / "hookean-vdw-mu0.1-N500.json"
OUT = ROOT / "data" / "transient_bias" / "summary.json"
KEY = ["phi", "gamma_hat"]


def _good(path: Path) -> pd.DataFrame:
    """Good noncohesive Hookean rows with a fixed transient (a ``transient = "auto"`` rerun of
    a drifting point averages after a moved start: not a 2-strain run)."""
    df = cal.good_points(cal.load_dataset([path]), mu=0.1, contact="hookean")
    df = df[df["bond"].astype(float) == 0.0]
    if "transient" in df:
        df = df[df["transient"].fillna("fixed").astype(str) == "fixed"]
    return df


def main() -> dict:
    if not LONG.exists():
        raise SystemExit(f"{LONG} missing: run `cohesive-rheology sweep {LONG.with_suffix('.toml')}` first")
    a = _good(ORIG)
    b = _good(LONG)
    m = a.merge(b, on=KEY, suffixes=("_2", "_6"))
    m = m.sort_values(KEY).reset_index(drop=True)
    r = m["pressure_6"] / m["pressure_2"]
    # the two runs share the packing and the first strains, but their averaging windows do not
    # overlap: errors combined as independent
    rel = np.hypot(m["pressure_err_2"] / m["pressure_2"], m["pressure_err_6"] / m["pressure_6"])
    z = np.log(r) / rel
    print(f"{'phi':>6} {'gamma_hat':>9} {'p(2 strains)':>22} {'p(6 strains)':>22} {'ratio':>7} {'z':>6}")
    for i in range(len(m)):
        print(f"{m.phi[i]:6.3f} {m.gamma_hat[i]:9.1e} "
              f"{m.pressure_2[i]:11.4e}±{m.pressure_err_2[i]:8.2e} "
              f"{m.pressure_6[i]:11.4e}±{m.pressure_err_6[i]:8.2e} {r[i]:7.3f} {z[i]:6.2f}")
    w = 1.0 / rel ** 2
    mean_log = float(np.sum(w * np.log(r)) / np.sum(w))
    mean_log_err = float(1.0 / math.sqrt(np.sum(w)))
    chi2 = float(np.sum(((np.log(r) - mean_log) / rel) ** 2) / max(len(m) - 1, 1))
    print(f"weighted mean p(6)/p(2) = {math.exp(mean_log):.4f} ± {mean_log_err:.4f} "
          f"({len(m)} states, reduced chi-square about the mean {chi2:.2f})")

    ref = cal.fitted_parameter_set(FIT)
    fits = {}
    for tag, df in (("transient 2", a), ("transient 6", b)):
        sel = df.merge(m[KEY], on=KEY)
        sel.index = range(len(sel))
        f = cal.fit_inertial(sel, ref, fixed=("phi_c", "chi"))
        fits[tag] = {"alpha_inert": f.values["alpha_inert"], "stderr": f.stderr["alpha_inert"],
                     "n_points": f.n_points, "redchi": f.redchi}
        print(f"{tag}: {f.summary()}")
    f2, f6 = fits["transient 2"], fits["transient 6"]
    ra = f6["alpha_inert"] / f2["alpha_inert"]
    ra_err = ra * math.hypot(f2["stderr"] / f2["alpha_inert"], f6["stderr"] / f6["alpha_inert"])
    print(f"alpha_inert(6) / alpha_inert(2) = {ra:.4f} ± {ra_err:.4f}")
    out = {
        "script": "validation/dem_transient_bias.py",
        "code_version": cr.__version__,
        "runs_2": str(ORIG.relative_to(ROOT)), "runs_6": str(LONG.relative_to(ROOT)),
        "code_version_runs_6": sorted(set(b["code_version"].astype(str))),
        "wall_time_runs_6_s": float(b["wall_time"].sum()),
        "phi_c_chi_held_from": str(FIT.relative_to(ROOT)),
        "states": [{"phi": float(m.phi[i]), "gamma_hat": float(m.gamma_hat[i]),
                    "p_2": float(m.pressure_2[i]), "p_2_err": float(m.pressure_err_2[i]),
                    "p_6": float(m.pressure_6[i]), "p_6_err": float(m.pressure_err_6[i]),
                    "ratio": float(r[i]), "z": float(z[i])} for i in range(len(m))],
        "mean_ratio": math.exp(mean_log), "mean_log_ratio_err": mean_log_err,
        "redchi_about_mean": chi2, "fits": fits, "alpha_inert_ratio": ra, "alpha_inert_ratio_err": ra_err,
    }
    OUT.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return out


if __name__ == "__main__":
    main()
