"""Shared helpers of the figure scripts validation/figures/fig*.py (the paper's figures, redrawn).

Every figure shows our DEM points (``data/dem/*.csv``, good rows only: status ok and homogeneous,
error bars = block-averaging standard errors) and model lines from two parameter sets:

* **fitted**: our free calibration of the N = 500 campaign
  (``data/fits/hookean-vdw-mu0.1-N500.json``), solid lines;
* **Table I**: the paper's constants, dashed; the transcription lost alpha_inert and alpha_coh2,
  so those two come from the completion fit (``...-tableI-completion.json``: fitted with every
  other Table I constant held), and the legend says so.

A figure for which no DEM rows exist yet draws the model lines only and says so in its title.
Each script writes its PNG into ``docs/figures/`` or the folder given with ``--out DIR``
(:func:`run`); ``python validation/figures/fig_all.py [--out DIR]`` draws them all.
"""

from __future__ import annotations

import argparse
import functools
import glob
import sys
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import cohesive_rheology as cr  # noqa: E402
from cohesive_rheology import calibration as cal  # noqa: E402

FIG_DIR = ROOT / "docs" / "figures"
#: the free fit drawn as "fitted" (N = 500: the complete campaign)
N_MAIN = 500
FIT_FILE = ROOT / "data" / "fits" / f"hookean-vdw-mu0.1-N{N_MAIN}.json"
#: Table I with alpha_inert and alpha_coh2 fitted, the other constants held
COMPLETION_FILE = ROOT / "data" / "fits" / "hookean-vdw-mu0.1-tableI-completion.json"
DATA_GLOB = str(ROOT / "data" / "dem" / "*.csv")
PHI_LIST = (0.52, 0.55, 0.57, 0.58, 0.59, 0.60, 0.605, 0.614, 0.62, 0.63, 0.64)


def dataset(n_particles: int | None = N_MAIN):
    """Good rows of mu = 0.1 Hookean runs (no cohesion or vdW) of one system size, seed replicas
    pooled and errors as the calibration uses them (:func:`calibration.replica_errors`); empty
    DataFrame if none.  Read once per process (fig_all draws every figure from one read)."""
    return _dataset(n_particles).copy()


@functools.cache
def _dataset(n_particles: int | None):
    import pandas as pd

    files = sorted(f for f in glob.glob(DATA_GLOB) if "dryrun" not in f)
    if not files:
        return pd.DataFrame(columns=["phi", "gamma_hat", "bond", "pressure", "pressure_err"])
    df = cal.load_dataset(files)
    good = cal.good_points(df, mu=0.1, contact="hookean", cohesion="vdw", n_particles=n_particles)
    # seed replicas pooled into one point each, with the honest error the fits use
    return cal.replica_errors(good, cr.parameter_set("hookean-vdw", 0.1))


#: a second system size shown with open symbols where it exists
N_OTHER = 2000


def dataset_other():
    """Good rows at N = N_OTHER (open symbols in the figures)."""
    return dataset(N_OTHER)


def all_rows():
    """All rows, failed ones included (for counting)."""
    import pandas as pd

    files = sorted(f for f in glob.glob(DATA_GLOB) if "dryrun" not in f)
    return cal.load_dataset(files) if files else pd.DataFrame()


def parameter_sets():
    """(fitted, table_i, note): the two line sets and the legend label of the second.

    fitted: our free fit at N = N_MAIN.  table_i: Table I with the two illegible constants from
    the completion fit (fitted with the other Table I constants held).
    """
    table = cr.parameter_set("hookean-vdw", 0.1)
    fitted = cal.fitted_parameter_set(FIT_FILE) if FIT_FILE.exists() else None
    note = "Table I"
    if COMPLETION_FILE.exists():
        table = cal.fitted_parameter_set(COMPLETION_FILE)
        note = "Table I (+ fitted alpha_inert, alpha_coh2)"
    return fitted, table, note


def has_all(ps, names) -> bool:
    return ps is not None and all(getattr(ps, n) is not None for n in names)


def colors(values):
    cmap = plt.get_cmap("viridis")
    vals = sorted(set(values))
    return {v: cmap(i / max(1, len(vals) - 1)) for i, v in enumerate(vals)}


def bond_panel(df, bond: float):
    """Rows of ``df`` at Bo* = ``bond``, their volume fractions (rounded to 1e-4; a default set
    when there are none, for model lines only) and a colour per volume fraction."""
    sub = df[np.isclose(df["bond"].astype(float), bond)] if len(df) else df
    phis = sorted(set(np.round(sub["phi"].astype(float), 4))) if len(sub) else []
    phis = phis or [0.55, 0.59, 0.614, 0.63]
    return sub, phis, colors(phis)


def at_phi(sub, phi: float):
    """Rows of ``sub`` at volume fraction ``phi`` (np.isclose)."""
    return sub[np.isclose(sub["phi"].astype(float), phi)] if len(sub) else sub


def nearest_phi(phi: float) -> float:
    return round(float(phi), 4)


def errorbar(ax, x, y, yerr, **kw):
    yerr = np.where(np.isfinite(yerr), yerr, 0.0)
    kw.setdefault("fmt", "o")
    kw.setdefault("ms", 4)
    kw.setdefault("capsize", 2)
    return ax.errorbar(x, y, yerr=yerr, **kw)


def title(ax, text: str, n_points: int) -> None:
    if n_points == 0:
        text += "\n(no DEM data yet: model lines only)"
    ax.set_title(text, fontsize=9)


def save(fig, name: str, out: Path = FIG_DIR) -> Path:
    """Write ``fig`` as ``out/name`` (folder created) and close it."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / name
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"wrote {path}")
    return path


def model_lines(ax, fn, xs, fitted, table, note, color, label=None):
    """Draw fn(x, ps) for the fitted (solid) and Table I (dashed) sets where they are complete.

    The lines carry no legend label (see :func:`style_legend`) unless ``label`` is given.
    """
    for ps, ls, lab in ((fitted, "-", "fitted"), (table, "--", note)):
        if ps is None:
            continue
        try:
            y = fn(xs, ps)
        except cr.MissingParameterError:
            continue
        ax.plot(xs, y, ls=ls, color=color, lw=1.2, label=(f"{label}, {lab}" if label else None))


def style_legend(ax, note, **kw):
    """Legend with the data labels plus one entry per line style."""
    from matplotlib.lines import Line2D

    h, lab = ax.get_legend_handles_labels()
    h += [Line2D([], [], color="k", ls="-"), Line2D([], [], color="k", ls="--")]
    lab += ["model, fitted (N = 500)", f"model, {note}"]
    kw.setdefault("fontsize", 6)
    ax.legend(h, lab, **kw)


def run(main: Callable[[Path], object]) -> None:
    """Run a figure script's ``main(out)`` with ``--out DIR`` from the command line (default
    ``docs/figures/``)."""
    doc = (sys.modules[main.__module__].__doc__ or "").strip().splitlines()
    ap = argparse.ArgumentParser(description=doc[0] if doc else None)
    ap.add_argument("--out", type=Path, default=FIG_DIR,
                    help=f"output folder (default {FIG_DIR.relative_to(ROOT)})")
    main(ap.parse_args().out)
