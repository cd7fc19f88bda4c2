"""A third-party solver as the client of the jitted closures: py-pde against the FiPy solver.

docs/examples/pypde_chute.py integrates the transient chute from rest with py-pde (implicit BDF
time stepping of scipy, through py-pde's solver), its right-hand side a numba loop calling
cohesive_rheology.jit. Its steady state must agree with cohesive_rheology.continuum.solve_chute
(FiPy) to 1e-3 in velocity on the same case (the continuum tests' Hertz case, theta = 24 deg,
depth 40 d), and satisfy the local balance of a steady chute, tau / p = tan(theta) at every face.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pde")
pytest.importorskip("fipy")

import cohesive_rheology as cr  # noqa: E402
from cohesive_rheology import jit  # noqa: E402
from cohesive_rheology.continuum import solve_chute  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "pypde_chute.py"
KW = dict(theta_deg=24.0, depth=0.04, diameter=1e-3, density=2500.0, stiffness=1e7)


def _example():
    spec = importlib.util.spec_from_file_location("pypde_chute", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    # registered by name so that numba's on-disk cache (cache=True) can find the module
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_pypde_chute_agrees_with_fipy():
    ex = _example()
    ps = cr.parameter_set("hertz-vdw", mu=0.1)
    ref = solve_chute(ps, n_cells=60, **KW)
    g_hat, g_reg = ref.info["g_hat"], ref.info["gamma_reg_hat"]
    z, u, info = ex.solve(ps, theta_deg=24.0, depth_d=40.0, g_hat=g_hat, gamma_reg=g_reg,
                          n_cells=60)
    np.testing.assert_allclose(z, ref.z_hat, rtol=1e-12)
    assert info["steady_residual"] < 1e-6
    assert np.max(np.abs(u - ref.u_hat)) / np.max(ref.u_hat) < 1e-3
    # steady chute: tau / p = tan(theta) at every face below the surface
    gf, pf, tau, _ = ex.face_state(u, z[1] - z[0], g_hat * math.cos(math.radians(24.0)), 0.0,
                                   g_reg, jit.pack(ps))
    np.testing.assert_allclose(tau[:-1] / pf[:-1], math.tan(math.radians(24.0)), rtol=1e-5)
