"""Smoke tests of the figure scripts of ``validation/figures/``: each one draws its figure from
the committed data (``data/dem``, ``data/fits``) into a temporary folder, so that a change of the
package that breaks a figure fails here instead of on the next redraw."""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("pandas")
pytest.importorskip("lmfit")

FIGURES = Path(__file__).resolve().parents[1] / "validation" / "figures"
#: every figure script, found by name as fig_all.py finds them
SCRIPTS = sorted(p.stem for p in FIGURES.glob("fig[0-9]*.py"))


@pytest.fixture(scope="module")
def figure_modules():
    """The figure folder on sys.path (the scripts import fig_common as their neighbour)."""
    sys.path.insert(0, str(FIGURES))
    yield
    sys.path.remove(str(FIGURES))


#: scripts of the folder that are not paper figures, with the test that runs each
OTHER_SCRIPTS = {
    "fig_common": "helpers, run by every figure script",
    "fig_all": "test_fig_all_draws_the_scripts below",
    "fig_well_posedness": "tests/test_closures_wellposed.py::test_figure_script_runs",
}


def test_every_script_of_the_folder_has_a_smoke_test():
    assert len(SCRIPTS) >= 8 and "fig01_pressure_regimes" in SCRIPTS
    found = {p.stem for p in FIGURES.glob("*.py")}
    assert found - set(SCRIPTS) == set(OTHER_SCRIPTS), "a new script needs a smoke test"


@pytest.mark.parametrize("name", SCRIPTS)
def test_figure_script_draws_its_png(name, tmp_path, figure_modules):
    importlib.import_module(name).main(tmp_path)
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs == [f"{name}.png"]
    # a drawn figure, not empty axes (three empty panels of 15 x 4.8 in. at 120 dpi: ~15 kB)
    assert (tmp_path / pngs[0]).stat().st_size > 30_000


def test_figure_script_runs_from_the_command_line(tmp_path):
    """As a script: its own sys.path and data paths, ``--out`` honoured."""
    script = FIGURES / "fig11_stress_ratio.py"
    subprocess.run([sys.executable, str(script), "--out", str(tmp_path)], check=True,
                   cwd=tmp_path, capture_output=True, timeout=600)
    assert (tmp_path / "fig11_stress_ratio.png").stat().st_size > 30_000


def test_fig_all_draws_the_scripts(tmp_path, figure_modules, monkeypatch):
    """fig_all finds every figure script and draws them (here two of them, for time)."""
    import fig_all

    assert fig_all.SCRIPTS == SCRIPTS
    monkeypatch.setattr(fig_all, "SCRIPTS", ["fig07_pressure_collapse", "fig09_cohesive_pressure"])
    fig_all.main(tmp_path)
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "fig07_pressure_collapse.png", "fig09_cohesive_pressure.png"]
