"""The cohesive-rheology command."""

from __future__ import annotations

import pytest

from cohesive_rheology.cli import build_parser, main


def test_help_lists_subcommands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("demo", "params", "eval"):
        assert cmd in out


def test_eval_prints_closure_values(capsys):
    import cohesive_rheology as cr

    assert main(["eval", "0.58", "1e-3", "5e-5", "--set", "hertz-vdw"]) == 0
    out = capsys.readouterr().out
    p = cr.pressure(0.58, 1e-3, 5e-5, cr.parameter_set("hertz-vdw", 0.1))
    assert f"{p:.6g}" in out and "regime = cohesive" in out


def test_eval_missing_parameter_is_clean_error(capsys):
    assert main(["eval", "0.58", "1e-3", "--set", "hertz-vdw", "--mu", "0.3"]) == 2
    assert "phi_c" in capsys.readouterr().err


def test_params_lists_sets(capsys):
    assert main(["params"]) == 0
    out = capsys.readouterr().out
    assert "hertz-vdw" in out and "complete" in out and "missing phi_c" in out  # hertz-vdw mu 0.3, 0.5


def test_demo_model_figures(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    assert main(["demo", str(tmp_path), "--skip-dem", "--skip-continuum"]) == 0
    out = capsys.readouterr().out
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert "regime_map_hertz-vdw_mu0.1.png" in pngs
    assert "fig01_pressure_hertz-vdw_mu0.1.png" in pngs
    assert "fig11_stress_ratio_hertz-vdw_mu0.1.png" in pngs
    assert "regime_map_hookean-vdw_mu0.1.png" in pngs  # completed by the DEM calibration
    assert str(tmp_path) in out
    assert all((tmp_path / n).stat().st_size > 10_000 for n in pngs)


def test_parser_builds():
    assert build_parser().prog == "cohesive-rheology"


def test_demo_draws_dem_points_from_data_folder(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    pd = pytest.importorskip("pandas")
    data = tmp_path / "dem"
    data.mkdir()
    pd.DataFrame(dict(phi=[0.58, 0.60, 0.614], gamma_hat=[1e-3, 1e-3, 3e-4],
                      bond=[0.0, 1e-3, 1e-3], status=["ok", "ok", "failed"], mu=0.1,
                      contact="hookean", cohesion=["none", "vdw", "vdw"], n_particles=2000,
                      pressure=[1e-4, 2e-3, 3e-3], pressure_err=1e-5)).to_csv(
        data / "s.csv", index=False)
    from cohesive_rheology.figures import dem_points
    import cohesive_rheology as cr
    pts = dem_points(data, cr.parameter_set("hookean-vdw", 0.1))
    assert len(pts) == 2  # the failed run is left out
    out = tmp_path / "out"
    assert main(["demo", str(out), "--skip-dem", "--skip-continuum", "--data", str(data)]) == 0
    assert (out / "regime_map_dem_hookean-vdw_mu0.1.png").stat().st_size > 10_000
    assert not (out / "regime_map_dem_hertz-vdw_mu0.1.png").exists()  # no Hertz runs
