"""Property-based tests (hypothesis) of the blended closures."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import given, settings, strategies as st

import cohesive_rheology as cr

SETS = [
    cr.parameter_set("hertz-vdw", mu=0.1),
    dataclasses.replace(cr.parameter_set("hookean-vdw", mu=0.1), alpha_inert=0.12,
                        alpha_coh2=0.03),
    dataclasses.replace(cr.parameter_set("hookean-vdw", mu=0.5), alpha_inert=0.12,
                        alpha_coh2=0.03),
    dataclasses.replace(cr.parameter_set("hookean-rognon", mu=0.1), alpha_inert=0.12),
]

ps_st = st.sampled_from(SETS)
phi_st = st.floats(0.46, 0.70)
log_g = st.floats(-12, 0)
log_b = st.one_of(st.just(None), st.floats(-12, -2))


def _bond(lb):
    return 0.0 if lb is None else 10.0 ** lb


@settings(max_examples=300, deadline=None)
@given(ps_st, phi_st, log_g, log_b)
def test_positive_and_finite(ps, phi, lg, lb):
    b = _bond(lb)
    p = cr.pressure(phi, 10 ** lg, b, ps)
    eta = cr.stress_ratio(phi, 10 ** lg, b, ps)
    assert np.isfinite(p) and p > 0
    assert np.isfinite(eta)
    if ps.cohesion == "vdw" or phi > ps.phi_a:
        assert eta > 0


@settings(max_examples=300, deadline=None)
@given(ps_st, phi_st, log_g, st.floats(0.01, 2.0), log_b)
def test_pressure_monotone_in_rate(ps, phi, lg, dlg, lb):
    b = _bond(lb)
    p1 = cr.pressure(phi, 10 ** lg, b, ps)
    p2 = cr.pressure(phi, 10 ** min(lg + dlg, 1.0), b, ps)
    assert p2 >= p1 * (1 - 1e-13)


@settings(max_examples=300, deadline=None)
@given(ps_st, phi_st, log_g, st.floats(-12, -2), st.floats(0.01, 2.0))
def test_pressure_monotone_in_bond(ps, phi, lg, lb, dlb):
    g = 10 ** lg
    assert cr.pressure(phi, g, 10 ** (lb + dlb), ps) >= cr.pressure(phi, g, 10 ** lb, ps) * (
        1 - 1e-13)
    assert cr.pressure(phi, g, 10 ** lb, ps) >= cr.pressure(phi, g, 0.0, ps) * (1 - 1e-13)


@settings(max_examples=300, deadline=None)
@given(ps_st, log_g, log_b, st.floats(-12, -4))
def test_continuity_at_phi_c(ps, lg, lb, ldphi):
    """p(phi_c +- d) -> p(phi_c) with the analytic bounds of Eq. (10).

    Above: p(phi_c + d) - p(phi_c) = alpha_QS d^eps exactly. Below: with a = p_inert + p_coh1 and
    b = p_int + p_coh2 = p(phi_c), b - ab/(a+b) = b^2/(a+b) <= b^2/a, and a ~ d^-chi diverges.
    """
    from cohesive_rheology import closures as C

    g, b, d = 10 ** lg, _bond(lb), 10 ** ldphi
    at = cr.pressure(ps.phi_c, g, b, ps)
    hi = cr.pressure(ps.phi_c + d, g, b, ps)
    lo = cr.pressure(ps.phi_c - d, g, b, ps)
    up_bound = ps.alpha_qs * ((ps.phi_c + d) - ps.phi_c) ** ps.eps  # d as represented
    assert abs((hi - at) - up_bound) <= 1e-9 * up_bound + 1e-14 * at
    a = C.p_inertial(ps.phi_c - d, g, ps.phi_c, ps.chi, ps.alpha_inert)
    if b > 0:
        a = a + C.p_cohesive_1(ps.phi_c - d, b, ps.phi_c, ps.phi_a, ps.alpha_coh1)
    assert -1e-14 * at <= at - lo <= at * at / a * (1 + 1e-6) + 1e-14 * at
    # and the gap closes as d shrinks
    assert abs(cr.pressure(ps.phi_c - d / 100, g, b, ps) - at) <= abs(lo - at) + 1e-14 * at


def _fd_ok(analytic, f, x, h):
    """Central difference with a Richardson step; tolerance 1e-6 relative plus round-off."""
    f1 = (f(x + h) - f(x - h)) / (2 * h)
    f2 = (f(x + h / 2) - f(x - h / 2)) / h
    fd = (4 * f2 - f1) / 3
    roundoff = 1e-14 * abs(f(x)) / h
    return abs(analytic - fd) <= 1e-6 * abs(fd) + 10 * roundoff


@settings(max_examples=300, deadline=None)
@given(ps_st, st.floats(0.47, 0.70), st.floats(-6, 0), log_b)
def test_derivatives_equal_finite_differences(ps, phi, lg, lb):
    g, b = 10 ** lg, _bond(lb)
    h = 1e-6
    # keep the finite-difference stencil off the kinks at phi_c and phi_a
    if abs(phi - ps.phi_c) < 50 * h or abs(phi - ps.phi_a) < 50 * h:
        return
    d = cr.pressure_derivatives(phi, g, b, ps)
    s = cr.stress_derivatives(phi, g, b, ps)
    assert _fd_ok(d.dp_dphi, lambda x: cr.pressure(x, g, b, ps), phi, h)
    assert _fd_ok(d.dp_dgamma, lambda x: cr.pressure(phi, x, b, ps), g, 1e-4 * g)
    assert _fd_ok(s.deta_dphi, lambda x: cr.stress_ratio(x, g, b, ps), phi, h)
    assert _fd_ok(s.deta_dgamma, lambda x: cr.stress_ratio(phi, x, b, ps), g, 1e-4 * g)
    assert _fd_ok(s.dtau_dphi, lambda x: cr.shear_stress(x, g, b, ps), phi, h)
    assert _fd_ok(s.dtau_dgamma, lambda x: cr.shear_stress(phi, x, b, ps), g, 1e-4 * g)
