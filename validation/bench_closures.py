"""Benchmark: pressure + stress_ratio on 1e6 points, against a straightforward numpy reference.

Run:  python validation/bench_closures.py [--n 1000000] [--repeat 7]

Prints evaluations per second (points for which both p and eta are computed, per second of wall
time, one core) of

* ``cohesive_rheology.pressure`` + ``cohesive_rheology.stress_ratio`` (public API, input
  validation on; the fused, cache-blocked evaluator),
* the same public API on its numpy path (``closures.USE_FAST = False``),
* a straightforward numpy implementation of Eqs. (10), (13)-(15), (19) written here,

and the ratios, best of ``--repeat`` runs. Target (issue 2): >= 2e7 points/s and not slower
than the reference. Also checks that the three agree.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import cohesive_rheology as cr
from cohesive_rheology import closures


def reference(phi, g, b, ps):
    """Straightforward numpy transcription of Eq. (10) and Eqs. (13)-(15), (19) (anchor)."""
    m = 2 * ps.eps / (ps.eps + ps.chi)
    n = ps.eps / (ps.eps + ps.chi)
    p_int = ps.alpha_int * g ** m
    p_coh2 = ps.alpha_coh2 * b ** n
    with np.errstate(divide="ignore", invalid="ignore"):
        p_qs = ps.alpha_qs * np.abs(phi - ps.phi_c) ** ps.eps
        p_inert = ps.alpha_inert * g ** 2 / np.abs(ps.phi_c - phi) ** ps.chi
        p_coh1 = ps.alpha_coh1 * b * np.abs(phi - ps.phi_a) / np.abs(ps.phi_c - phi)
        p = np.where(phi >= ps.phi_c, p_qs + p_int + p_coh2,
                     1.0 / (1.0 / (p_inert + p_coh1) + 1.0 / (p_int + p_coh2)))
        inert = g / np.sqrt(p)
        eta = (ps.eta_s + ps.alpha_1 / ((ps.I_0 / inert) ** ps.beta_1 + 1)
               - ps.alpha_2 / ((ps.gamma_hat_0 / g) ** ps.beta_2 + 1)
               + ps.alpha_3 * phi * b / p / (g / (ps.alpha_4 * np.sqrt(b)) + 1))
        eta = np.where(b > 0, eta, ps.eta_s + ps.alpha_1 / ((ps.I_0 / inert) ** ps.beta_1 + 1)
                       - ps.alpha_2 / ((ps.gamma_hat_0 / g) ** ps.beta_2 + 1))
    return p, eta


def best_time(f, repeat):
    f()  # warm-up (numba compile / cache load)
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return min(ts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    ps = cr.parameter_set("hertz-vdw", mu=0.1)
    rng = np.random.default_rng(0)
    n = args.n
    # a mixed workload: all four regimes, both sides of phi_c, half of the points cohesive
    phi = rng.uniform(0.50, 0.66, n)
    g = 10 ** rng.uniform(-6, -0.5, n)
    b = np.where(rng.random(n) < 0.5, 0.0, 10 ** rng.uniform(-7, -3, n))

    def api():
        return cr.pressure(phi, g, b, ps), cr.stress_ratio(phi, g, b, ps)

    def api_numpy():
        closures.USE_FAST = False
        try:
            return cr.pressure(phi, g, b, ps), cr.stress_ratio(phi, g, b, ps)
        finally:
            closures.USE_FAST = True

    def ref():
        return reference(phi, g, b, ps)

    (p1, e1), (p2, e2), (p3, e3) = api(), api_numpy(), ref()
    err = max(np.max(np.abs(p1 / p3 - 1)), np.max(np.abs(e1 / e3 - 1)),
              np.max(np.abs(p2 / p3 - 1)), np.max(np.abs(e2 / e3 - 1)))
    t_api = best_time(api, args.repeat)
    t_np = best_time(api_numpy, args.repeat)
    t_ref = best_time(ref, args.repeat)
    print(f"pressure + stress_ratio on {n:.0e} points (hertz-vdw, mu=0.1), best of "
          f"{args.repeat}, one process, OPENBLAS/OMP threads irrelevant (elementwise)")
    print(f"  cohesive_rheology API (fused blocks) : "
          f"{n / t_api:10.3e} points/s  ({t_api * 1e3:7.1f} ms)")
    print(f"  cohesive_rheology API (reference path): {n / t_np:10.3e} points/s  "
          f"({t_np * 1e3:7.1f} ms)")
    print(f"  numpy reference (anchor)            : {n / t_ref:10.3e} points/s  "
          f"({t_ref * 1e3:7.1f} ms)")
    print(f"  ratio API / reference = {t_ref / t_api:.2f}; reference path / reference = "
          f"{t_ref / t_np:.2f}; target >= 2e7 points/s: "
          f"{'met' if n / t_api >= 2e7 else 'NOT met'}")
    print(f"  max relative difference between the three: {err:.1e}")
    print(f"  (cpu count {os.cpu_count()}, load average {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main()
