"""Continuum solvers: verification against exact / semi-analytic solutions
(docs/validation/continuum.md)."""

import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip("fipy")

import cohesive_rheology as cr  # noqa: E402
from cohesive_rheology.continuum import (  # noqa: E402
    ConvergenceError, NoSteadyStateError, chute_quadrature, flow_curve, solve_chute,
    solve_plane_shear, solve_plane_shear_scaled,
)
from cohesive_rheology.continuum._local import TabulatedLaw, local_state, tau_at_pressure  # noqa
from cohesive_rheology.continuum.chute_reference import (  # noqa: E402
    bagnold_parameter_set, bagnold_velocity, yield_plug_depth,
)

PS = cr.parameter_set("hertz-vdw", mu=0.1)
BAG = bagnold_parameter_set(PS)
# d = 1 mm glass-like beads, Hertz k = 1e7 Pa: g_hat = 2.45e-6
KW = dict(theta_deg=24.0, depth=0.04, diameter=1e-3, density=2500.0, stiffness=1e7)


def test_local_tangent_matches_finite_difference():
    # d tau / d gamma at fixed p from the closures' analytic derivatives (Eqs. 10, 13-15, 25)
    for bond, p in [(0.0, 6.8e-6), (1e-5, 1e-4)]:
        g = np.geomspace(1e-6, 1e-3, 5)
        st = local_state(np.full(5, p), g, bond, PS, 1e-9)
        h = 1e-6 * g
        fd = (tau_at_pressure(p, g + h, bond, PS, 1e-9) - tau_at_pressure(p, g - h, bond, PS,
                                                                          1e-9)) / (2 * h)
        np.testing.assert_allclose(st.dtau, fd, rtol=1e-5)


def test_bagnold_profile_exact_and_second_order_ish():
    # pure inertial closure: u ~ H^1.5 - (H - z)^1.5 exactly (bagnold_velocity)
    errs = []
    for n in (25, 50, 100):
        r = solve_chute(BAG, n_cells=n, **KW)
        ex = bagnold_velocity(BAG, 24.0, 40.0, r.info["g_hat"], r.z_hat)
        errs.append(np.max(np.abs(r.u_hat - ex)) / np.max(ex))
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # gamma ~ sqrt(H - z) is singular at the free surface: the midpoint integration of gamma
    # converges as dx^1.5 there (dx^2 elsewhere); require at least 1.4 and accuracy 1e-4 at 100
    assert np.all(order > 1.4), order
    assert errs[-1] < 1e-4


def test_blended_closure_matches_quadrature():
    # the full hertz-vdw closure (p_int blended in, softness) against its own quadrature
    r = solve_chute(PS, n_cells=100, **KW)
    q = chute_quadrature(PS, n_out=100, **KW)
    np.testing.assert_allclose(r.z_hat, q.z_hat)
    assert np.max(np.abs(r.u_hat - q.u_hat)) / np.max(q.u_hat) < 1e-4
    # steady state: tau / p = tan(theta) (checked through the stress ratio of the final state)
    eta = cr.stress_ratio(r.phi, np.abs(r.gamma_hat), 0.0, PS)
    assert np.allclose(eta[:-5], math.tan(math.radians(24.0)), rtol=2e-3)


def test_cohesive_plug_grows_linearly_with_bond():
    # Eq. (25) with W -> 1 in the plug: depth = alpha_3 Bo* / (g cos(theta) (tan(theta) - eta_s))
    # (phi is not exactly uniform in the plug and the 1 % shear-rate threshold sits slightly
    # below the yield surface: 15 % tolerance)
    depths = []
    for bond in (2e-6, 4e-6):
        r = solve_chute(PS, bond=bond, n_cells=200, **{**KW, "theta_deg": 20.0})
        depths.append(r.plug_depth() / 1e-3)
        pred = yield_plug_depth(PS, 20.0, r.info["g_hat"], bond)
        assert depths[-1] == pytest.approx(pred, rel=0.15)
    assert depths[1] / depths[0] == pytest.approx(2.0, rel=0.15)


def test_no_steady_state_reported():
    with pytest.raises(NoSteadyStateError) as e:
        solve_chute(BAG, n_cells=20, **{**KW, "theta_deg": 30.0})   # tan > eta_s + alpha_1
    assert e.value.reason == "accelerating"
    with pytest.raises(NoSteadyStateError) as e:
        solve_chute(PS, n_cells=20, **{**KW, "theta_deg": 14.0})    # tan < eta_s
    assert e.value.reason == "no_flow"


@pytest.mark.parametrize("bad", [dict(theta_deg=95.0), dict(depth=-1.0), dict(n_cells=2),
                                 dict(bond=-1.0), dict(diameter=0.0)])
def test_chute_bad_input(bad):
    with pytest.raises(ValueError):
        solve_chute(PS, **{**KW, **bad})


def test_result_frame_and_plot():
    pytest.importorskip("pandas")
    pytest.importorskip("matplotlib")
    import matplotlib
    matplotlib.use("Agg")
    r = solve_chute(PS, n_cells=40, **KW)
    df = r.to_frame()
    assert {"z_m", "velocity_m_s", "phi", "pressure_Pa", "shear_rate_1_s"} <= set(df.columns)
    assert r.z[0] > 0 and r.z[-1] < 0.04 and np.all(np.diff(r.velocity) > 0)
    assert r.plot() is not None


def test_hertz_flow_curve_fixed_phi_is_monotone():
    # finding reported in docs/validation/continuum.md: with alpha_4 = 3 (Sec. VI) tau(gamma) at
    # fixed phi is monotone (the cohesive decay sets in where inertial stresses already dominate)
    g = np.geomspace(1e-8, 1e-2, 400)
    for phi in (0.50, 0.55, 0.60):
        tau, _ = flow_curve(PS, g, 1e-5, phi=phi)
        assert np.all(np.diff(tau) > 0)


def test_fixed_pressure_flow_curve_decreases_with_table_I_alpha4():
    ps = dataclasses.replace(PS, alpha_4=0.1)
    g = np.geomspace(1e-8, 1.9e-3, 300)
    tau, _ = flow_curve(ps, g, 1e-5, p_hat=6.8e-6)
    assert np.nanmin(tau) < 0.95 * tau[0] and tau[-1] > np.nanmin(tau)


def test_tabulated_law_accuracy():
    ps = dataclasses.replace(PS, alpha_4=0.1)
    P, b, gr = 6.8e-6, 1e-5, 2e-6
    t = TabulatedLaw(P, b, ps, gr, gr, 1.7e-3)
    g = np.geomspace(3e-6, 1.6e-3, 57)
    np.testing.assert_allclose(t.state(g).tau, tau_at_pressure(P, g, b, ps, gr), rtol=1e-8)


def test_plane_shear_monotone_law_gives_linear_couette():
    # noncohesive, intermediate/inertial: monotone at fixed p -> perturbation decays, linear u
    r = solve_plane_shear_scaled(PS, gap_hat=40.0, gamma_mean=1e-4, bond=0.0, p_hat=1e-4,
                                 n_cells=20, perturbation=1e-2, steady_tol=1e-7)
    assert r.info["steady_reason"] == "homogeneous"
    np.testing.assert_allclose(r.gamma_hat, 1e-4, rtol=1e-5)
    # wall condition: int gamma dz = U exactly (conservation of the finite-volume scheme)
    assert r.info["u_top_hat"] == pytest.approx(1e-4 * 40.0, rel=1e-10)


def test_plane_shear_si_and_bad_input():
    with pytest.raises(ValueError):
        solve_plane_shear_scaled(PS, gap_hat=40.0, gamma_mean=1e-4, bond=0.0)
    with pytest.raises(ValueError):
        solve_plane_shear(PS, gap=-1.0, wall_speed=1.0, diameter=1e-3, density=2500.0,
                          stiffness=1e7, normal_stress=100.0)


def test_plane_shear_nonconvergence_raises():
    ps = dataclasses.replace(PS, alpha_4=0.1)
    with pytest.raises(ConvergenceError) as e:
        solve_plane_shear_scaled(ps, gap_hat=100.0, gamma_mean=2e-4, bond=1e-5, p_hat=6.8e-6,
                                 xi_d=2.0, n_cells=50, max_strain=5.0, regularization=1e-2)
    assert "gamma_hat" in e.value.state


def test_regularisation_harmless_in_cohesive_chute():
    # plug creep ~ gamma_r: changing gamma_r by 3x moves u by < 1e-4 (docs/validation/continuum.md)
    kw = {**KW, "theta_deg": 20.0}
    a = solve_chute(PS, bond=4e-6, n_cells=100, regularization=1e-6, **kw)
    b = solve_chute(PS, bond=4e-6, n_cells=100, regularization=3e-6, **kw)
    assert np.max(np.abs(a.u_hat - b.u_hat)) / a.u_hat.max() < 1e-4
    assert a.plug_depth() == pytest.approx(b.plug_depth(), rel=1e-3)
