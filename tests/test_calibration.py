"""Tests of the Appendix B calibration workflow (cohesive_rheology.calibration).

The recovery tests follow lmfit's own practice with the NIST certified data sets: data made from
a known parameter set, fitted back, and every constant required within its reported error
(here three standard errors, on a fixed noise seed, so the test is deterministic).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("lmfit")

import cohesive_rheology as cr  # noqa: E402
from cohesive_rheology import calibration as cal  # noqa: E402
from cohesive_rheology import closures as cl  # noqa: E402

#: A complete "true" set for synthetic data: Table I (mu = 0.1) with test values for the two
#: constants the transcription lost.  These are test inputs, not claims about the paper.
TRUE = dataclasses.replace(cr.parameter_set("hookean-vdw", 0.1).published(), alpha_inert=0.05,
                           alpha_coh2=0.02)
#: Table I as published (the package set carries this project's fitted alpha_inert, alpha_coh2)
BASE = cr.parameter_set("hookean-vdw", 0.1).published()

PHIS = (0.50, 0.52, 0.54, 0.56, 0.58, 0.60, 0.605, 0.614, 0.62, 0.63, 0.64)
RATES = np.logspace(-5, -1, 9)


def synthetic(params=TRUE, bonds=(0.0, 1e-4, 1e-3), phis=PHIS, rates=RATES, rel=0.02,
              eta_err=0.005, seed=1) -> pd.DataFrame:
    """Rows shaped like ShearResult.to_row() + sweep columns, p with relative noise ``rel``."""
    rng = np.random.default_rng(seed)
    rows = []
    for bond in bonds:
        for phi in phis:
            for g in rates:
                p = cr.pressure(phi, g, bond, params)
                eta = cr.stress_ratio(phi, g, bond, params)
                pn = p * (1 + rel * rng.standard_normal())
                rows.append(dict(phi=phi, gamma_hat=g, bond=bond, mu=params.mu,
                                 contact="hookean", cohesion="vdw" if bond else "none",
                                 status="ok", homogeneous=True, pressure=pn,
                                 pressure_err=rel * p,
                                 stress_ratio=eta + eta_err * rng.standard_normal(),
                                 stress_ratio_err=eta_err, inertial_number=g / math.sqrt(pn)))
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def data():
    return synthetic()


@pytest.fixture(scope="module")
def fit(data):
    return cal.calibrate(data, BASE, dataset="synthetic")


# --------------------------------------------------------------------------- models
def test_models_wrap_the_closures():
    """Each lmfit Model evaluates the log of its paper equation (Eqs. 7, 9, 11, 10)."""
    phi = np.array([0.55, 0.58, 0.60])
    g = np.array([1e-4, 1e-3, 1e-2])
    b = np.array([1e-4, 1e-4, 1e-3])
    m = cal.inertial_model()
    assert set(m.param_names) == {"phi_c", "chi", "alpha_inert"}
    np.testing.assert_allclose(
        m.eval(m.make_params(phi_c=0.614, chi=2.08, alpha_inert=0.05), phi=phi, gamma_hat=g),
        np.log(cl.p_inertial(phi, g, 0.614, 2.08, 0.05)))
    m = cal.quasistatic_model()
    phi_up = np.array([0.62, 0.63])
    np.testing.assert_allclose(
        m.eval(m.make_params(phi_c=0.614, eps=1.0, alpha_qs=0.36), phi=phi_up),
        np.log(cl.p_quasistatic(phi_up, 0.614, 1.0, 0.36)))
    m = cal.cohesive_model()
    np.testing.assert_allclose(
        m.eval(m.make_params(phi_c=0.614, phi_a=0.45, alpha_coh1=0.15), phi=phi, bond=b),
        np.log(cl.p_cohesive_1(phi, b, 0.614, 0.45, 0.15)))
    m = cal.blended_model()
    pars = m.make_params(**{n: getattr(TRUE, n) for n in m.param_names})
    np.testing.assert_allclose(m.eval(pars, phi=phi, gamma_hat=g, bond=b),
                               np.log(cr.pressure(phi, g, b, TRUE)))
    m = cal.eta_star_model()
    pars = m.make_params(**{n: getattr(TRUE, n) for n in m.param_names})
    inert = np.array([1e-3, 0.1, 0.5])
    np.testing.assert_allclose(m.eval(pars, inertial=inert, gamma_hat=g),
                               cl.eta_noncohesive(inert, g, TRUE))


def test_shares_sum_to_one_and_argmax_is_regime(data):
    """regime_shares partitions p (Eq. 10); its arg-max is closures.regime."""
    phi, g, b = (data[c].to_numpy(float) for c in ("phi", "gamma_hat", "bond"))
    sh = cal.regime_shares(phi, g, b, TRUE)
    total = sum(sh.values())
    np.testing.assert_allclose(total, 1.0, atol=1e-12)
    for v in sh.values():
        assert np.all((v >= 0) & (v <= 1 + 1e-12))
    keys = ["quasistatic", "intermediate", "inertial", "cohesive_1", "cohesive_2"]
    names = np.array(["quasistatic", "intermediate", "inertial", "cohesive", "cohesive"])
    arg = names[np.argmax(np.stack([sh[k] for k in keys]), axis=0)]
    reg = cr.regime(phi, g, b, TRUE)
    # ties (two shares equal) may resolve differently; exclude near-ties
    srt = np.sort(np.stack([sh[k] for k in keys]), axis=0)
    clear = (srt[-1] - srt[-2]) > 1e-6
    assert np.array_equal(arg[clear], reg[clear])


# --------------------------------------------------------------------------- recovery
def test_recovery_all_steps_within_errors(fit):
    """Every constant of TRUE comes back within 3 reported standard errors."""
    assert not fit.skipped
    assert set(fit.steps) == set(cal.STEPS)
    for n, (v, e, step) in fit.fitted.items():
        assert e is not None and e > 0, n
        tv = getattr(TRUE, n)
        assert abs(v - tv) <= 3 * e, f"{n} ({step}): {v:.5g} ± {e:.2g}, true {tv}"
    # the fits are sharp, not trivially wide: relative errors below 10 %
    for n, (v, e, _) in fit.fitted.items():
        assert e / abs(v) < 0.1, n


def test_pure_term_fit_recovers_pure_data():
    """Appendix B literal (blend=False) on data that follow the pure inertial term, Eq. (9)."""
    rng = np.random.default_rng(3)
    phi = np.repeat([0.52, 0.55, 0.57, 0.59, 0.60], 3)
    g = np.tile([1e-4, 3e-4, 1e-3], 5)
    p = cl.p_inertial(phi, g, 0.614, 2.08, 0.05) * (1 + 0.02 * rng.standard_normal(phi.size))
    df = pd.DataFrame(dict(phi=phi, gamma_hat=g, bond=0.0, pressure=p, pressure_err=0.02 * p))
    # a reference whose intermediate term is negligible so every point is inertial
    ref = dataclasses.replace(TRUE, alpha_int=1e3)
    st = cal.fit_inertial(df, ref, blend=False)
    for n, tv in (("phi_c", 0.614), ("chi", 2.08), ("alpha_inert", 0.05)):
        assert abs(st.values[n] - tv) <= 3 * st.stderr[n], n
    assert st.n_points == phi.size
    assert set(st.correl) == {"phi_c", "chi", "alpha_inert"}
    # phi_c and chi are strongly correlated in Eq. (9): |phi_c - phi|^chi
    assert abs(st.correl["phi_c"]["chi"]) > 0.5


def test_missing_alpha_inert_is_fitted_not_guessed(fit):
    """Table I as transcribed lacks alpha_inert and alpha_coh2; the fit supplies both."""
    assert BASE.alpha_inert is None and BASE.alpha_coh2 is None
    ps = fit.parameter_set()
    assert ps.complete
    assert ps.sources["alpha_inert"].startswith("fitted: synthetic, Appendix B step 1")
    assert ps.sources["alpha_coh2"].startswith("fitted: synthetic, step 4")
    assert "alpha_inert" not in ps.missing
    # the Hookean closures now work below phi_c with cohesion (they raised before)
    with pytest.raises(cr.MissingParameterError):
        cr.pressure(0.58, 1e-4, 1e-4, BASE)
    assert cr.pressure(0.58, 1e-4, 1e-4, ps) > 0


# --------------------------------------------------------------------------- persistence
def test_save_load_roundtrip(fit, tmp_path):
    path = fit.save(tmp_path / "fit.json")
    back = cal.CalibrationResult.load(path)
    assert back.fitted.keys() == fit.fitted.keys()
    for n in fit.fitted:
        assert back.fitted[n][0] == pytest.approx(fit.fitted[n][0], rel=1e-12)
    ps1 = cal.fitted_parameter_set(path)
    ps2 = cal.fitted_parameter_set(fit)
    assert ps1 == ps2
    assert ps1.uncertainties["chi"] == pytest.approx(fit.fitted["chi"][1])
    # a different base keeps its own unfitted constants
    other = dataclasses.replace(BASE, alpha_5=1.0)
    assert cal.fitted_parameter_set(path, base=other).alpha_5 == 1.0


def test_parameter_rows_match_data_file_format(fit, tmp_path):
    rows = cal.parameter_rows(fit)
    names = [r["name"] for r in rows]
    assert "alpha_inert" in names and "alpha_coh2" in names
    path = cal.write_parameter_rows(rows, tmp_path / "rows.csv")
    with open(path, newline="") as fh:
        back = list(csv.DictReader(fh))
    header = io.StringIO(
        (cr.parameters.resources.files("cohesive_rheology") / "data/parameter_sets.csv")
        .read_text()).readline().strip().split(",")
    assert list(back[0].keys()) == header
    for r in back:
        assert r["source"].startswith("fitted: synthetic, ")
        v, e = float(r["value"]), float(r["uncertainty"])
        assert abs(v - getattr(TRUE, r["name"])) <= 3 * e + 10 ** -len(r["value"])


def test_comparison_table(fit):
    md = cal.comparison_table_markdown(fit)
    lines = md.splitlines()
    assert lines[0].startswith("| constant | ours | Table I |")
    row = next(ln for ln in lines if ln.startswith("| `alpha_inert`"))
    assert "missing (illegible)" in row
    row = next(ln for ln in lines if ln.startswith("| `phi_c`"))
    assert "0.614 ± 0.001" in row


# --------------------------------------------------------------------------- failures
def test_too_few_inertial_points_names_parameters_and_data(data):
    sub = data[(data.bond == 0) & (data.phi > 0.6)]
    with pytest.raises(cal.CalibrationError) as ei:
        cal.calibrate(sub, BASE, steps=("inertial",))
    msg = str(ei.value)
    assert "phi_c, chi, alpha_inert" in msg
    assert "noncohesive" in msg and "below phi_c" in msg
    # on_missing="skip" records the same reason and fits nothing
    res = cal.calibrate(sub, BASE, steps=("inertial",), on_missing="skip")
    assert "inertial" in res.skipped and not res.steps
    assert res.parameter_set(base=BASE).alpha_inert is None


def test_no_cohesive_plateau_names_alpha_coh2(data):
    sub = data[~((data.bond > 0) & (data.gamma_hat < 3e-2))]
    with pytest.raises(cal.CalibrationError, match=r"alpha_coh2 .*rate-independent plateau"):
        cal.fit_critical(cal.good_points(sub), dataclasses.replace(TRUE, alpha_coh2=None))


def test_unconstrained_alpha_4_is_an_error(data):
    """Cohesive stress ratios only far below alpha_4 sqrt(Bo*) cannot fix alpha_4 (Eq. 19)."""
    sub = data[(data.bond == 0) | ((data.bond > 0) & (data.gamma_hat <= 1e-5))]
    with pytest.raises(cal.CalibrationError, match="alpha_4"):
        cal.fit_stress_ratio_cohesive(cal.good_points(sub), TRUE)


def test_failed_and_inhomogeneous_rows_never_enter_a_fit(data):
    bad = data.iloc[:3].copy()
    bad["pressure"] = 1e3          # absurd values that would wreck any fit
    bad.loc[bad.index[0], "status"] = "failed"
    bad.loc[bad.index[1], "status"] = "inhomogeneous"
    bad.loc[bad.index[2], "homogeneous"] = False
    df = pd.concat([data, bad], ignore_index=True)
    good = cal.good_points(df)
    assert len(good) == len(data)
    assert sum(good.attrs["excluded"].values()) == 3
    res = cal.calibrate(df, BASE, steps=("inertial", "quasistatic"))
    used = set().union(*(set(s.points) for s in res.steps.values()))
    assert not used & set(range(len(data), len(df)))
    assert res.excluded


def test_input_validation():
    df = synthetic(bonds=(0.0,), phis=(0.58,), rates=(1e-3,))
    with pytest.raises(ValueError, match="steps"):
        cal.calibrate(df, BASE, steps=("bogus",))
    with pytest.raises(ValueError, match="min_share"):
        cal.calibrate(df, BASE, min_share=0.3)
    with pytest.raises(ValueError, match="on_missing"):
        cal.calibrate(df, BASE, on_missing="ignore")


# ---------------------------------------------------------------------------------------------
# the committed dataset: real runs that the Appendix A check found inhomogeneous
# ---------------------------------------------------------------------------------------------

from pathlib import Path  # noqa: E402

DEM = Path(__file__).resolve().parents[1] / "data" / "dem"
HELD = ("phi_c", "chi", "eps", "alpha_qs", "alpha_int", "phi_a", "alpha_coh1")


def _flip_to_good(df, idx):
    """The same rows with the failed ones relabelled ok/homogeneous (what a fit must not do)."""
    d = df.copy()
    d.loc[idx, "status"] = "ok"
    d.loc[idx, "homogeneous"] = True
    return d


@pytest.mark.parametrize("files,mu,steps,fixed", [
    # the banded state of validation/studies/dem_homogeneity.py (phi = 0.51, Bo* = 1e-3,
    # gamma_hat = 3e-3, N = 1000) beside the N = 500 cohesive runs: a cohesive-step candidate
    (("banded-mu0.1.csv", "cohesive-mu0.1.csv"), 0.1, ("cohesive",), ()),
    # the run at phi_c(mu = 0.3), Bo* = 1e-2, gamma_hat = 3e-3 that sheared in a band: a
    # candidate of the critical step of the Table I completion
    (("inertial-mu0.3-0.5.csv", "critical-mu0.3-0.5-N2000.csv"), 0.3, ("inertial", "critical"),
     HELD),
])
def test_committed_inhomogeneous_runs_are_failed_and_never_fitted(files, mu, steps, fixed):
    from cohesive_rheology.dem.result import HOMOGENEITY_PHI_TOL, HOMOGENEITY_VELOCITY_TOL

    paths = [DEM / f for f in files]
    for p in paths:
        assert p.exists(), f"{p} is part of the committed dataset"
    df = cal.load_dataset(paths)
    df = df[np.isclose(df["mu"].astype(float), mu)]
    not_ok = df[df["status"] != "ok"]
    # the banded runs (other rows may be nonstationary: a drifting window, also kept out)
    bad = not_ok[not_ok["failure"].astype(str).str.startswith("inhomogeneous shear (Appendix A)")]
    assert len(bad) >= 1
    assert set(not_ok["status"]) <= {"failed", "nonstationary"}
    # in these files every failed run is a banded one, every other not-ok run a drifting one
    assert set(bad.index) == set(not_ok.index[not_ok["status"] == "failed"])
    assert not_ok.loc[not_ok["status"] == "nonstationary", "failure"].astype(str).str.startswith(
        "averages still drift").all()
    # recorded with its reason and the Appendix A measures that triggered it
    assert (bad["homogeneous"].astype(str).str.lower() == "false").all()
    assert ((bad["homogeneity_velocity"] > HOMOGENEITY_VELOCITY_TOL)
            | (bad["homogeneity_phi"] > HOMOGENEITY_PHI_TOL)).all()
    assert (bad["pressure"] > 0).all()  # a finished run, failed by classification only
    good = cal.good_points(df, mu=mu)
    assert not set(bad.index) & set(good.index)
    assert good.attrs["excluded"]["status not ok (failed, inhomogeneous or nonstationary run)"] == len(not_ok)
    assert not set(not_ok.index) & set(good.index)
    base = cr.parameter_set("hookean-vdw", mu).published()
    if "inertial" not in steps:
        base = cr.parameter_set("hookean-vdw", mu)
    kw = dict(on_missing="raise", steps=steps, fixed=fixed)
    fit = cal.calibrate(df, base, **kw)
    used = {i for st in fit.steps.values() for i in st.points}
    assert used and not used & set(bad.index)
    # ... and they would have been selected had they been labelled good: the exclusion is what
    # keeps them out
    flipped = cal.calibrate(_flip_to_good(df, bad.index), base, **kw)
    used_f = {i for st in flipped.steps.values() for i in st.points}
    assert set(bad.index) & used_f


# --------------------------------------------------------------------------- package structure
def test_regime_shares_are_the_elasticities_of_eq10():
    """The share of a term is d ln p / d ln t of the blended pressure, Eq. (10): each term is
    linear in its prefactor, so scaling alpha_qs, alpha_int, alpha_inert, alpha_coh1 or
    alpha_coh2 by (1 + h) and differencing ln p (central, h = 1e-6) gives the share."""
    phi = np.array([0.52, 0.56, 0.60, 0.612, 0.62, 0.63])
    g = np.array([1e-2, 1e-5, 1e-3, 1e-1, 1e-3, 1e-6])
    b = np.array([1e-3, 1e-3, 1e-4, 0.0, 1e-3, 0.0])
    shares = cal.regime_shares(phi, g, b, TRUE)
    h = 1e-6
    for term, const in (("quasistatic", "alpha_qs"), ("intermediate", "alpha_int"),
                        ("inertial", "alpha_inert"), ("cohesive_1", "alpha_coh1"),
                        ("cohesive_2", "alpha_coh2")):
        v = getattr(TRUE, const)
        up = cr.pressure(phi, g, b, dataclasses.replace(TRUE, **{const: v * (1 + h)}))
        dn = cr.pressure(phi, g, b, dataclasses.replace(TRUE, **{const: v * (1 - h)}))
        elasticity = (np.log(up) - np.log(dn)) / (np.log1p(h) - np.log1p(-h))
        np.testing.assert_allclose(shares[term], elasticity, atol=1e-6, err_msg=term)


def test_step_table_walks_appendix_b_and_its_options_exist():
    """calibrate walks STEP_TABLE in the order of Appendix B; every option a step takes is a
    keyword of calibrate and of the step's fit function."""
    import inspect

    assert cal.STEPS == ("inertial", "quasistatic", "cohesive", "critical", "stress",
                         "stress_cohesive")
    cal_kw = inspect.signature(cal.calibrate).parameters
    for name, step in cal.STEP_TABLE.items():
        fit_kw = inspect.signature(step.fit).parameters
        for opt, kw in step.options.items():
            assert opt in cal_kw and kw in fit_kw, (name, opt, kw)
        assert "Eq" in step.label


def test_models_constrain_by_param_hints_and_guess_bounds_phi_c():
    """The admissible ranges are parameter hints; Eq. (9) diverges at phi_c, so the inertial
    guess bounds phi_c above the largest phi of the data."""
    p = cal.InertialModel().make_params(phi_c=0.6, chi=2.0, alpha_inert=0.05)
    assert p["phi_c"].max == pytest.approx(cl.PHI_MAX)
    assert (p["chi"].min, p["chi"].max) == (0.1, 10.0)
    phi = np.array([0.55, 0.60, 0.612])
    y = np.log(cl.p_inertial(phi, 1e-3, 0.614, 2.08, 0.05))
    q = cal.InertialModel().guess(y, phi=phi, gamma_hat=np.full(3, 1e-3), phi_c=0.613, chi=2.0)
    assert q["phi_c"].min > 0.612 and q["phi_c"].value >= 0.614
    assert q["alpha_inert"].value > 0
    assert cal.BlendedPressureModel().make_params()["alpha_coh2"].min == 0.0


def test_update_parameter_sets_replaces_rows_and_refuses_new_ones(tmp_path):
    """Rows are replaced in place (the Rognon alpha_inert follows the Hookean + vdW one,
    Sec. VI B); a row the table does not hold is an error, not an addition."""
    import shutil

    path = tmp_path / "parameter_sets.csv"
    shutil.copy(cal.PARAMETER_FILE, path)
    before = path.read_text().splitlines()
    row = {"set": "hookean-vdw", "mu": "0.3", "name": "alpha_coh2", "value": "0.0321",
           "uncertainty": "0.0011", "source": "fitted: test", "note": "n"}
    cal.update_parameter_sets([row], path)
    after = path.read_text().splitlines()
    assert len(after) == len(before)
    changed = [a for a, b in zip(after, before) if a != b]
    assert changed == ["hookean-vdw,0.3,alpha_coh2,0.0321,0.0011,fitted: test,n"]
    with pytest.raises(ValueError, match="no rows for"):
        cal.update_parameter_sets([dict(row, name="alpha_99")], path)
