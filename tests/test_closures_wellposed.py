"""well_posedness: flow-curve slope at fixed p, nu = d ln eta / d ln I and Barker et al.'s (2015)
criterion of the incompressible mu(I) rheology."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cohesive_rheology as cr
from cohesive_rheology.closures.stability import barker_discriminant

HERTZ = cr.parameter_set("hertz-vdw", mu=0.1)
HOOKE = cr.parameter_set("hookean-vdw", mu=0.1)
ROGNON = dataclasses.replace(cr.parameter_set("hookean-rognon", mu=0.1), alpha_inert=0.13)


def test_pure_bagnold_law_has_the_analytic_nu():
    # eta = eta_hard(I) only (no softness, no yield ratio, no cohesion): eta = a1 x / (c + x),
    # x = I^beta_1, c = I_0^beta_1, so nu = I eta'/eta = beta_1 c / (c + x) for every state
    ps = dataclasses.replace(HERTZ, alpha_2=0.0, eta_s=0.0, beta_1=1.5)
    phi = np.array([0.52, 0.56, 0.60, 0.62, 0.64])
    g = np.array([1e-5, 1e-3, 1e-2, 1e-4, 0.1])
    inert = cr.inertial_number(phi, g, 0.0, ps)
    w = cr.well_posedness(phi, g, 0.0, ps)
    c = ps.I_0 ** 1.5
    assert np.allclose(w.nu, 1.5 * c / (c + inert ** 1.5), rtol=1e-12)
    # at I = I_0 exactly nu = beta_1 / 2: one state in the inertial regime tuned to it
    p_target = (1e-2 / ps.I_0) ** 2
    phi0 = cr.volume_fraction(p_target, 1e-2, 0.0, ps)
    assert cr.well_posedness(phi0, 1e-2, 0.0, ps).nu == pytest.approx(0.75, rel=1e-9)


def test_bagnold_friction_law_nu_with_yield_ratio():
    # with eta_s > 0: nu = I eta_hard'(I) / eta_hard(I) (Eq. 14), the classic mu(I) form
    ps = dataclasses.replace(HERTZ, alpha_2=0.0)
    phi, g = 0.58, np.logspace(-5, -1, 9)
    inert = cr.inertial_number(phi, g, 0.0, ps)
    h = cr.eta_hard(inert, ps.eta_s, ps.alpha_1, ps.I_0, ps.beta_1)
    dh = ps.alpha_1 * ps.I_0 / (ps.I_0 + inert) ** 2            # beta_1 = 1
    w = cr.well_posedness(phi, g, 0.0, ps)
    assert np.allclose(w.nu, inert * dh / h, rtol=1e-12)
    assert np.allclose(w.discriminant, 4 * w.nu ** 2 - 4 * w.nu + h ** 2 * (1 - w.nu / 2) ** 2,
                       rtol=1e-12)


def _tau_at_fixed_p(p, g, bond, ps):
    phi = cr.volume_fraction(p, g, bond, ps)
    return cr.shear_stress(phi, g, bond, ps)


@pytest.mark.parametrize("ps", [HERTZ, HOOKE, ROGNON])
@pytest.mark.parametrize("bond", [0.0, 5e-6, 5e-5])
def test_slope_and_nu_match_finite_differences_at_fixed_pressure(ps, bond):
    phi = np.array([0.54, 0.58, ps.phi_c - 5e-3, ps.phi_c + 5e-3, 0.63])
    g = np.array([1e-5, 3e-4, 1e-3, 1e-2, 3e-3])
    if ps is HOOKE:   # no alpha_inert / alpha_coh2 below phi_c in the paper set without a fit
        ps = dataclasses.replace(ps, alpha_inert=ps.alpha_inert or 0.016,
                                 alpha_coh2=ps.alpha_coh2 or 0.014)
    p = cr.pressure(phi, g, bond, ps)
    w = cr.well_posedness(phi, g, bond, ps)
    h = 1e-5 * g
    fd = (_tau_at_fixed_p(p, g + h, bond, ps) - _tau_at_fixed_p(p, g - h, bond, ps)) / (2 * h)
    assert np.allclose(w.slope, fd, rtol=2e-5, atol=1e-14)
    eta = cr.stress_ratio(phi, g, bond, ps)
    assert np.allclose(w.nu, g * fd / (p * eta), rtol=2e-5, atol=1e-10)
    assert np.allclose(w.eta, eta, rtol=1e-12)


def test_falling_flow_curve_has_negative_slope_and_is_ill_posed():
    # The Hookean mu = 0.1 set (beta_1 = 1.5, alpha_4 = 0.1): with cohesion the stress at fixed
    # p first falls with the rate (the cohesive term of Eq. 19 dies at gamma ~ alpha_4 sqrt(Bo*))
    # and then rises (Eq. 14): a non-monotone flow curve
    ps = HOOKE
    bond = 5e-5
    p = cr.pressure(0.61, 1e-6, bond, ps)
    g = np.logspace(-7, -2, 51)
    phi = cr.volume_fraction(p, g, bond, ps)
    tau = cr.shear_stress(phi, g, bond, ps)
    w = cr.well_posedness(phi, g, bond, ps)
    falling = np.diff(tau) < 0
    assert falling.any() and (~falling).any()
    mid = 0.5 * (w.slope[1:] + w.slope[:-1])
    assert np.all(np.sign(mid[np.abs(np.diff(tau)) > 1e-3 * tau[1:]]) ==
                  np.sign(np.diff(tau)[np.abs(np.diff(tau)) > 1e-3 * tau[1:]]))
    neg = w.slope < 0
    assert neg.any() and np.all(w.nu[neg] < 0) and np.all(w.ill_posed[neg])


def test_barker_discriminant_is_the_high_wavenumber_stability_bound():
    """Independent check of the closed form: the growth rate of a high-wavenumber perturbation of
    the 2-D incompressible mu(I) equations is -(k^2 mu p / (2|D|)) B(theta), with
    B = 1 + (nu - 1) s^2 / (1 - A c), A = mu (1 - nu/2), (c, s) = (cos, sin) of twice the angle
    between the wave vector and the principal strain-rate axes; the law is ill-posed where some
    direction has B < 0 (Barker et al. 2015, Sec. 4)."""
    rng = np.random.default_rng(3)
    mu = rng.uniform(0.05, 1.0, 4000)
    nu = rng.uniform(-0.2, 0.6, 4000)
    c = np.linspace(-1, 1, 20001)[:, None]
    A = mu * (1 - nu / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        B = 1 + (nu - 1) * (1 - c ** 2) / (1 - A * c)
    B = np.where(1 - A * c > 0, B, np.inf)
    unstable = np.min(B, axis=0) < 0
    disc = barker_discriminant(mu, nu)
    clear = np.abs(disc) > 1e-6        # away from the boundary, where the grid in c decides
    assert np.array_equal(unstable[clear], disc[clear] > 0)
    assert barker_discriminant(0.4, 0.0) == pytest.approx(0.16)   # Coulomb: mu^2 > 0


def test_rest_and_quasistatic_states_are_ill_posed_like_coulomb_friction():
    w = cr.well_posedness([0.62, 0.63], 0.0, 0.0, HERTZ)
    assert np.all(w.nu == 0.0) and np.all(w.ill_posed)
    assert np.allclose(w.discriminant, w.eta ** 2)
    assert cr.well_posedness(0.63, 1e-9, 0.0, HERTZ).ill_posed
    assert not cr.well_posedness(0.58, 1e-2, 0.0, HERTZ).ill_posed


def test_shapes_and_types():
    w = cr.well_posedness(np.linspace(0.55, 0.63, 5)[:, None], np.logspace(-5, -1, 4), 1e-5,
                          HERTZ)
    assert all(np.shape(x) == (5, 4) for x in w)
    assert w.ill_posed.dtype == bool
    s = cr.well_posedness(0.58, 1e-3, 0.0, HERTZ)
    assert type(s.nu) is float and type(s.ill_posed) is bool


def test_figure_script_runs(tmp_path, monkeypatch):
    """Smoke test of validation/figures/fig_well_posedness.py on its coarse grid."""
    pytest.importorskip("matplotlib")
    import runpy
    import sys
    from pathlib import Path

    script = (Path(__file__).resolve().parents[1] / "validation" / "figures"
              / "fig_well_posedness.py")
    out = tmp_path / "wp.png"
    monkeypatch.setattr(sys, "argv", [str(script), "--fast", "--out", str(out)])
    runpy.run_path(str(script), run_name="__main__")
    assert out.stat().st_size > 10_000
