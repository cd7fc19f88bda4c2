"""The `sweep` and `calibrate` subcommands (cohesive_rheology.cli), end to end on a dry run."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("lmfit")

from cohesive_rheology.cli import build_parser  # noqa: E402
from dry_run_data import as_dem_rows  # noqa: E402

TOML = """
name = "cli"
output = "{out}"
[run]
strain = 2.0
average_strain = 1.0
[scene]
mu = 0.1
contact = "hertz"
n_particles = 500
[[grid]]
phi = [0.54, 0.56, 0.58, 0.60, 0.605]
gamma_hat = [1e-5, 3e-5, 1e-4]
"""


def parser():
    return build_parser()


def test_sweep_dry_run_then_calibrate(tmp_path, capsys):
    toml = tmp_path / "s.toml"
    out = tmp_path / "s.csv"
    toml.write_text(TOML.format(out=out))
    p = parser()
    args = p.parse_args(["sweep", str(toml), "--dry-run", "--workers", "0", "--no-progress",
                         "--output", str(out)])
    assert args.func(args) == 0
    assert "15 run (15 ok, 0 failed)" in capsys.readouterr().out
    # rerun: nothing left to do
    assert args.func(args) == 0
    assert "15 already done" in capsys.readouterr().out
    fit = tmp_path / "fit.json"
    rows = tmp_path / "rows.csv"
    args = p.parse_args(["calibrate", str(as_dem_rows(out)),
                         "--set", "hertz-vdw", "--mu", "0.1",
                         "--steps", "inertial", "--out", str(fit), "--rows", str(rows),
                         "--table"])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert "| `alpha_inert` |" in text
    d = json.loads(fit.read_text())
    # dry-run rows are Eq. (10) of the Hertz set: alpha_inert = 0.13 comes back
    assert d["fitted"]["alpha_inert"]["value"] == pytest.approx(0.13, rel=0.02)
    assert rows.read_text().startswith("set,mu,name,value,uncertainty,source,note")


def test_calibrate_reports_missing_data(tmp_path, capsys):
    toml = tmp_path / "s.toml"
    out = tmp_path / "s.csv"
    toml.write_text(TOML.format(out=out).replace("[0.54, 0.56, 0.58, 0.60, 0.605]", "[0.58]"))
    p = parser()
    a = p.parse_args(["sweep", str(toml), "--dry-run", "--workers", "0", "--no-progress",
                      "--output", str(out)])
    a.func(a)
    a = p.parse_args(["calibrate", str(as_dem_rows(out)),
                         "--set", "hertz-vdw", "--steps", "inertial"])
    assert a.func(a) == 2
    err = capsys.readouterr().err
    assert "phi_c, chi, alpha_inert" in err and "--skip-missing" in err


def test_calibrate_never_fits_dry_run_rows(tmp_path, capsys):
    """A CSV of dry-run rows only (engine 'model') leaves nothing to fit: the command says so."""
    toml = tmp_path / "s.toml"
    out = tmp_path / "s.csv"
    toml.write_text(TOML.format(out=out))
    p = parser()
    a = p.parse_args(["sweep", str(toml), "--dry-run", "--workers", "0", "--no-progress",
                      "--output", str(out)])
    assert a.func(a) == 0
    capsys.readouterr()
    a = p.parse_args(["calibrate", str(out), "--set", "hertz-vdw", "--mu", "0.1",
                      "--steps", "inertial"])
    assert a.func(a) == 2
    assert "the data have 0 points" in capsys.readouterr().err
