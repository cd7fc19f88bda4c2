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
    # the two illegible values are missing, not guessed
    assert ps.alpha_inert is None and ps.alpha_coh2 is None
    assert set(ps.missing_names) == {"alpha_inert", "alpha_coh2"}
    assert not ps.complete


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
    assert ps.missing_names == ("alpha_inert",)


def test_unknown_names_list_what_exists():
    with pytest.raises(ValueError, match="hookean-vdw.*hertz-vdw.*hookean-rognon"):
        cr.parameter_set("hooke-vdw")
    with pytest.raises(ValueError, match="0.1, 0.3, 0.5"):
        cr.parameter_set("hookean-vdw", mu=0.2)


def test_frozen_and_replace():
    ps = cr.parameter_set("hookean-vdw", 0.1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ps.phi_c = 0.6
    full = dataclasses.replace(ps, alpha_inert=0.1, alpha_coh2=0.02)
    assert full.complete and full.phi_c == ps.phi_c
    assert cr.PARAMETER_SETS["hookean-vdw"][0.1] is ps


def test_docs_table_generated_from_data_file():
    doc = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"
    assert doc.read_text() .strip() == parameter_table_markdown().strip(), (
        "docs/parameters.md is stale: regenerate with `cohesive-rheology params --markdown "
        "> docs/parameters.md`")
