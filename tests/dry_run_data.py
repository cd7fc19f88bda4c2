"""Sweep dry-run data for tests that check the calibration procedure on synthetic rows."""

from __future__ import annotations


def as_dem_rows(csv):
    """A copy of a dry run's CSV whose closure rows stand in for DEM rows.

    Dry-run rows (engine ``"model"``) never enter a fit; relabelling a copy's engine is the
    test's explicit way to run the procedure on synthetic data of a known parameter set.
    """
    import pandas as pd

    df = pd.read_csv(csv)
    assert (df["engine"] == "model").all()
    df["engine"] = "builtin"
    out = csv.with_name(csv.stem + "_as_dem.csv")
    df.to_csv(out, index=False)
    return out
