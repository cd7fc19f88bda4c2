"""User errors of the cohesive-rheology command: one line on stderr, exit status 2, no
traceback; help text on every command and option; options that would do nothing refused."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from cohesive_rheology.cli import build_parser, main


def subparsers() -> dict[str, argparse.ArgumentParser]:
    p = build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_every_command_and_option_has_help():
    cmds = subparsers()
    assert {"demo", "params", "eval", "sweep", "calibrate", "plane-shear", "chute"} <= set(cmds)
    missing = []
    for name, sp in cmds.items():
        if not (sp.description or "").strip():
            missing.append(f"{name}: description")
        for a in sp._actions:
            if not (a.help or "").strip():
                missing.append(f"{name} {'/'.join(a.option_strings) or a.dest}")
    assert missing == []


@pytest.mark.parametrize("opt,unit", [("--diameter", "[m]"), ("--density", "[kg/m^3]"),
                                      ("--stiffness", "[Pa]"), ("--bond", "Bo*")])
def test_continuum_options_state_units(opt, unit):
    for cmd in ("chute", "plane-shear"):
        act = next(a for a in subparsers()[cmd]._actions if opt in a.option_strings)
        assert unit in act.help


def one_line_error(capsys, argv, *words):
    assert main(argv) == 2
    cap = capsys.readouterr()
    err = cap.err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, err
    return err


def test_missing_sweep_file(capsys):
    one_line_error(capsys, ["sweep", "/nonexistent/s.toml"], "/nonexistent/s.toml")


def test_bad_toml(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text("[scene\nmu = 0.1\n")
    one_line_error(capsys, ["sweep", str(f), "--dry-run"], str(f), "TOML")
    f.write_text('[scene]\nmu = "abc"\n[[grid]]\nphi = 0.55\ngamma_hat = 1e-3\n')
    one_line_error(capsys, ["sweep", str(f), "--dry-run"], str(f))
    f.write_text('[[grid]]\nphi = 0.55\n')               # gamma_hat missing
    one_line_error(capsys, ["sweep", str(f), "--dry-run"], str(f), "gamma_hat")


def test_missing_calibration_csv(capsys):
    one_line_error(capsys, ["calibrate", "/nonexistent/x.csv"], "/nonexistent/x.csv")


def test_unreachable_scheduler(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    import dask

    f = tmp_path / "s.toml"
    f.write_text(f'output = "{tmp_path / "s.csv"}"\n[[grid]]\nphi = 0.55\ngamma_hat = 1e-3\n')
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        one_line_error(capsys, ["sweep", str(f), "--dry-run", "--no-progress",
                                "--scheduler", "tcp://127.0.0.1:9"], "127.0.0.1:9")


def test_params_mu_without_set_is_refused(capsys):
    one_line_error(capsys, ["params", "--mu", "0.3"], "--set")
    assert main(["params", "--set", "hertz-vdw", "--mu", "0.1"]) == 0


def test_demo_data_folder_must_exist(tmp_path, capsys):
    one_line_error(capsys, ["demo", str(tmp_path / "out"), "--data", str(tmp_path / "nope"),
                            "--skip-dem", "--skip-continuum"], "--data")
    assert not (tmp_path / "out").exists()     # refused before any work


def test_bad_number_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["eval", "zero", "1e-3"])
    assert exc.value.code == 2
    assert "invalid float value" in capsys.readouterr().err


def test_no_traceback_from_the_installed_command(tmp_path):
    r = subprocess.run([sys.executable, "-m", "cohesive_rheology.cli", "sweep",
                        str(tmp_path / "missing.toml")], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr and r.stdout == ""
    assert "missing.toml" in r.stderr
