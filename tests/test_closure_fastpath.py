"""The fused, cache-blocked evaluator gives the per-equation reference composition's results."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cohesive_rheology as cr
from cohesive_rheology import closures as C
from cohesive_rheology.closures import fused


SETS = [
    cr.parameter_set("hertz-vdw", mu=0.1),
    dataclasses.replace(cr.parameter_set("hookean-vdw", mu=0.5), alpha_inert=0.12,
                        alpha_coh2=0.03),
    dataclasses.replace(cr.parameter_set("hookean-rognon", mu=0.1), alpha_inert=0.12),
]


def _numpy(f, *args):
    fused.USE_FAST = False
    try:
        return f(*args)
    finally:
        fused.USE_FAST = True


@pytest.mark.parametrize("ps", SETS)
def test_fast_matches_reference(ps):
    rng = np.random.default_rng(1)
    n = 20_000  # > the block size: several blocks
    phi = np.concatenate([rng.uniform(0.3, 0.70, n - 3), [ps.phi_c, ps.phi_c - 1e-12,
                                                           ps.phi_c + 1e-12]])
    g = 10 ** rng.uniform(-12, 0, n)
    b = np.where(rng.random(n) < 0.3, 0.0, 10 ** rng.uniform(-12, -2, n))
    for f in (cr.pressure, cr.stress_ratio, cr.shear_stress, cr.inertial_number):
        fast = f(phi, g, b, ps)
        ref = _numpy(f, phi, g, b, ps)
        assert np.allclose(fast, ref, rtol=1e-12, atol=0), f.__name__
    # zero rate (pressure only) and broadcasting shapes
    assert np.allclose(cr.pressure(phi, 0.0, b, ps), _numpy(cr.pressure, phi, 0.0, b, ps),
                       rtol=1e-12)
    P, G = phi[:50, None], g[None, :40]
    assert np.allclose(cr.stress_ratio(P, G, 1e-5, ps), _numpy(cr.stress_ratio, P, G, 1e-5, ps),
                       rtol=1e-12)
    assert cr.stress_ratio(P, G, 1e-5, ps).shape == (50, 40)


def test_fast_validation_same_errors():
    ps = SETS[0]
    with pytest.raises(ValueError, match="phi: 1 of 3"):
        cr.pressure([0.5, 0.9, 0.6], 1e-3, 0.0, ps)
    with pytest.raises(ValueError, match="gamma_hat"):
        cr.stress_ratio([0.5, 0.6], [1e-3, 1e-200], 0.0, ps)
    with pytest.raises(ValueError, match="bond"):
        cr.pressure(0.5, 1e-3, np.nan, ps)
    assert type(cr.pressure(0.6, 1e-3, 0.0, ps)) is float
    assert cr.pressure(np.array([]), 1e-3, 0.0, ps).shape == (0,)


def test_missing_constants_fall_back_and_raise():
    ps = cr.parameter_set("hookean-vdw", mu=0.5).published()  # Table I as printed
    with pytest.raises(cr.MissingParameterError, match="alpha_inert"):
        cr.pressure(0.58, 1e-3, 0.0, ps)
    assert cr.pressure(0.63, 1e-3, 0.0, ps) > 0
