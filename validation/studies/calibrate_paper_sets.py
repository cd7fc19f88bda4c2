"""Appendix B fits of the Hertz + vdW and Hookean + Rognon sets (mu = 0.1) from our DEM.

Runs :func:`cohesive_rheology.calibration.calibrate` (the steps of Appendix B, the defaults of the
Hookean campaign: fits through the blend of Eq. (10), two passes, seed-to-seed errors) on

* Hertz + vdW: the N = 2000 Hertz sweeps ``data/dem/hertz-*-mu0.1-N2000.csv`` (runs with the
  default restitution parameter 0.7 only: the damping-check runs of ``hertz-check`` at 0.16 are
  another material), base ``parameter_set("hertz-vdw", 0.1)`` (Sec. VI), all six steps with
  phi_c held at 0.614 (Sec. VI: "the same as those for Hookean contact"): with phi_c free the
  step-1 selection (inertial share >= 0.8 under the current fit) shrinks below the minimum as the
  fit moves phi_c below the densest inertial runs (``--free-phi-c`` runs it anyway and reports);
  regime share >= 0.6 instead of the campaign's 0.8 (``min_share``): under the Hertz set p_coh,2
  ~ Bo*^0.52 carries more than 20 % of the pressure at every cohesive run above phi = 0.48, so at
  0.8 step 3 has one point; the fits go through the blend of Eq. (10), which models the rest.
  The fit at the default 0.8 is written beside it (``-share0.8``) as a check;
* Hookean + Rognon: ``data/dem/rognon-mu0.1-N2000.csv`` with the N = 2000 noncohesive Hookean runs
  of the Hookean + vdW campaign (the same contact law at Bo* = 0), base
  ``parameter_set("hookean-rognon", 0.1)``: steps 3 and 4 only (phi_a, alpha_coh1, alpha_coh2),
  the noncohesive constants held at the base set's (Table I, completed by our Hookean fits) as in
  Sec. VI, which changes only the cohesive constants for this set; regime share >= 0.6 as for
  Hertz (at 0.8 step 3 keeps two points, phi = 0.52 and 0.54).  Step 6 of the package fits
  Eq. (19), not Rognon's Eq. (26), so alpha_5 and alpha_4 are not fitted here.

Hertz at mu = 0.3 and 0.5 (``data/dem/hertz-mu0.3-0.5-N2000.csv``, noncohesive): steps 1-2 only,
chi held at the printed 1.43, share >= 0.6, for phi_c, alpha_inert, eps (printed: 1.21, 1.10) and
alpha_QS.

Writes ``data/fits/hertz-vdw-mu0.1-N2000.json`` (and ``-share0.8.json``),
``data/fits/hookean-rognon-mu0.1-N2000.json`` and ``data/fits/hertz-vdw-mu0.3-N2000.json``,
``-mu0.5-``
and prints each fit's summary and its comparison table against the printed set (ours +- standard
error, the paper's value, the difference in combined errors).

Usage::

    python validation/studies/calibrate_paper_sets.py [--only hertz|rognon|hertz-mu] [--free-phi-c]
"""

from __future__ import annotations

import argparse
import dataclasses
import glob
from pathlib import Path

import cohesive_rheology as cr
from cohesive_rheology import calibration as cal

ROOT = Path(__file__).resolve().parents[2]
FITS = ROOT / "data" / "fits"
HOOKEAN_NONCOHESIVE = ["data/dem/inertial-mu0.1-N2000.csv", "data/dem/quasistatic-mu0.1-N2000.csv",
                       "data/dem/critical-mu0.1-N2000.csv"]


def _rel(paths):
    return [str(Path(p).resolve().relative_to(ROOT)) for p in paths]


def fit_hertz(free_phi_c: bool = False, min_share: float = 0.6):
    files = _rel(sorted(glob.glob(str(ROOT / "data/dem/hertz-*-mu0.1-N2000.csv"))))
    df = cal.load_dataset([ROOT / f for f in files])
    df = df[df["restitution"].astype(float) == 0.7]
    base = cr.parameter_set("hertz-vdw", mu=0.1)
    fixed = () if free_phi_c else ("phi_c",)
    fit = cal.calibrate(df, base, dataset=" + ".join(files), on_missing="skip", n_particles=2000,
                        fixed=fixed, min_share=min_share)
    name = ("hertz-vdw-mu0.1-N2000" + ("-free-phi-c" if free_phi_c else "")
            + ("" if min_share == 0.6 else f"-share{min_share:g}"))
    return fit, FITS / f"{name}.json"


#: Sec. VI: eps of the Hertz set at mu = 0.3, 0.5 (the only constants printed there besides chi).
HERTZ_EPS = {0.3: 1.21, 0.5: 1.10}


def fit_hertz_mu(mu: float):
    """Hertz at mu = 0.3 or 0.5 from ``hertz-mu0.3-0.5-N2000``: steps 1-2 only, chi held at the
    printed 1.43 (Sec. VI gives one chi for all mu); phi_c starts at Table I's Hookean value."""
    files = ["data/dem/hertz-mu0.3-0.5-N2000.csv"]
    df = cal.load_dataset([ROOT / f for f in files])
    base = dataclasses.replace(cr.parameter_set("hertz-vdw", mu=0.1), mu=mu, eps=HERTZ_EPS[mu],
                               phi_c=cr.parameter_set("hookean-vdw", mu=mu).phi_c)
    fit = cal.calibrate(df, base, dataset=" + ".join(files), on_missing="skip", n_particles=2000,
                        steps=("inertial", "quasistatic"), fixed=("chi",), min_share=0.6)
    return fit, FITS / f"hertz-vdw-mu{mu:g}-N2000.json"


def fit_rognon():
    files = ["data/dem/rognon-mu0.1-N2000.csv"] + HOOKEAN_NONCOHESIVE
    df = cal.load_dataset([ROOT / f for f in files])
    base = cr.parameter_set("hookean-rognon", mu=0.1)
    fixed = ("phi_c", "chi", "eps", "alpha_qs", "alpha_int", "alpha_inert")
    fit = cal.calibrate(df, base, dataset=" + ".join(files), on_missing="skip", n_particles=2000,
                        steps=("cohesive", "critical"), fixed=fixed, min_share=0.6)
    return fit, FITS / "hookean-rognon-mu0.1-N2000.json"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("hertz", "rognon", "hertz-mu"))
    ap.add_argument("--free-phi-c", action="store_true", help="Hertz: phi_c free in every step")
    args = ap.parse_args()
    runs = (("hertz", lambda: fit_hertz(args.free_phi_c)),
            ("hertz", lambda: fit_hertz(args.free_phi_c, min_share=0.8)), ("rognon", fit_rognon),
            ("hertz-mu", lambda: fit_hertz_mu(0.3)), ("hertz-mu", lambda: fit_hertz_mu(0.5)))
    for name, fn in runs:
        if args.only and args.only != name:
            continue
        fit, path = fn()
        fit.save(path)
        print(f"## {fit.base_name}, mu = {fit.base_mu:g} -> {path.relative_to(ROOT)}\n")
        print(fit.summary())
        print()
        for s, why in fit.skipped.items():
            print(f"skipped {s}: {why}")
        print()
        print(cal.comparison_table_markdown(fit))
        print()


if __name__ == "__main__":
    main()
