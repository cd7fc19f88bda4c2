"""Speed of the closures as a CFD code calls them: p + eta on 1e6 mixed points, one core.

Compares, in one process and one run (ratios to the first row):

* numpy vectorized: ``cr.pressure`` + ``cr.stress_ratio`` on the arrays (validating, the default);
* numpy scalar calls in a Python loop, on a subsample (the per-cell cost of a naive CFD loop);
* a numba loop calling ``jit.pressure_stress_ratio`` (and ``jit.pressure`` + ``jit.stress_ratio``);
* a C loop (gcc -O2) calling ``cr_pressure_stress_ratio`` of the header (inlined);
* a Fortran loop (gfortran -O2) calling ``cr_pressure_stress_ratio`` through its bind(C)
  interface (the non-inline wrapper of cohesive_rheology_ext.c).

Points: the mixed sample of tests/test_kernels_equivalence.py (every regime, a third without
cohesion, 20 % within 1e-10 of phi_c), hookean-vdw mu = 0.1. Each timing is the best of
``--repeat`` runs; the C and Fortran loops run through ctypes on the whole arrays (one call, so
the call overhead is negligible). Prints a table and the load average (the numbers are only as
quiet as the machine).

Run: ``python validation/bench/bench_kernels.py [--n 1000000] [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

import cohesive_rheology as cr
from cohesive_rheology import jit
from cohesive_rheology.provenance import code_version

C_LOOP = r"""
#include "cohesive_rheology.h"
void bench_c(int n, const double *phi, const double *g, const double *b, const cr_params *P,
             double *p, double *eta);
void bench_c(int n, const double *phi, const double *g, const double *b, const cr_params *P,
             double *p, double *eta)
{
    int i;
    for (i = 0; i < n; ++i) cr_pressure_stress_ratio(phi[i], g[i], b[i], P, p + i, eta + i);
}
"""

F_LOOP = """
subroutine bench_f(n, phi, g, b, params, p, eta) bind(C, name="bench_f")
  use, intrinsic :: iso_c_binding, only: c_int
  use cohesive_rheology
  implicit none
  integer(c_int), value :: n
  real(c_double), intent(in) :: phi(n), g(n), b(n)
  type(cr_params), intent(in) :: params
  real(c_double), intent(out) :: p(n), eta(n)
  integer :: i
  do i = 1, n
     call cr_pressure_stress_ratio(phi(i), g(i), b(i), params, p(i), eta(i))
  end do
end subroutine bench_f
"""


@numba.njit(cache=True)
def _numba_fused(phi, g, b, P, p, eta):
    for i in range(phi.size):
        p[i], eta[i] = jit.pressure_stress_ratio(phi[i], g[i], b[i], P)


@numba.njit(cache=True)
def _numba_separate(phi, g, b, P, p, eta):
    for i in range(phi.size):
        p[i] = jit.pressure(phi[i], g[i], b[i], P)
        eta[i] = jit.stress_ratio(phi[i], g[i], b[i], P)


def points(ps, n, seed=1):
    """The mixed sample: every regime, a third noncohesive, 20 % within 1e-10 of phi_c."""
    rng = np.random.default_rng(seed)
    bond = np.where(rng.random(n) < 0.35, 0.0, 10.0 ** rng.uniform(-8.0, -4.0, n))
    g = 10.0 ** rng.uniform(-7.0, -0.3, n)
    lo = np.where(bond > 0.0, ps.phi_a + 0.01, 0.40)
    phi = lo + (0.70 - lo) * rng.random(n)
    near = rng.random(n) < 0.2
    phi[near] = ps.phi_c + rng.uniform(-1e-10, 1e-10, int(near.sum()))
    return phi, g, bond


def best(fn, repeat):
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return min(t)


def _ptr(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def compile_loops(d: Path):
    inc = cr.get_include()
    libs = {}
    if shutil.which("gcc"):
        (d / "bc.c").write_text(C_LOOP)
        subprocess.run(["gcc", "-std=c99", "-O2", "-fPIC", "-shared", f"-I{inc}", "bc.c", "-o",
                        "libbc.so", "-lm"], cwd=d, check=True)
        libs["C"] = ctypes.CDLL(str(d / "libbc.so")).bench_c
    if shutil.which("gcc") and shutil.which("gfortran"):
        (d / "bf.f90").write_text(F_LOOP)
        for cmd in (["gcc", "-O2", "-fPIC", "-c", f"-I{inc}", f"{inc}/cohesive_rheology_ext.c",
                     "-o", "ext.o"],
                    ["gfortran", "-O2", "-fPIC", "-c", f"{inc}/cohesive_rheology.f90", "-o",
                     "m.o"],
                    ["gfortran", "-O2", "-fPIC", "-c", "bf.f90", "-o", "bf.o"],
                    ["gfortran", "-shared", "m.o", "bf.o", "ext.o", "-o", "libbf.so", "-lm"]):
            subprocess.run(cmd, cwd=d, check=True)
        libs["Fortran"] = ctypes.CDLL(str(d / "libbf.so")).bench_f
    return libs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="points (default 1e6)")
    ap.add_argument("--n-loop", type=int, default=20_000,
                    help="subsample of the Python loop of scalar calls (default 2e4)")
    ap.add_argument("--repeat", type=int, default=5, help="best of (default 5)")
    args = ap.parse_args(argv)

    ps = cr.parameter_set("hookean-vdw", mu=0.1)
    P = jit.pack(ps)
    phi, g, b = points(ps, args.n)
    n = args.n
    p_ref = cr.pressure(phi, g, b, ps)
    e_ref = cr.stress_ratio(phi, g, b, ps)
    rows = []

    def vec():
        cr.pressure(phi, g, b, ps)
        cr.stress_ratio(phi, g, b, ps)

    rows.append(("numpy vectorized (cr.pressure + cr.stress_ratio)", best(vec, args.repeat) / n))

    def vec_nocheck():
        cr.pressure(phi, g, b, ps, check=False)
        cr.stress_ratio(phi, g, b, ps, check=False)

    rows.append(("numpy vectorized, check=False", best(vec_nocheck, args.repeat) / n))

    m = min(args.n_loop, n)
    sub = [(float(x), float(y), float(z)) for x, y, z in zip(phi[:m], g[:m], b[:m])]

    def loop():
        for x, y, z in sub:
            cr.pressure(x, y, z, ps)
            cr.stress_ratio(x, y, z, ps)

    rows.append((f"numpy scalar calls in a Python loop ({m} points)",
                 best(loop, max(1, args.repeat // 2)) / m))

    p = np.empty(n)
    eta = np.empty(n)
    for name, fn in (("numba loop, jit.pressure_stress_ratio", _numba_fused),
                     ("numba loop, jit.pressure + jit.stress_ratio", _numba_separate)):
        fn(phi[:10], g[:10], b[:10], P, p[:10], eta[:10])    # compile (or load the cache)
        rows.append((name, best(lambda fn=fn: fn(phi, g, b, P, p, eta), args.repeat) / n))
        assert np.allclose(p, p_ref, rtol=1e-12) and np.allclose(eta, e_ref, rtol=1e-12)

    with tempfile.TemporaryDirectory() as tmp:
        libs = compile_loops(Path(tmp))
        for name, label in (("C", "C loop (gcc -O2), cr_pressure_stress_ratio inlined"),
                            ("Fortran", "Fortran loop (gfortran -O2), bind(C) wrapper")):
            if name not in libs:
                rows.append((label + ": compiler missing", float("nan")))
                continue
            fn = libs[name]
            fn.restype = None
            args_c = (ctypes.c_int(n), _ptr(phi), _ptr(g), _ptr(b), _ptr(P), _ptr(p), _ptr(eta))
            rows.append((label, best(lambda fn=fn, a=args_c: fn(*a), args.repeat) / n))
            assert np.allclose(p, p_ref, rtol=1e-12) and np.allclose(eta, e_ref, rtol=1e-12)

    base = rows[0][1]
    print(f"p + eta per point, {n} mixed points (hookean-vdw mu=0.1), best of {args.repeat}; "
          f"cohesive_rheology {code_version()}, numba {numba.__version__}, numpy "
          f"{np.__version__}, {platform.processor() or platform.machine()}, load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
    print(f"| {'method':58s} | {'ns/point':>9s} | {'points/s':>9s} | {'x numpy vec':>11s} |")
    print(f"|{'-' * 60}|{'-' * 11}|{'-' * 11}|{'-' * 13}|")
    for name, t in rows:
        print(f"| {name:58s} | {t * 1e9:9.1f} | {1.0 / t:9.3g} | {base / t:11.3g} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
