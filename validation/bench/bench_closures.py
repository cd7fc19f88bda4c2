"""Benchmark: pressure + stress_ratio on 1e6 points, against a straightforward numpy reference and,
optionally, against another version of the closures in the same process.

Run:  python validation/bench/bench_closures.py [--n 1000000] [--repeat 7] [--base PATH]

Prints evaluations per second (points for which both p and eta are computed, per second of wall
time, one core) of

* ``cohesive_rheology.pressure`` + ``cohesive_rheology.stress_ratio`` (public API, input
  validation on; the fused, cache-blocked evaluator),
* the same public API on its reference path (``closures.fused.USE_FAST = False``),
* a straightforward numpy implementation of Eqs. (10), (13)-(15), (19) written here,
* with ``--base PATH``: the public functions of another version of the closures, loaded from
  ``PATH`` (a ``closures.py`` module or a ``closures/`` package folder of that version, e.g. of
  a ``git worktree add /tmp/base <commit>``) into this process under another name, on the same
  points, its timings interleaved with ours,

and the ratios, best of ``--repeat`` runs. Also checks that all of them agree.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path

import numpy as np

import cohesive_rheology as cr
from cohesive_rheology.closures import fused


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


def load_base(path: str):
    """Another version's closures (module file or package folder) as ``cohesive_rheology._base``.

    It is loaded inside this package so that its relative imports (``..parameters``) resolve.
    """
    target = Path(path)
    if target.is_dir():
        spec = importlib.util.spec_from_file_location(
            "cohesive_rheology._base", target / "__init__.py",
            submodule_search_locations=[str(target)])
    else:
        spec = importlib.util.spec_from_file_location("cohesive_rheology._base", target)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--base", default=None, help="closures.py (or closures/) of another version")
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
        fused.USE_FAST = False
        try:
            return cr.pressure(phi, g, b, ps), cr.stress_ratio(phi, g, b, ps)
        finally:
            fused.USE_FAST = True

    def ref():
        return reference(phi, g, b, ps)

    cases = {"cohesive_rheology API (fused blocks)": api,
             "cohesive_rheology API (reference path)": api_numpy,
             "numpy reference (anchor)": ref}
    if args.base:
        base = load_base(args.base)
        cases["base version API (--base)"] = lambda: (base.pressure(phi, g, b, ps),
                                                      base.stress_ratio(phi, g, b, ps))
    results = {k: f() for k, f in cases.items()}  # warm-up and agreement
    p3, e3 = results["numpy reference (anchor)"]
    err = max(max(np.max(np.abs(p / p3 - 1)), np.max(np.abs(e / e3 - 1)))
              for p, e in results.values())
    best = {k: np.inf for k in cases}
    for _ in range(args.repeat):  # interleaved, so that load changes hit every case alike
        for k, f in cases.items():
            t = time.perf_counter()
            f()
            best[k] = min(best[k], time.perf_counter() - t)
    print(f"pressure + stress_ratio on {n:.0e} points (hertz-vdw, mu=0.1), best of "
          f"{args.repeat} interleaved runs, one process")
    for k, t in best.items():
        print(f"  {k:40s}: {n / t:10.3e} points/s  ({t * 1e3:7.1f} ms)")
    t_api = best["cohesive_rheology API (fused blocks)"]
    print(f"  ratio API / anchor = {best['numpy reference (anchor)'] / t_api:.3f}")
    if args.base:
        print(f"  ratio API / base version = {best['base version API (--base)'] / t_api:.3f} "
              "(> 1: this version is faster)")
    print(f"  max relative difference between them: {err:.1e}")
    print(f"  (cpu count {os.cpu_count()}, load average {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main()
