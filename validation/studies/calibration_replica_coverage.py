"""How often do the fit errors of pooled seed replicas cover the true constant?  (Synthetic data.)

The setup of ``tests/test_calibration_replicas.py::test_synthetic_seed_scatter_coverage``: the
quasistatic step (Eq. 7) on 8 volume fractions 0.62-0.66 at gamma_hat = 1e-5, Table I
(mu = 0.1) as the true set, each run's p scattered by a seed-to-seed part of 2 % and by its
own 0.5 % (its reported error), M seed replicas per phi pooled by
:func:`cohesive_rheology.calibration.calibrate`.  For each M the script counts how often
|eps_fit - eps_true| <= stderr(eps) over ``--trials`` data sets, against the nominal rate of
Student-t with 6 degrees of freedom (lmfit scales the covariance by the reduced chi-square):

* ``scatter``: the pooled error is the replica scatter alone (``min_scatter_replicas = 2``);
* ``model``: below 8 replicas the larger of the scatter error and the model error with the
  seed part s = 2 % (the default rule of :func:`~cohesive_rheology.calibration.pool_seed_replicas`).

Usage::

    python validation/studies/calibration_replica_coverage.py [--trials 1000]

Writes ``data/calibration_replica_coverage.json`` (rates, their binomial errors, provenance);
``validation/studies/calibrate_campaign.py`` quotes it in ``docs/calibration.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

import cohesive_rheology as cr
from cohesive_rheology import calibration as cal
from cohesive_rheology.provenance import code_version

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "data" / "calibration_replica_coverage.json"
PHIS = (0.62, 0.625, 0.63, 0.635, 0.64, 0.645, 0.65, 0.66)
SEED_PART, OWN = 0.02, 0.005
SETTINGS = {"scatter": [3, 5, 8, 16], "model": [3, 5]}


def frame(true: cr.ParameterSet, m: int, rng: np.random.Generator) -> pd.DataFrame:
    rows = []
    for phi in PHIS:
        p0 = float(cr.pressure(phi, 1e-5, 0.0, true))
        for s in range(1, m + 1):
            f = 1 + SEED_PART * rng.standard_normal() + OWN * rng.standard_normal()
            rows.append(dict(phi=phi, gamma_hat=1e-5, bond=0.0, mu=0.1, contact="hookean",
                             cohesion="none", n_particles=500, seed=s, engine="builtin",
                             status="ok", homogeneous=True, pressure=p0 * f,
                             pressure_err=OWN * p0, shear_stress=0.3 * p0 * f,
                             shear_stress_err=OWN * p0, stress_ratio=0.3,
                             stress_ratio_err=0.003))
    return pd.DataFrame(rows)


def coverage(mode: str, m: int, trials: int, rng: np.random.Generator) -> dict:
    true = dataclasses.replace(cr.parameter_set("hookean-vdw", 0.1).published(),
                               alpha_inert=0.05, alpha_coh2=0.02)
    kw = ({"seed_error": None, "min_scatter_replicas": 2} if mode == "scatter" else
          {"seed_error": {r: (SEED_PART, 0.0) for r in cal.SEED_REGIMES}})
    inside = 0
    for _ in range(trials):
        st = cal.calibrate(frame(true, m, rng), true, steps=("quasistatic",), rel_floor=0.0,
                           **kw).steps["quasistatic"]
        inside += abs(st.values["eps"] - true.eps) <= st.stderr["eps"]
    frac = inside / trials
    return {"mode": mode, "replicas": m, "trials": trials, "covered": frac,
            "covered_err": math.sqrt(frac * (1 - frac) / trials)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1000)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rng = np.random.default_rng(11)
    rows = [coverage(mode, m, args.trials, rng) for mode, ms in SETTINGS.items() for m in ms]
    nominal = 2 * stats.t.cdf(1.0, len(PHIS) - 2) - 1
    OUT.write_text(json.dumps({
        "script": "validation/studies/calibration_replica_coverage.py",
        "code_version": code_version(),
        "setup": {"phis": PHIS, "gamma_hat": 1e-5, "seed_part": SEED_PART, "own_error": OWN,
                  "step": "quasistatic", "constant": "eps", "rel_floor": 0.0,
                  "rng_seed": 11},
        "nominal": nominal,
        "results": rows,
        "wall_time_s": time.perf_counter() - t0,
        "machine": platform.platform(),
        "python": sys.version.split()[0],
    }, indent=1) + "\n")
    for r in rows:
        print(f"{r['mode']:8s} M = {r['replicas']:2d}: {100 * r['covered']:.0f} +- "
              f"{100 * r['covered_err']:.0f} % within 1 sigma (nominal {100 * nominal:.0f} %)")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
