"""Plane shear with shear banding (FiPy): Newton linearisation, steady banded state, modes.

Checks that can fail: the FiPy Newton update against a finite-difference Jacobian of the
discrete residual; uniform stress and the wall velocities at steady state; the equal-area
(Maxwell) stress selected by the gradient term; linear stability of what is returned; the mass
constraint of the fixed-mean-phi mode; the local volume fraction of the imposed-load mode; the
regularisation effect; mesh convergence of the gradient model (slow) and the mesh dependence of
the local model. Numbers: docs/validation/continuum.md.
"""

import dataclasses

import numpy as np
import pytest

pytest.importorskip("fipy")

import cohesive_rheology as cr  # noqa: E402
from cohesive_rheology import closures  # noqa: E402
from cohesive_rheology.continuum import (  # noqa: E402
    ConvergenceError,
    equal_area_bands,
    solve_plane_shear,
    solve_plane_shear_scaled,
)
from cohesive_rheology.continuum.plane_shear import (  # noqa: E402
    _discrete_residual,
    _Law,
    _NewtonFiPy,
    band_analysis,
    linear_growth_rate,
)

PS = cr.parameter_set("hertz-vdw", mu=0.1)
PS4 = dataclasses.replace(PS, alpha_4=0.1, name="hertz-vdw mu=0.1 alpha_4=0.1 (modified)")
# demonstration state (docs/validation/continuum.md): Bo* = 1e-5, p = 0.68 Bo*, U/H = 2e-4,
# H = 100 d
BAND = dict(gap_hat=100.0, gamma_mean=2e-4, bond=1e-5, p_hat=6.8e-6)


@pytest.fixture(scope="module")
def banded50():
    return solve_plane_shear_scaled(PS4, xi_d=2.0, n_cells=50, **BAND)


@pytest.mark.parametrize("xi", [0.0, 2.0])
def test_fipy_newton_update_is_the_exact_newton_step(xi):
    # the FiPy terms (diffusion + central convection + explicit divergence + 4th order) must
    # give delta = -J^{-1} r with J the finite-difference Jacobian of the numpy residual
    gm, n, h = 2e-4, 24, 100.0
    dx = h / n
    z = (np.arange(n) + 0.5) * dx
    law = _Law(PS4, 1e-5, gm, 2e-7, n, 6.8e-6, None, True)
    kxi2 = float(law(np.array([gm, gm])).tau[0]) / gm * xi ** 2
    g_old = gm * (1.0 + 0.6 * np.cos(np.pi * z / h))
    gk = g_old * (1.0 + 0.05 * np.sin(0.7 * z))
    dt = 20.0 / gm
    sysn = _NewtonFiPy(n, dx, kxi2, g_old)
    sysn.g.updateOld()
    delta = sysn.update(gk, law(gk), dt)

    def R(gv):
        return _discrete_residual(gv, g_old, dt, law(gv), dx, kxi2)

    J = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1e-6 * gk[j]
        J[:, j] = (R(gk + e) - R(gk - e)) / (2 * e[j])
    ref = np.linalg.solve(J, -R(gk))
    assert np.max(np.abs(delta - ref)) < 1e-6 * np.max(np.abs(ref))


def test_banded_steady_state_invariants(banded50):
    r = banded50
    gm, H = BAND["gamma_mean"], BAND["gap_hat"]
    assert r.info["steady_reason"] == "banded"
    # momentum balance at steady state: uniform S (relative spread below steady_tol)
    assert np.ptp(r.s_hat) / np.mean(r.s_hat) < 1e-8
    # walls: u = 0 at z = 0 (construction) and u = U at z = H (conservation of int gamma dz, to
    # the round-off of the linear solves summed over the ~1e3 implicit steps)
    assert r.info["u_top_hat"] == pytest.approx(gm * H, rel=1e-9)
    assert r.u_hat[0] == pytest.approx(0.5 * r.gamma_hat[0] * H / 50, rel=1e-12)
    # what is returned is linearly stable, while the homogeneous state it came from is not
    assert r.info["max_growth_rate"] < 0
    law = _Law(PS4, BAND["bond"], gm, 1e-3 * gm, 50, BAND["p_hat"], None, True)
    st = law(np.full(50, gm))
    kxi2 = r.info["K_hat"] * 4.0
    assert linear_growth_rate(st.dtau, st.phi, H / 50, kxi2) > 0
    # one interface, a (nearly) static and a flowing band; nothing outside the model's domain
    b = r.bands
    assert b["banded"] and b["n_interfaces"] == 1
    assert b["gamma_low"] < 0.01 * gm and b["gamma_high"] > 2.0 * gm
    assert not r.info["extended_beyond_domain_final"] and not r.info["reversed_final"]
    # imposed load: phi(z) is the local volume fraction at (p, gamma_e)
    ge = np.hypot(r.gamma_hat, 1e-3 * gm)
    phi = closures.volume_fraction(np.full(50, BAND["p_hat"]), ge, BAND["bond"], PS4)
    np.testing.assert_allclose(r.phi, phi, rtol=1e-6)


def test_gradient_model_selects_equal_area_stress(banded50):
    # S = tau_r - K xi^2 gamma'' uniform => int (tau_r - S) d gamma = 0 across an interface
    # between plateaus (Maxwell). The bands here are not full plateaus (interface ~ 1/3 of H),
    # so allow 1e-3; the static band sits on the regularised branch at tau_r(gamma_low) = S.
    ea = equal_area_bands(PS4, BAND["p_hat"], BAND["bond"], 1e-3 * BAND["gamma_mean"], 1.6e-3)
    assert np.mean(banded50.s_hat) == pytest.approx(ea["S"], rel=1e-3)
    assert banded50.bands["gamma_low"] == pytest.approx(ea["gamma_low"], rel=2e-2)


def test_large_fixed_step_damps_the_instability_and_is_refused():
    # implicit Euler with lambda dt >> 1 damps the growing mode: it "converges" to the unstable
    # homogeneous state. The linear stability check must refuse to return it as steady.
    with pytest.raises(ConvergenceError) as e:
        solve_plane_shear_scaled(PS4, xi_d=2.0, n_cells=32, fixed_dt_strain=1e6,
                                 max_steps=200, **BAND)
    assert "linearly unstable" in str(e.value)


def test_monotone_law_fixed_mean_phi_mass_constraint():
    # noncohesive, monotone at fixed p: homogeneous steady state; the pressure is the one at
    # which mean(phi) = phi_mean; for a homogeneous state that is closures.pressure(phi_mean)
    gm, phim = 1e-4, 0.58
    r = solve_plane_shear_scaled(PS, gap_hat=40.0, gamma_mean=gm, bond=0.0, phi_mean=phim,
                                 n_cells=20, perturbation=1e-2, steady_tol=1e-8)
    assert r.info["steady_reason"] == "homogeneous"
    assert np.mean(r.phi) == pytest.approx(phim, abs=1e-10)
    p_exp = float(closures.pressure(np.array([phim, phim]), np.array([gm, gm]), 0.0, PS)[0])
    assert r.p_hat == pytest.approx(p_exp, rel=1e-6)
    np.testing.assert_allclose(r.gamma_hat, gm, rtol=1e-6)


@pytest.mark.slow
def test_banded_fixed_mean_phi_keeps_mass_and_bands():
    # fixed mean phi: p(t) follows from the mass constraint while the bands form
    gm = 2e-4
    ref = solve_plane_shear_scaled(PS4, xi_d=2.0, n_cells=32, **BAND)
    phim = float(np.mean(ref.phi))
    r = solve_plane_shear_scaled(PS4, gap_hat=100.0, gamma_mean=gm, bond=1e-5, phi_mean=phim,
                                 xi_d=2.0, n_cells=32)
    assert r.info["steady_reason"] == "banded"
    assert np.mean(r.phi) == pytest.approx(phim, abs=1e-9)
    # same steady state as the imposed load that gives this mean phi
    assert r.p_hat == pytest.approx(BAND["p_hat"], rel=1e-4)
    assert np.mean(r.s_hat) == pytest.approx(np.mean(ref.s_hat), rel=1e-4)


def test_regularisation_effect_below_tolerance(banded50):
    # gamma_r = 1e-3 vs 5e-4 U/H: selected stress within 1e-4, flowing band width within 1 %
    # (the static band creeps at ~3 gamma_r: the lever rule moves the width by ~ gamma_low/gm)
    b = solve_plane_shear_scaled(PS4, xi_d=2.0, n_cells=50, regularization=5e-4, **BAND)
    a = banded50
    assert np.mean(b.s_hat) == pytest.approx(np.mean(a.s_hat), rel=1e-4)
    assert b.bands["width_high"] == pytest.approx(a.bands["width_high"], rel=1e-2)
    assert b.bands["gamma_high"] == pytest.approx(a.bands["gamma_high"], rel=1e-2)
    assert b.bands["gamma_low"] == pytest.approx(0.5 * a.bands["gamma_low"], rel=0.1)


def test_local_model_interface_follows_the_mesh():
    # xi = 0: the unstable branch is anti-diffusive down to the grid scale; the interfaces are
    # one cell wide whatever the mesh (10-90 % width ~ dz) and their number grows with N
    res = [solve_plane_shear_scaled(PS4, xi_d=0.0, n_cells=n, **BAND) for n in (16, 32)]
    for r in res:
        dz = BAND["gap_hat"] / r.info["n_cells"]
        assert r.bands["banded"]
        assert r.bands["interface_width"] <= 1.0 * dz + 1e-9
    assert res[1].bands["n_interfaces"] >= res[0].bands["n_interfaces"]


@pytest.mark.slow
def test_gradient_model_band_converges_under_refinement(banded50):
    # xi = 2 d, N = 50, 100, 200. Measured (docs/validation/continuum.md): flowing width 40.109,
    # 40.081, 40.080 d; max|u - u_800|/U 4.3e-4, 9.2e-5, 2.0e-5 (order ~2.2). Require: successive
    # width differences shrink at least 4x (second order), |w_200 - w_100| < 0.01 d, the velocity
    # profile converges at order >= 1.5 (against N = 200), S to 1e-5 between 100 and 200.
    rs = [banded50] + [solve_plane_shear_scaled(PS4, xi_d=2.0, n_cells=n, **BAND)
                       for n in (100, 200)]
    w = np.array([r.bands["width_high"] for r in rs])
    s = np.array([np.mean(r.s_hat) for r in rs])
    d1, d2 = abs(w[1] - w[0]), abs(w[2] - w[1])
    assert d2 < 0.25 * d1 and d2 < 0.01
    assert abs(s[2] / s[1] - 1.0) < 1e-5
    assert all(r.bands["n_interfaces"] == 1 for r in rs)
    H, U = BAND["gap_hat"], BAND["gamma_mean"] * BAND["gap_hat"]

    def faces(r):
        n = r.gamma_hat.size
        return np.linspace(0, H, n + 1), np.concatenate([[0.0], np.cumsum(r.gamma_hat * H / n)])

    zr, ur = faces(rs[2])
    e = [np.max(np.abs(np.interp(zr, *faces(r)) - ur)) / U for r in rs[:2]]
    # with N = 200 as the reference the N = 100 error is underestimated by ~(1 - 2^-p):
    # e50/e100 > 2^1.5 / (1 + ...) -- require 2^1.5 = 2.83
    assert e[0] / e[1] > 2.83, e


def test_band_analysis_of_a_step():
    z = (np.arange(100) + 0.5)
    g = np.where(z < 60, 0.0, 1.0)
    b = band_analysis(z, g, 1.0)
    assert b["width_high"] == pytest.approx(40.0) and b["n_interfaces"] == 1
    assert b["interface_width"] == pytest.approx(0.8)


def test_plane_shear_si_entry_point():
    # SI in, SI out: z from the lower wall, u(H) = U, pressure = the imposed normal stress
    d, rho, k = 1e-3, 2500.0, 1e7
    H, U = 0.04, 0.04 * 1e-4 * np.sqrt(k / rho) / d
    r = solve_plane_shear(PS, gap=H, wall_speed=U, diameter=d, density=rho, stiffness=k,
                          normal_stress=1e-4 * k, n_cells=20)
    assert r.z[0] == pytest.approx(0.5 * H / 20) and r.z[-1] < H
    assert r.velocity[-1] < U and r.velocity[0] > 0
    np.testing.assert_allclose(r.shear_rate, U / H, rtol=1e-6)
    np.testing.assert_allclose(r.pressure, 1e-4 * k)
    df = r.to_frame()
    assert {"z_m", "velocity_m_s", "phi", "pressure_Pa", "shear_rate_1_s"} <= set(df.columns)


@pytest.mark.parametrize("bad", [dict(xi_d=-1.0), dict(n_cells=4), dict(regularization=-1.0),
                                 dict(time_tol=0.0), dict(p_hat=None)])
def test_plane_shear_bad_input(bad):
    kw = {**BAND, "xi_d": 2.0, "n_cells": 20, **bad}
    with pytest.raises(ValueError):
        solve_plane_shear_scaled(PS4, **kw)


def test_cli_plane_shear(capsys):
    from cohesive_rheology.cli import main

    rc = main(["plane-shear", "--gap", "0.04", "--wall-speed", "0.0253", "--diameter", "1e-3",
               "--density", "2500", "--stiffness", "1e7", "--normal-stress", "1000",
               "--cells", "20", "--xi", "0"])
    out = capsys.readouterr().out
    assert rc == 0 and "homogeneous" in out


def test_regularisation_switch_off_monotone_law():
    # regularization=None: the closure at |gamma| itself; harmless where the layer flows
    kw = dict(gap_hat=40.0, gamma_mean=1e-4, bond=0.0, p_hat=1e-4, n_cells=16)
    a = solve_plane_shear_scaled(PS, regularization=None, **kw)
    b = solve_plane_shear_scaled(PS, regularization=1e-3, **kw)
    assert a.info["gamma_reg_hat"] is None
    assert np.mean(a.s_hat) == pytest.approx(np.mean(b.s_hat), rel=1e-6)   # O(gamma_r^2)


@pytest.mark.slow
def test_regularisation_switch_off_banding_is_reported():
    # without regularisation the static band has no steady rate > 0 (tau(0+) = yield > S):
    # its rate falls towards 0 and the run must fail with ConvergenceError, not return
    with pytest.raises(ConvergenceError) as e:
        solve_plane_shear_scaled(PS4, xi_d=2.0, n_cells=50, regularization=None, **BAND)
    assert "rate below the table" in str(e.value)


def test_plane_shear_si_fixed_mean_phi():
    # SI entry point, fixed mean volume fraction: pressure from the mass constraint, in Pa
    d, rho, k = 1e-3, 2500.0, 1e7
    rate = np.sqrt(k / rho) / d
    H = 0.04
    r = solve_plane_shear(PS, gap=H, wall_speed=1e-4 * rate * H, diameter=d, density=rho,
                          stiffness=k, phi_mean=0.58, n_cells=16)
    assert np.mean(r.phi) == pytest.approx(0.58, abs=1e-10)
    p_exp = float(closures.pressure(np.array([0.58, 0.58]), np.array([1e-4, 1e-4]), 0.0, PS)[0])
    np.testing.assert_allclose(r.pressure, p_exp * k, rtol=1e-6)


def test_plane_shear_refuses_a_state_beyond_the_domain():
    # a mean rate beyond the edge of the closure's domain at this load (the layer would dilate
    # below phi_a): refused before any work, naming what to change (was returned as
    # "homogeneous" with an absurd S/p)
    from cohesive_rheology.continuum import DomainError

    law = _Law(PS, 1e-5, 1e-4, 1e-7, 20, 1e-4, None, False)
    cap = law.rate_cap(1e-4)
    with pytest.raises(DomainError, match="wall speed"):
        solve_plane_shear_scaled(PS, gap_hat=40.0, gamma_mean=2.0 * cap, bond=1e-5, p_hat=1e-4,
                                 n_cells=20)
    # the CLI's example, Bo* = 1e3: beyond the closures' Bo* <= 1
    with pytest.raises(ValueError, match="bond"):
        solve_plane_shear(PS, gap=0.04, wall_speed=0.0253, diameter=1e-3, density=2500.0,
                          stiffness=1e7, bond=1e3, normal_stress=1000.0, n_cells=50)


def test_final_state_outside_the_domain_is_an_error():
    from cohesive_rheology.continuum import DomainError
    from cohesive_rheology.continuum.plane_shear import _check_final_domain

    law = _Law(PS, 1e-5, 1e-4, 1e-7, 20, 1e-4, None, False)
    cap = law.rate_cap(1e-4)
    g = np.full(20, 0.5 * cap)
    _check_final_domain(g, law, 1e-4, "banded")          # inside: no error
    g[3] = 1.01 * cap
    with pytest.raises(DomainError, match="edge of the closure's domain"):
        _check_final_domain(g, law, 1e-4, "banded")
    g[3] = -1e-9
    with pytest.raises(DomainError, match="backwards"):
        _check_final_domain(g, law, 1e-4, "banded")


@pytest.mark.parametrize("bad, name, exc", [
    (dict(xi_d=1e6), "xi_d", ValueError),
    (dict(bond=2.0), "bond", ValueError),
    (dict(gamma_mean=True), "gamma_mean", TypeError),
    (dict(n_cells=True), "n_cells", TypeError),
    (dict(p_hat="1e-4"), "p_hat", TypeError),
])
def test_plane_shear_refuses_bad_input_naming_it(bad, name, exc):
    with pytest.raises(exc, match=name):
        solve_plane_shear_scaled(PS4, **{**BAND, "n_cells": 20, **bad})


def test_bands_report_extremes_and_equal_area_plateaus(banded50):
    b = banded50.bands
    gm, H = BAND["gamma_mean"], BAND["gap_hat"]
    assert banded50.info["bands_expected"] and banded50.info["flow_curve_slope_at_mean"] < 0
    assert b["gamma_high_extreme"] == b["gamma_high"] == banded50.gamma_hat.max()
    assert b["width_high_profile"] == b["width_high"]
    ea = equal_area_bands(PS4, BAND["p_hat"], BAND["bond"], 1e-3 * gm, 1.6e-3)
    assert b["gamma_high_equal_area"] == pytest.approx(ea["gamma_high"], rel=1e-6)
    # lever rule: the plateaus carry the mean rate
    assert (b["gamma_low_equal_area"] * b["width_low_lever_rule"]
            + b["gamma_high_equal_area"] * b["width_high_lever_rule"]) == pytest.approx(gm * H)
    assert b["width_high_lever_rule"] + b["width_low_lever_rule"] == pytest.approx(H)


def test_monotone_flow_curve_expects_no_bands():
    r = solve_plane_shear_scaled(PS, gap_hat=40.0, gamma_mean=1e-4, bond=0.0, p_hat=1e-4,
                                 n_cells=16)
    assert r.info["bands_expected"] is False and r.info["steady_reason"] == "homogeneous"


@pytest.mark.parametrize("cmd", ["plane-shear", "chute"])
def test_cli_checks_the_csv_destination_before_solving(cmd, tmp_path, capsys, monkeypatch):
    # a --csv path in a missing folder is refused (exit 2, one line on stderr) before the solve
    import cohesive_rheology.continuum as cont
    from cohesive_rheology.cli import main

    def no_solve(*a, **k):
        raise AssertionError("solved before checking the destination")

    monkeypatch.setattr(cont, "solve_plane_shear", no_solve)
    monkeypatch.setattr(cont, "solve_chute", no_solve)
    common = ["--diameter", "1e-3", "--density", "2500", "--stiffness", "1e7", "--cells", "20",
              "--csv", str(tmp_path / "missing" / "out.csv")]
    extra = (["--gap", "0.04", "--wall-speed", "0.0253", "--normal-stress", "1000"]
             if cmd == "plane-shear" else ["--theta", "24", "--depth", "0.02"])
    rc = main([cmd, *extra, *common])
    assert rc == 2 and "does not exist" in capsys.readouterr().err
