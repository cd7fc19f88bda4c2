"""Tests of the closures against the paper's equations (Gu, Chialvo & Sundaresan 2014)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cohesive_rheology as cr
from cohesive_rheology import closures as C
from cohesive_rheology.closures import fused

HERTZ = cr.parameter_set("hertz-vdw", mu=0.1)
ROGNON_COMPLETE = dataclasses.replace(cr.parameter_set("hookean-rognon", mu=0.1),
                                      alpha_inert=0.13)  # test value: Table I's is illegible
HOOKE_COMPLETE = dataclasses.replace(cr.parameter_set("hookean-vdw", mu=0.3), alpha_inert=0.1,
                                     alpha_coh2=0.02)  # test values, see paper-notes


# ----------------------------------------------------------------------------- single equations

def test_eq7_quasistatic():
    # Eq. (7): alpha_QS |phi - phi_c|^eps; Table I mu = 0.5 has eps = 0.67
    ps = cr.parameter_set("hookean-vdw", mu=0.5)
    phi = 0.62
    expected = 0.20 * (0.62 - 0.587) ** 0.67
    assert C.p_quasistatic(phi, ps.phi_c, ps.eps, ps.alpha_qs) == pytest.approx(expected, rel=1e-14)


def test_eq8_intermediate_exponent_is_not_integer_division():
    # Eq. (8): exponent 2 eps / (eps + chi); a public C++ port computes 2/3 as 0.
    ps = HERTZ
    m = 2 * 1.56 / (1.56 + 1.43)
    g = 1e-3
    assert C.intermediate_exponent(ps.eps, ps.chi) == pytest.approx(m, rel=1e-15)
    assert C.p_intermediate(g, ps.eps, ps.chi, ps.alpha_int) == pytest.approx(0.15 * g ** m,
                                                                             rel=1e-14)
    # doubling the rate multiplies p_int by 2^m, with 0 < m < 2
    r = C.p_intermediate(2 * g, ps.eps, ps.chi, 1.0) / C.p_intermediate(g, ps.eps, ps.chi, 1.0)
    assert np.log2(r) == pytest.approx(m, rel=1e-12)


def test_eq9_inertial_bagnold_and_exponent():
    # Eq. (9): alpha_inert gamma^2 / |phi_c - phi|^chi (Bagnold: exactly quadratic in the rate)
    g = np.array([1e-4, 1e-3, 1e-2])
    p = C.p_inertial(0.55, g, 0.614, 2.08, 0.2)
    assert np.allclose(p / g ** 2, 0.2 / (0.614 - 0.55) ** 2.08, rtol=1e-14)
    # the exponent chi: ratio at two distances
    r = C.p_inertial(0.55, 1e-3, 0.614, 2.08, 1.0) / C.p_inertial(0.582, 1e-3, 0.614, 2.08, 1.0)
    assert np.log(r) / np.log(0.032 / 0.064) == pytest.approx(2.08, rel=1e-12)


def test_eq11_eq12_cohesive_terms():
    # Eq. (11): alpha_coh1 Bo* |phi - phi_a| / |phi_c - phi|; line of Fig. 9
    assert C.p_cohesive_1(0.55, 5e-5, 0.614, 0.45, 0.15) == pytest.approx(
        0.15 * 5e-5 * 0.10 / 0.064, rel=1e-13)
    # Eq. (12): exponent eps / (eps + chi)
    n = 1.0 / (1.0 + 2.08)
    assert C.cohesive_exponent(1.0, 2.08) == pytest.approx(n, rel=1e-15)
    assert C.p_cohesive_2(5e-5, 1.0, 2.08, 0.03) == pytest.approx(0.03 * 5e-5 ** n, rel=1e-13)


def test_eq14_eq15_stress_ratio_terms():
    # Eq. (14) at I = I_0: eta_s + alpha_1 / 2; Eq. (15) at gamma_0: alpha_2 / 2
    assert C.eta_hard(0.32, 0.268, 0.37, 0.32, 1.5) == pytest.approx(0.268 + 0.185, rel=1e-14)
    I = 0.05
    assert C.eta_hard(I, 0.268, 0.37, 0.32, 1.5) == pytest.approx(
        0.268 + 0.37 / ((0.32 / I) ** 1.5 + 1), rel=1e-13)
    assert C.eta_soft(0.1, 0.2, 0.1, 1.0) == pytest.approx(0.1, rel=1e-14)
    g = 3e-3
    assert C.eta_soft(g, 0.2, 0.1, 1.0) == pytest.approx(0.2 / ((0.1 / g) ** 1.0 + 1), rel=1e-13)
    # limits: eta_hard(0) = eta_s; eta_soft -> alpha_2 at large rate
    assert C.eta_hard(0.0, 0.268, 0.37, 0.32, 1.5) == 0.268
    assert C.eta_soft(1e12, 0.2, 0.1, 1.0) == pytest.approx(0.2, rel=1e-12)


def test_eq16_to_eq19_cohesive_stress_ratio():
    eta_star, phi, bond, p = 0.3, 0.58, 5e-5, 1e-4
    # Eq. (16)
    assert C.eta_mohr_coulomb(eta_star, 2e-5, p) == pytest.approx(0.5)
    # Eq. (17) with the paper's a = b = 1, Z_n = 3 (Fig. 13)
    assert C.cohesion_rumpf_corrected(5.0, eta_star, phi, bond) == pytest.approx(
        2.0 * eta_star * phi * bond / np.pi)
    # Eq. (18)
    assert C.eta_cohesive_rate_independent(eta_star, phi, bond, p, 0.23) == pytest.approx(
        eta_star + 0.23 * phi * bond / p)
    # Eq. (19): at gamma_hat = alpha_4 sqrt(Bo*) the correction is half of Eq. (18)
    gc = 0.1 * np.sqrt(bond)
    full = C.eta_cohesive_rate_independent(eta_star, phi, bond, p, 0.23) - eta_star
    half = C.eta_cohesive(eta_star, phi, gc, bond, p, 0.23, 0.1) - eta_star
    assert half == pytest.approx(full / 2, rel=1e-13)
    # Eq. (26): alpha_5 (phi - phi_a) replaces alpha_3
    r = C.eta_cohesive_rognon(eta_star, phi, gc, bond, p, 10.3, 0.50, 0.5) - eta_star
    w = 1 / (gc / (0.5 * np.sqrt(bond)) + 1)
    assert r == pytest.approx(10.3 * 0.08 * phi * bond / p * w, rel=1e-12)


# ----------------------------------------------------------------------------- the blend, Eq. (10)

def test_eq10_branches_against_direct_formula():
    ps = HERTZ
    g, b = 2e-3, 5e-5
    phi_lo, phi_hi = 0.57, 0.63
    p_inert = 0.13 * g ** 2 / (0.614 - phi_lo) ** 1.43
    p_coh1 = 0.15 * b * (phi_lo - 0.45) / (0.614 - phi_lo)
    p_int = 0.15 * g ** (2 * 1.56 / (1.56 + 1.43))
    p_coh2 = 0.006 * b ** (1.56 / (1.56 + 1.43))
    expected_lo = 1 / (1 / (p_inert + p_coh1) + 1 / (p_int + p_coh2))
    expected_hi = 0.19 * (phi_hi - 0.614) ** 1.56 + p_int + p_coh2
    assert cr.pressure(phi_lo, g, b, ps) == pytest.approx(expected_lo, rel=1e-13)
    assert cr.pressure(phi_hi, g, b, ps) == pytest.approx(expected_hi, rel=1e-13)


def test_eq6_is_bond_zero_limit():
    ps = HERTZ
    phi = np.linspace(0.5, 0.64, 29)
    g = 1e-3
    p_int = 0.15 * g ** (2 * 1.56 / 2.99)
    with np.errstate(divide="ignore"):
        p_inert = 0.13 * g ** 2 / np.abs(0.614 - phi) ** 1.43
    eq6 = np.where(phi >= 0.614, 0.19 * np.abs(phi - 0.614) ** 1.56 + p_int,
                   1 / (1 / p_inert + 1 / p_int))
    assert np.allclose(cr.pressure_noncohesive(phi, g, ps), eq6, rtol=1e-13)
    # and Bo* -> 0 approaches Eq. (6) continuously
    for bond in (1e-10, 1e-14):
        assert np.allclose(cr.pressure(phi, g, bond, ps), eq6, rtol=1e-3)
    assert np.allclose(cr.stress_ratio(phi, g, 1e-16, ps), cr.stress_ratio(phi, g, 0.0, ps),
                       rtol=1e-4)


@pytest.mark.parametrize("ps", [HERTZ, HOOKE_COMPLETE, ROGNON_COMPLETE])
@pytest.mark.parametrize("bond", [0.0, 5e-5, 1e-2])
def test_continuity_at_phi_c(ps, bond):
    g = np.logspace(-12, 0, 25)
    below = cr.pressure(ps.phi_c - 1e-12, g, bond, ps)
    at = cr.pressure(ps.phi_c, g, bond, ps)
    above = cr.pressure(ps.phi_c + 1e-12, g, bond, ps)
    assert np.all(np.isfinite(below)) and np.all(np.isfinite(above))
    assert np.allclose(below, at, rtol=1e-6) and np.allclose(above, at, rtol=1e-6)
    eb = cr.stress_ratio(ps.phi_c - 1e-12, g, bond, ps)
    ea = cr.stress_ratio(ps.phi_c + 1e-12, g, bond, ps)
    assert np.allclose(eb, ea, rtol=1e-5)


def test_edges_never_nan_large_mixed_array():
    rng = np.random.default_rng(0)
    n = 200_000
    for ps in (HERTZ, HOOKE_COMPLETE, ROGNON_COMPLETE):
        phi = np.concatenate([rng.uniform(1e-6, C.PHI_MAX - 1e-9, n // 2),
                              ps.phi_c + rng.choice([-1, 1], n // 4) * 10 ** rng.uniform(
                                  -12, -3, n // 4),
                              np.full(n // 4, ps.phi_c)])
        g = 10 ** rng.uniform(-12, 0, n)
        bond = np.where(rng.random(n) < 0.3, 0.0, 10 ** rng.uniform(-12, -2, n))
        for f in (cr.pressure, cr.stress_ratio, cr.shear_stress, cr.inertial_number):
            out = f(phi, g, bond, ps)
            assert out.shape == (n,)
            assert np.all(np.isfinite(out)), f.__name__
        assert np.all(cr.pressure(phi, g, bond, ps) > 0)


def test_zero_rate_pressure_is_static_limit():
    ps = HERTZ
    assert cr.pressure(0.63, 0.0, 0.0, ps) == pytest.approx(0.19 * 0.016 ** 1.56, rel=1e-13)
    assert cr.pressure(0.58, 0.0, 0.0, ps) == 0.0
    # cohesive static limit below phi_c: harmonic blend of p_coh1 and p_coh2
    b = 1e-4
    a, c = 0.15 * b * 0.13 / 0.034, 0.006 * b ** (1.56 / 2.99)
    assert cr.pressure(0.58, 0.0, b, ps) == pytest.approx(a * c / (a + c), rel=1e-12)


# ----------------------------------------------------------------------------- API behaviour

def test_scalars_give_floats_and_broadcasting():
    ps = HERTZ
    out = cr.pressure(0.6, 1e-3, 0.0, ps)
    assert type(out) is float
    assert type(cr.stress_ratio(0.6, 1e-3, 0.0, ps)) is float
    phi = np.linspace(0.55, 0.63, 5)[:, None]
    g = np.logspace(-4, -1, 4)[None, :]
    assert cr.pressure(phi, g, 0.0, ps).shape == (5, 4)
    assert cr.stress_ratio(phi, g, np.zeros((5, 1)), ps).shape == (5, 4)
    assert cr.regime(phi, g, 1e-5, ps).shape == (5, 4)


def test_float32_computed_in_float64():
    ps = HERTZ
    phi32 = np.float32(0.6)
    out = cr.pressure(np.array([phi32]), np.array([1e-3], dtype=np.float32), 0.0, ps)
    assert out.dtype == np.float64
    assert out[0] == pytest.approx(cr.pressure(float(phi32), float(np.float32(1e-3)), 0.0, ps),
                                   rel=1e-15)


@pytest.mark.parametrize("kw,match", [
    (dict(phi=0.0), "phi"), (dict(phi=0.75), "phi"), (dict(phi=np.nan), "phi"),
    (dict(gamma_hat=-1e-3), "gamma_hat"), (dict(bond=-1e-5), "bond"),
    (dict(gamma_hat=np.nan), "gamma_hat"), (dict(bond=np.inf), "bond"),
])
def test_bad_input_raises_naming_input(kw, match):
    args = dict(phi=0.6, gamma_hat=1e-3, bond=0.0) | kw
    with pytest.raises(ValueError, match=match):
        cr.pressure(args["phi"], args["gamma_hat"], args["bond"], HERTZ)
    with pytest.raises(ValueError, match=match):
        cr.stress_ratio(args["phi"], args["gamma_hat"], args["bond"], HERTZ)


def test_bad_input_message_counts_and_range():
    with pytest.raises(ValueError, match=r"phi: 2 of 4 entries .*0 < phi < 0.74048"):
        cr.pressure([0.5, 0.8, -0.1, 0.6], 1e-3, 0.0, HERTZ)
    with pytest.raises(ValueError, match="gamma_hat: 1 of 2 entries"):
        cr.stress_ratio(0.6, [1e-3, 1e-120], 0.0, HERTZ)  # below GAMMA_HAT_MIN, not at rest


def test_check_false_skips_validation():
    # no error raised; result for out-of-domain input is the formula's
    out = cr.pressure(np.array([0.6]), np.array([1e-3]), np.array([0.0]), HERTZ, check=False)
    assert np.isfinite(out).all()


def test_missing_parameter_names_value_and_how():
    ps = cr.parameter_set("hookean-vdw", mu=0.3).published()  # Table I as printed
    with pytest.raises(cr.MissingParameterError, match="alpha_inert.*Eq. \\(9\\).*not legible"):
        cr.pressure(0.58, 1e-3, 0.0, ps)
    with pytest.raises(cr.MissingParameterError, match="alpha_coh2"):
        cr.pressure(0.63, 1e-3, 1e-5, ps)
    # what the set does have works: quasistatic + intermediate above phi_c without cohesion
    assert cr.pressure(0.63, 1e-3, 0.0, ps) == pytest.approx(
        0.36 * 0.034 ** 0.92 + 0.13 * 1e-3 ** (2 * 0.92 / (0.92 + 2.09)), rel=1e-13)
    with pytest.raises(cr.MissingParameterError, match="phi_c"):
        cr.pressure(0.63, 1e-3, 0.0, cr.parameter_set("hertz-vdw", mu=0.3))


# ----------------------------------------------------------------------------- physics

def test_regime_map_corners():
    ps = HERTZ
    assert cr.regime(0.63, 1e-7, 0.0, ps) == cr.Regime.QUASISTATIC
    assert cr.regime(0.55, 1e-4, 0.0, ps) == cr.Regime.INERTIAL
    assert cr.regime(0.60, 0.3, 0.0, ps) == cr.Regime.INTERMEDIATE
    assert cr.regime(0.55, 1e-6, 5e-5, ps) == cr.Regime.COHESIVE
    assert cr.regime(0.55, 1e-1, 5e-5, ps) != cr.Regime.COHESIVE
    assert isinstance(cr.regime([0.55], [1e-6], 5e-5, ps)[0], str)


def test_cohesive_regime_rate_independent_and_linear_in_bond():
    # Fig. 9: p ~ Bo* in the cohesive regime (away from phi_c)
    ps = HERTZ
    g = 1e-7
    # (the harmonic blend with p_coh,2 bends it slightly; p_coh,1 << p_coh,2 at phi = 0.52)
    p1 = cr.pressure(0.52, g, 1e-6, ps)
    p2 = cr.pressure(0.52, g, 2e-6, ps)
    assert p2 / p1 == pytest.approx(2.0, rel=0.05)
    assert cr.pressure(0.52, 2 * g, 1e-6, ps) == pytest.approx(p1, rel=1e-3)


def test_inertial_number_definition():
    ps = HERTZ
    p = cr.pressure(0.58, 1e-3, 1e-5, ps)
    assert cr.inertial_number(0.58, 1e-3, 1e-5, ps) == pytest.approx(1e-3 / np.sqrt(p))
    tau = cr.shear_stress(0.58, 1e-3, 1e-5, ps)
    assert tau == pytest.approx(cr.stress_ratio(0.58, 1e-3, 1e-5, ps) * p)


def test_stress_ratio_yield_value_quasistatic():
    # Eqs. (13)-(15): at low rate above phi_c, eta -> eta_s (Table I: 0.268 for mu = 0.1)
    assert cr.stress_ratio(0.63, 1e-9, 0.0, HERTZ) == pytest.approx(0.268, abs=1e-4)


@pytest.mark.parametrize("ps", [HERTZ, HOOKE_COMPLETE, ROGNON_COMPLETE])
def test_volume_fraction_inverts_pressure(ps):
    phi = np.concatenate([np.linspace(max(ps.phi_a, 0.5) + 0.01, 0.66, 40),
                          [ps.phi_c, ps.phi_c - 1e-9, ps.phi_c + 1e-9]])
    for g in (1e-5, 1e-3, 1e-1):
        for b in (0.0, 5e-5):
            p = cr.pressure(phi, g, b, ps)
            back = cr.volume_fraction(p, g, b, ps)
            assert np.allclose(back, phi, atol=1e-9), (g, b)
    assert cr.volume_fraction(cr.pressure(0.6, 1e-3, 0.0, ps), 1e-3, 0.0, ps) == pytest.approx(
        0.6, abs=1e-12)


def test_volume_fraction_unreachable_pressure():
    with pytest.raises(ValueError, match="no volume fraction"):
        cr.volume_fraction(1e-30, 1e-3, 1e-4, HERTZ)  # below p at phi_a
    with pytest.raises(ValueError, match="p_hat"):
        cr.volume_fraction(-1.0, 1e-3, 0.0, HERTZ)


# ----------------------------------------------------------------------------- derivatives

def _fd(f, x, h):
    return (f(x + h) - f(x - h)) / (2 * h)


@pytest.mark.parametrize("ps", [HERTZ, HOOKE_COMPLETE, ROGNON_COMPLETE])
@pytest.mark.parametrize("bond", [0.0, 5e-5])
def test_derivatives_match_finite_differences(ps, bond):
    phi = np.array([0.52, 0.56, 0.59, ps.phi_c - 2e-3, ps.phi_c + 2e-3, 0.64])
    g = np.array([3e-5, 1e-4, 1e-3, 1e-2, 3e-2, 0.2])
    d = cr.pressure_derivatives(phi, g, bond, ps)
    s = cr.stress_derivatives(phi, g, bond, ps)
    h = 1e-7
    assert np.allclose(d.dp_dphi, _fd(lambda x: cr.pressure(x, g, bond, ps), phi, h), rtol=1e-6)
    assert np.allclose(d.dp_dgamma, _fd(lambda x: cr.pressure(phi, x, bond, ps), g, 1e-6 * g),
                       rtol=1e-6)
    assert np.allclose(s.deta_dphi, _fd(lambda x: cr.stress_ratio(x, g, bond, ps), phi, h),
                       rtol=1e-6, atol=1e-9)
    assert np.allclose(s.deta_dgamma, _fd(lambda x: cr.stress_ratio(phi, x, bond, ps), g,
                                          1e-6 * g), rtol=1e-6)
    assert np.allclose(s.dtau_dphi, _fd(lambda x: cr.shear_stress(x, g, bond, ps), phi, h),
                       rtol=1e-6)
    assert np.allclose(s.dtau_dgamma, _fd(lambda x: cr.shear_stress(phi, x, bond, ps), g,
                                          1e-6 * g), rtol=1e-6)
    assert np.allclose(d.p, cr.pressure(phi, g, bond, ps), rtol=1e-14)
    assert np.allclose(s.eta, cr.stress_ratio(phi, g, bond, ps), rtol=1e-14)


def test_derivative_at_phi_c_one_sided():
    ps = HOOKE_COMPLETE  # eps = 0.92 < 1: right derivative infinite at phi_c
    d = cr.pressure_derivatives(ps.phi_c, 1e-3, 0.0, ps)
    assert d.dp_dphi == np.inf
    d2 = cr.pressure_derivatives(HERTZ.phi_c, 1e-3, 0.0, HERTZ)  # eps = 1.56: zero
    assert d2.dp_dphi == 0.0


@pytest.mark.parametrize("ps", [HERTZ, HOOKE_COMPLETE, ROGNON_COMPLETE])
def test_domain_corners_finite_on_both_paths(ps):
    """The corners of the accepted domain give finite values (fast and reference path)."""
    phi = np.array([1e-3, 0.3, ps.phi_a, ps.phi_c, ps.phi_c - 1e-16, ps.phi_c + 1e-16, 0.7404])
    for g in (C.GAMMA_HAT_MIN, 1e-12, 1.0, C.GAMMA_HAT_MAX):
        for b in (0.0, 1e-300, 1e-12, C.BOND_MAX):
            for f in (cr.pressure, cr.stress_ratio, cr.shear_stress, cr.inertial_number):
                fast = f(phi, g, b, ps)
                fused.USE_FAST = False
                try:
                    ref = f(phi, g, b, ps)
                finally:
                    fused.USE_FAST = True
                assert np.all(np.isfinite(fast)) and np.all(np.isfinite(ref)), (f.__name__, g, b)
                assert np.allclose(fast, ref, rtol=1e-10), (f.__name__, g, b)
            off = phi[phi != ps.phi_c]
            for f in (cr.pressure_derivatives, cr.stress_derivatives):
                assert all(np.all(np.isfinite(x)) for x in f(off, g, b, ps)), (f.__name__, g, b)
        assert np.all(np.isfinite(cr.pressure(phi, 0.0, C.BOND_MAX, ps)))


def test_rate_and_bond_upper_bounds():
    with pytest.raises(ValueError, match=r"gamma_hat: 1 of 1 .*<= 100"):
        cr.pressure(0.6, 150.0, 0.0, HERTZ)
    with pytest.raises(ValueError, match=r"bond: .*<= 1"):
        cr.stress_ratio(0.6, 1e-3, 2.0, HERTZ)
    with pytest.raises(ValueError, match=r"1e-100 <= gamma_hat"):
        cr.stress_ratio(0.6, 1e-120, 0.0, HERTZ)
    assert cr.pressure(0.6, 1e-120, 0.0, HERTZ) >= 0.0  # the pressure has a static limit
