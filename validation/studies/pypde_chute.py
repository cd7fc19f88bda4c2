"""py-pde as the client of the jitted closures: its transient chute against the FiPy solver.

Integrates the chute of docs/examples/pypde_chute.py (py-pde grid and BDF time stepping, a
numba right-hand side calling cohesive_rheology.jit) from rest to steady state, and compares
the velocity with :func:`cohesive_rheology.continuum.solve_chute` (FiPy) on the same mesh and
with the semi-analytic :func:`~cohesive_rheology.continuum.chute_quadrature`, for the Hertz
case of the continuum tests (hertz-vdw mu = 0.1, theta = 24 deg, depth 40 d, d = 1 mm,
rho_s = 2500 kg/m^3, k = 1e7 Pa) at several mesh sizes. Prints one table row per mesh.

Run: ``python validation/studies/pypde_chute.py [--cells 50 100 200]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

import cohesive_rheology as cr
from cohesive_rheology.continuum import chute_quadrature, solve_chute
from cohesive_rheology.provenance import code_version

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "pypde_chute.py"
KW = dict(theta_deg=24.0, depth=0.04, diameter=1e-3, density=2500.0, stiffness=1e7)


def load_example():
    spec = importlib.util.spec_from_file_location("pypde_chute", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    # registered by name so that numba's on-disk cache (cache=True) can find the module
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, nargs="+", default=[50, 100, 200])
    args = ap.parse_args(argv)
    ex = load_example()
    ps = cr.parameter_set("hertz-vdw", mu=0.1)
    print(f"hertz-vdw mu=0.1, theta 24 deg, depth 40 d; cohesive_rheology {code_version()}")
    print("| cells | FiPy s | py-pde s | max|u_pde - u_fipy|/max u | "
          "max|u_pde - u_quad|/max u | steady residual (py-pde) |")
    print("|---|---|---|---|---|---|")
    for n in args.cells:
        t0 = time.perf_counter()
        ref = solve_chute(ps, n_cells=n, **KW)
        t1 = time.perf_counter()
        z, u, info = ex.solve(ps, theta_deg=24.0, depth_d=40.0, g_hat=ref.info["g_hat"],
                              gamma_reg=ref.info["gamma_reg_hat"], n_cells=n)
        t2 = time.perf_counter()
        q = chute_quadrature(ps, n_out=n, **KW)
        scale = np.max(ref.u_hat)
        print(f"| {n} | {t1 - t0:.1f} | {t2 - t1:.1f} | "
              f"{np.max(np.abs(u - ref.u_hat)) / scale:.2e} | "
              f"{np.max(np.abs(u - q.u_hat)) / scale:.2e} | {info['steady_residual']:.1e} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
