"""The DEM part of ``cohesive-rheology demo`` writes its figure and data."""

from __future__ import annotations

import csv

import pytest


@pytest.mark.slow
def test_run_demo_writes_figure_and_data(tmp_path):
    from cohesive_rheology.dem.demo import run_demo

    paths = run_demo(tmp_path, quick=True)
    assert all(p.exists() for p in paths)
    assert any(p.suffix == ".png" for p in paths)
    rows = list(csv.DictReader(open(next(p for p in paths if p.suffix == ".csv"))))
    assert len(rows) >= 2
    for r in rows:
        # the built-in DEM sits within a factor 2 of the Hertz + vdW closure (Sec. VI)
        assert 0.5 < float(r["pressure"]) / float(r["closure_pressure"]) < 2.0
