"""How does the seed-to-seed part of the scatter scale with the system size N?

The calibration adds the seed-to-seed part measured at N = 500
(``cohesive_rheology/data/seed_scatter.csv``) to single runs of every size, N = 2000 included
(docs/calibration.md), scaled as 1/N in variance (``seed_scale_with_n``, the default).  This
script is the measurement behind that scaling: if packings of a larger box differ less, as
independent sub-volumes would, the relative part falls as 1/sqrt(N).  It pools the
24 N = 500 replicas of the cohesive vdW state phi = 0.59, gamma_hat = 1e-3, Bo* = 1e-3
(``data/dem/replicas-mu0.1.csv``, seeds 301-324) and the 24 N = 2000 replicas of the same state
and run settings (``data/replicas_n2000/vdw-mu0.1-N2000.toml``; run it with
``cohesive-rheology sweep``) with :func:`cohesive_rheology.dem.pool_replicas`, and prints for p,
tau and eta the scatter over the runs' own errors and the relative seed-to-seed part at both
sizes, with the 1/sqrt(N) expectation beside the N = 2000 value.  Writes
``data/replicas_n2000/summary.json``.

Usage::

    cohesive-rheology sweep data/replicas_n2000/vdw-mu0.1-N2000.toml --workers 2
    python validation/studies/dem_seed_scatter_n.py
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

import cohesive_rheology as cr
from cohesive_rheology import calibration as cal
from cohesive_rheology.dem import pool_replicas

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "data" / "dem" / "replicas-mu0.1.csv"
LARGE = ROOT / "data" / "replicas_n2000" / "vdw-mu0.1-N2000.csv"
OUT = ROOT / "data" / "replicas_n2000" / "summary.json"
STATE = {"phi": 0.59, "gamma_hat": 1e-3, "bond": 1e-3, "cohesion": "vdw", "contact": "hookean"}
QUANTITIES = ("pressure", "shear_stress", "stress_ratio")


def _rows(path: Path):
    df = cal.load_dataset([path])
    sel = np.ones(len(df), bool)
    for k, v in STATE.items():
        col = df[k]
        sel &= (np.isclose(col.astype(float), v) if isinstance(v, float)
                else (col == v).to_numpy())
    return df[sel]


def _pool(path: Path):
    rows = _rows(path)
    pooled = pool_replicas([cal.row_as_replica(r) for r in rows.to_dict("records")], on_bad="exclude")
    return pooled, float(rows["wall_time"].sum())


def _rel_part(q) -> tuple[float, float]:
    """Relative seed-to-seed part and its error (from the excess variance's error)."""
    m = abs(q.mean)
    rel = q.excess / m
    # d sqrt(v) = dv / (2 sqrt(v)); where the excess is ~0 quote the one-sigma upper value
    err = (q.excess_var_err / (2.0 * q.excess * m) if q.excess > 0
           else math.sqrt(max(q.excess_var_err, 0.0)) / m)
    return rel, err


def main() -> dict:
    if not LARGE.exists():
        raise SystemExit(f"{LARGE} missing: run `cohesive-rheology sweep {LARGE.with_suffix('.toml')}` first")
    out: dict = {"script": "validation/studies/dem_seed_scatter_n.py",
                 "code_version": cr.__version__,
                 "state": STATE, "sizes": {}}
    pooled = {}
    for n, path in ((500, SMALL), (2000, LARGE)):
        p, wall = _pool(path)
        pooled[n] = p
        out["sizes"][str(n)] = {"csv": str(path.relative_to(ROOT)), "n_replicas": p.n_replicas,
                                "excluded": [list(e) for e in p.excluded],
                                "code_versions": list(p.code_versions), "wall_time_s": wall}
    print(f"state {STATE}")
    print(f"{'quantity':>13} {'N':>5} {'M':>3} {'mean':>11} {'own err':>8} {'scatter/own':>13} "
          f"{'seed part':>14} {'1/sqrt(N) from N=500':>21}")
    for name in QUANTITIES:
        res = {}
        for n in (500, 2000):
            q = pooled[n][name]
            rel, err = _rel_part(q)
            res[n] = {"mean": q.mean, "within_err_rel": q.within_err / abs(q.mean),
                      "ratio": q.ratio, "ratio_err": q.ratio_err, "seed_rel": rel,
                      "seed_rel_err": err, "n_replicas": q.n_replicas}
        expect = res[500]["seed_rel"] * math.sqrt(500 / 2000)
        expect_err = res[500]["seed_rel_err"] * math.sqrt(500 / 2000)
        res["seed_rel_2000_expected_1_over_sqrt_n"] = expect
        res["seed_rel_2000_expected_err"] = expect_err
        for n in (500, 2000):
            r = res[n]
            tail = f"{expect * 100:8.2f} ± {expect_err * 100:.2f} %" if n == 2000 else ""
            print(f"{name:>13} {n:5d} {r['n_replicas']:3d} {r['mean']:11.4e} "
                  f"{r['within_err_rel'] * 100:7.2f}% {r['ratio']:6.2f} ± {r['ratio_err']:.2f} "
                  f"{r['seed_rel'] * 100:6.2f} ± {r['seed_rel_err'] * 100:.2f} % {tail:>21}")
        out[name] = {str(k): v for k, v in res.items()}
    OUT.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return out


if __name__ == "__main__":
    main()
