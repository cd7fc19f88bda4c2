"""Integrity of the committed DEM dataset (data/dem/*.csv) and fits (data/fits/*.json)."""

from __future__ import annotations

import glob
import math
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
CSVS = sorted(f for f in glob.glob(str(ROOT / "data" / "dem" / "*.csv")) if "dryrun" not in f)
FITS = sorted(glob.glob(str(ROOT / "data" / "fits" / "*.json")))


@pytest.mark.parametrize("path", CSVS, ids=[Path(p).name for p in CSVS])
def test_sweep_csv_has_provenance(path):
    from cohesive_rheology.sweep import PROVENANCE_COLUMNS

    df = pd.read_csv(path)
    assert len(df)
    for c in ("key", "sweep", "status", "failure", "engine", "code_version", "seed",
              "n_particles", "strain_target", "wall_time", "cpu_time"):
        assert c in PROVENANCE_COLUMNS and c in df.columns, c
    assert df["key"].is_unique
    # nonstationary: the window still drifted (dem.result.drift_test); out of the fits as well
    assert set(df["status"]) <= {"ok", "failed", "nonstationary"}
    bad = df[df["status"] != "ok"]
    assert bad["failure"].astype(str).str.len().gt(0).all()
    # the reason matches the status: a drift for nonstationary, never for failed
    drift = bad["failure"].astype(str).str.startswith("averages still drift")
    assert (drift == (bad["status"] == "nonstationary")).all()
    ok = df[df["status"] == "ok"]
    assert (ok["pressure"] > 0).all() and ok["pressure_err"].map(math.isfinite).all()
    # the sweep definition that produced it sits beside it
    assert Path(path).with_suffix(".toml").exists()


@pytest.mark.parametrize("path", FITS, ids=[Path(p).name for p in FITS])
def test_fit_files_load(path):
    pytest.importorskip("lmfit")
    from cohesive_rheology.calibration import CalibrationResult, fitted_parameter_set

    fit = CalibrationResult.load(path)
    ps = fitted_parameter_set(fit)
    for n, (v, e, step) in fit.fitted.items():
        assert getattr(ps, n) == v
        assert ps.sources[n].startswith("fitted: data/dem/")


def test_table_i_completion_completes_the_hookean_set():
    """The completion fit fills alpha_inert and alpha_coh2: every Hookean closure works."""
    pytest.importorskip("lmfit")
    import cohesive_rheology as cr
    from cohesive_rheology.calibration import fitted_parameter_set

    path = ROOT / "data" / "fits" / "hookean-vdw-mu0.1-tableI-completion.json"
    if not path.exists():
        pytest.skip("no completion fit committed yet")
    ps = fitted_parameter_set(path)
    assert ps.complete, ps.missing_names
    assert cr.pressure(0.58, 1e-4, 1e-4, ps) > 0
    assert cr.stress_ratio(0.58, 1e-4, 1e-4, ps) > 0
    table = cr.parameter_set("hookean-vdw", 0.1)
    for n in ("phi_c", "chi", "eps", "alpha_qs", "alpha_int"):
        assert getattr(ps, n) == getattr(table, n)       # Table I constants held


SCENE = ("phi", "gamma_hat", "bond", "mu", "n_particles", "cohesion", "contact", "seed")


@pytest.mark.parametrize("path", CSVS, ids=[Path(p).name for p in CSVS])
def test_nonstationary_points_have_a_stationary_auto_rerun(path):
    """Each point whose fixed-transient window drifted (status nonstationary) was run again with
    transient = "auto" (its own key, in the same CSV) and that run is ok: the campaign loses no
    state to the drift test (docs/validation/dem.md, "The campaign rerun")."""
    df = pd.read_csv(path)
    ns = df[df["status"] == "nonstationary"]
    if not len(ns):
        return
    assert "transient" in df.columns
    auto = df[(df["transient"].astype(str) == "auto") & (df["status"] == "ok")]
    for _, r in ns.iterrows():
        assert str(r["transient"]) == "fixed", r["key"]
        same = auto
        for c in SCENE:
            if c in df.columns:
                same = same[same[c].astype(str) == str(r[c])]
        assert len(same) == 1, (r["key"], [r[c] for c in SCENE if c in df.columns])


def test_campaign_rerun_summary_matches_the_data():
    """data/dem_campaign_rerun.json is what validation/studies/dem_campaign_rerun.py computes from
    the committed data/dem_v0 and data/dem rows (code_version aside)."""
    import importlib.util
    import json
    import shutil

    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs git (each row's estimator comes from its code version)")
    spec = importlib.util.spec_from_file_location(
        "dem_campaign_rerun", ROOT / "validation" / "studies" / "dem_campaign_rerun.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    now = mod._finite(mod.compare())
    saved = json.loads((ROOT / "data" / "dem_campaign_rerun.json").read_text())
    now.pop("code_version"), saved.pop("code_version")
    assert set(now["sweeps"]) == set(saved["sweeps"])
    assert "replicas-mu0.1" not in now["sweeps"]
    assert json.loads(json.dumps(now)) == saved     # floats survive the JSON round trip
    a = now["all"]
    assert a["matched_good"] == sum(v["matched_good"] for v in now["sweeps"].values())
    for v in now["sweeps"].values():
        if v["matched_good"]:
            assert v["error_estimator_old"] == ["v0"] and v["error_estimator_new"] == ["current"]
