"""Parameter sets: values against the paper's Table I and Sec. VI, errors, docs table."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import cohesive_rheology as cr
from cohesive_rheology.parameters import parameter_table_markdown


@pytest.mark.parametrize("mu,phi_c,chi,eps,a_qs,a_int,a_coh1,eta_s,a3", [
    # Table I, as transcribed (paper-notes.md)
    (0.1, 0.614, 2.08, 1.00, 0.36, 0.15, 0.15, 0.268, 0.23),
    (0.3, 0.596, 2.09, 0.92, 0.36, 0.13, 0.32, 0.357, 0.23),
    (0.5, 0.587, 2.14, 0.67, 0.20, 0.10, 0.26, 0.382, 0.15),
])
def test_table_I(mu, phi_c, chi, eps, a_qs, a_int, a_coh1, eta_s, a3):
    ps = cr.parameter_set("hookean-vdw", mu)
    assert (ps.phi_c, ps.chi, ps.eps, ps.alpha_qs, ps.alpha_int, ps.alpha_coh1, ps.eta_s,
            ps.alpha_3) == (phi_c, chi, eps, a_qs, a_int, a_coh1, eta_s, a3)
    # mu-independent constants of Table I
    assert (ps.phi_a, ps.I_0, ps.alpha_1, ps.beta_1, ps.gamma_hat_0, ps.alpha_2, ps.beta_2,
            ps.alpha_4) == (0.45, 0.32, 0.37, 1.5, 0.1, 0.2, 1.0, 0.1)
    assert ps.uncertainties["phi_c"] == 0.001
    # the two illegible values are never guessed: fitted from the project's DEM
    # (data/fits/hookean-vdw-mu<mu>-rows.csv, Table I completed), and missing in the paper's set
    for name in ("alpha_inert", "alpha_coh2"):
        assert ps.sources[name].startswith("fitted: data/dem/")
        assert ps.uncertainties[name] > 0
        assert getattr(ps.published(), name) is None
    assert ps.complete


def test_hertz_section_VI():
    ps = cr.parameter_set("hertz-vdw", 0.1)
    assert ps.complete
    assert (ps.chi, ps.eps, ps.alpha_qs, ps.alpha_int, ps.alpha_inert, ps.alpha_coh2) == (
        1.43, 1.56, 0.19, 0.15, 0.13, 0.006)
    assert (ps.alpha_1, ps.alpha_2, ps.beta_1, ps.alpha_4) == (0.27, 0.23, 1.0, 3.0)
    assert ps.contact == "hertz" and ps.pressure_scale == "k"
    assert cr.parameter_set("hertz-vdw", 0.3).eps == 1.21
    assert cr.parameter_set("hertz-vdw", 0.5).eps == 1.10
    assert not cr.parameter_set("hertz-vdw", 0.5).complete


def test_rognon_section_VI():
    ps = cr.parameter_set("hookean-rognon", 0.1)
    assert (ps.phi_a, ps.alpha_coh1, ps.alpha_coh2, ps.alpha_5, ps.alpha_4) == (
        0.50, 1.2, 0.03, 10.3, 0.5)
    # Sec. VI B keeps Table I's (illegible) alpha_inert: filled from the Hookean DEM fit
    assert ps.alpha_inert == cr.parameter_set("hookean-vdw", 0.1).alpha_inert
    assert ps.sources["alpha_inert"].startswith("fitted:")
    assert ps.complete


def test_unknown_names_list_what_exists():
    with pytest.raises(ValueError, match="hookean-vdw.*hertz-vdw.*hookean-rognon"):
        cr.parameter_set("hooke-vdw")
    with pytest.raises(ValueError, match="0.1, 0.3, 0.5"):
        cr.parameter_set("hookean-vdw", mu=0.2)


def test_fitted_rows_match_fit_file():
    import csv
    root = Path(__file__).resolve().parents[1]
    for mu in (0.1, 0.3, 0.5):
        rows = list(csv.DictReader(open(root / "data" / "fits" / f"hookean-vdw-mu{mu:g}-rows.csv")))
        ps = cr.parameter_set("hookean-vdw", mu)
        assert {r["name"] for r in rows} == {"alpha_inert", "alpha_coh2"}
        for r in rows:
            assert getattr(ps, r["name"]) == float(r["value"])
            assert ps.uncertainties[r["name"]] == float(r["uncertainty"])
            assert ps.sources[r["name"]] == r["source"]


def test_frozen_and_replace():
    ps = cr.parameter_set("hookean-vdw", 0.3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ps.phi_c = 0.6
    full = dataclasses.replace(ps, alpha_inert=0.1, alpha_coh2=0.02)
    assert full.complete and full.phi_c == ps.phi_c
    assert cr.PARAMETER_SETS["hookean-vdw"][0.3] is ps


def test_docs_table_generated_from_data_file():
    doc = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"
    assert doc.read_text() .strip() == parameter_table_markdown().strip(), (
        "docs/parameters.md is stale: regenerate with `cohesive-rheology params --markdown "
        "> docs/parameters.md`")


def test_published_drops_fitted_values():
    ps = cr.parameter_set("hookean-vdw", 0.1)
    pub = ps.published()
    assert pub.alpha_inert is None and pub.alpha_coh2 is None
    assert "fitted: data/dem/" in pub.missing["alpha_inert"]
    assert pub.phi_c == ps.phi_c and pub.sources["phi_c"] == "Table I"
    hertz = cr.parameter_set("hertz-vdw", 0.1)
    assert hertz.published() is hertz  # nothing fitted there


HOOKEAN_SETS = [("hookean-vdw", 0.1), ("hookean-vdw", 0.3), ("hookean-vdw", 0.5),
                ("hookean-rognon", 0.1)]


@pytest.mark.parametrize("name,mu", HOOKEAN_SETS, ids=[f"{n}-{m}" for n, m in HOOKEAN_SETS])
def test_every_hookean_closure_works(name, mu):
    """Issue 5: with the fitted alpha_inert and alpha_coh2 (Table I completed from the
    project's DEM, data/fits/hookean-vdw-mu<mu>-tableI-completion.json) every Hookean set is
    complete and every closure returns finite values in every regime of Eq. (10): below and
    above phi_c, quasistatic to inertial rates, Bo* = 0 to 1e-2."""
    import numpy as np

    ps = cr.parameter_set(name, mu)
    assert ps.complete, ps.missing_names
    for n in ("alpha_inert", "alpha_coh2"):
        if name == "hookean-vdw":   # the illegible Table I values: fitted, with an error
            assert ps.sources[n].startswith("fitted: data/dem/"), ps.sources[n]
            assert 0 < ps.uncertainties[n] < getattr(ps, n)
    phi, g, b = np.meshgrid([0.45, 0.52, ps.phi_c - 0.01, ps.phi_c, ps.phi_c + 0.01, 0.64],
                            [1e-6, 1e-4, 1e-2, 1e-1], [0.0, 1e-4, 1e-2], indexing="ij")
    phi, g, b = phi.ravel(), g.ravel(), b.ravel()
    p = cr.pressure(phi, g, b, ps)
    assert np.all(np.isfinite(p)) and np.all(p > 0)
    eta = cr.stress_ratio(phi, g, b, ps)
    assert np.all(np.isfinite(eta)) and np.all(eta[phi > ps.phi_a] > 0)
    np.testing.assert_allclose(cr.shear_stress(phi, g, b, ps), eta * p, rtol=1e-10)
    assert np.all(np.isfinite(cr.inertial_number(phi, g, b, ps)))
    assert len(np.asarray(cr.regime(phi, g, b, ps))) == phi.size
    nc = b == 0
    np.testing.assert_allclose(cr.pressure_noncohesive(phi[nc], g[nc], ps), p[nc], rtol=1e-10)
    off = ~np.isclose(phi, ps.phi_c)  # d p/d phi is one-sided (+inf for eps < 1) at phi_c
    d = cr.pressure_derivatives(phi[off], g[off], b[off], ps)
    np.testing.assert_allclose(d.p, p[off], rtol=1e-10)
    assert np.all(np.isfinite(d.dp_dphi)) and np.all(d.dp_dgamma >= 0)
    s = cr.stress_derivatives(phi[off], g[off], b[off], ps)
    assert np.all(np.isfinite(s.eta)) and np.all(np.isfinite(s.dtau_dgamma))
