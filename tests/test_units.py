"""SI <-> scaled conversions and Bond numbers (Sec. II and III of the paper)."""

from __future__ import annotations

import numpy as np
import pytest

import cohesive_rheology as cr
from cohesive_rheology import units as U

D, RHO, K_HOOKE, K_HERTZ = 1e-4, 2500.0, 1e3, 1e9  # m, kg/m^3, N/m, Pa


def test_gamma_hat_definitions():
    # Sec. III: gamma_hat = gdot d / sqrt(k / (rho_s d)) (Hookean); Sec. II: Hertz uses k/rho_s
    gdot = 50.0
    assert U.gamma_hat_from_rate(gdot, D, RHO, K_HOOKE, "hookean") == pytest.approx(
        gdot * D / np.sqrt(K_HOOKE / (RHO * D)), rel=1e-14)
    assert U.gamma_hat_from_rate(gdot, D, RHO, K_HERTZ, "hertz") == pytest.approx(
        gdot * D / np.sqrt(K_HERTZ / RHO), rel=1e-14)
    g = U.gamma_hat_from_rate(np.array([1.0, 10.0]), D, RHO, K_HOOKE)
    assert np.allclose(U.rate_from_gamma_hat(g, D, RHO, K_HOOKE), [1.0, 10.0], rtol=1e-14)


def test_stress_scales():
    assert U.stress_scale(D, K_HOOKE, "hookean") == pytest.approx(K_HOOKE / D)
    assert U.stress_scale(D, K_HERTZ, "hertz") == K_HERTZ
    assert U.pressure_to_si(U.pressure_to_scaled(123.0, D, K_HOOKE), D, K_HOOKE) == pytest.approx(
        123.0)


def test_bond_numbers():
    a = 1e-19  # J
    theta = 4e-5
    assert U.bond_from_hamaker(a, D, K_HOOKE, "hookean") == pytest.approx(
        a / (24 * K_HOOKE * theta ** 2 * D ** 2), rel=1e-14)
    assert U.bond_from_hamaker(a, D, K_HERTZ, "hertz") == pytest.approx(
        a / (24 * K_HERTZ * theta ** 2 * D ** 3), rel=1e-14)
    assert U.hamaker_from_bond(U.bond_from_hamaker(a, D, K_HOOKE), D, K_HOOKE) == pytest.approx(a)
    # Rognon: Bo* = N_A / (k d)
    assert U.bond_from_rognon(2e-3, D, K_HOOKE) == pytest.approx(2e-3 / (K_HOOKE * D))
    assert U.rognon_force_from_bond(U.bond_from_rognon(2e-3, D, K_HOOKE), D,
                                    K_HOOKE) == pytest.approx(2e-3)


def test_si_closures_are_scaled_closures():
    ps = cr.parameter_set("hertz-vdw", 0.1)
    gdot = 30.0
    g = U.gamma_hat_from_rate(gdot, D, RHO, K_HERTZ, "hertz")
    p_si = U.pressure_si(0.6, gdot, 5e-5, ps, d=D, rho_s=RHO, k=K_HERTZ)
    assert p_si == pytest.approx(cr.pressure(0.6, g, 5e-5, ps) * K_HERTZ, rel=1e-13)
    assert U.stress_ratio_si(0.6, gdot, 5e-5, ps, d=D, rho_s=RHO, k=K_HERTZ) == pytest.approx(
        cr.stress_ratio(0.6, g, 5e-5, ps), rel=1e-13)
    assert U.shear_stress_si(0.6, gdot, 5e-5, ps, d=D, rho_s=RHO, k=K_HERTZ) == pytest.approx(
        cr.shear_stress(0.6, g, 5e-5, ps) * K_HERTZ, rel=1e-13)


def test_inertial_regime_pressure_independent_of_stiffness():
    # paper-notes: p_inert = alpha_inert rho_s d^2 gdot^2 / |phi_c - phi|^chi, no k
    ps = cr.parameter_set("hertz-vdw", 0.1)
    from cohesive_rheology.closures import p_inertial
    gdot = 5.0
    vals = []
    for k in (1e8, 1e10):
        g = U.gamma_hat_from_rate(gdot, D, RHO, k, "hertz")
        vals.append(p_inertial(0.55, g, ps.phi_c, ps.chi, ps.alpha_inert) * k)
    assert vals[0] == pytest.approx(vals[1], rel=1e-12)
    assert vals[0] == pytest.approx(0.13 * RHO * D ** 2 * gdot ** 2 / 0.064 ** 1.43, rel=1e-12)


@pytest.mark.parametrize("kw", [dict(d=0.0), dict(d=-1.0), dict(rho_s=np.nan), dict(k=-5.0)])
def test_bad_dimensional_input(kw):
    args = dict(d=D, rho_s=RHO, k=K_HOOKE) | kw
    with pytest.raises(ValueError, match=next(iter(kw))):
        U.gamma_hat_from_rate(1.0, args["d"], args["rho_s"], args["k"])
    with pytest.raises(ValueError, match="contact"):
        U.stress_scale(D, K_HOOKE, "linear")
