"""Figures of the closure model: the regime map and the curves of Figs. 1 and 11.

Needs matplotlib (``pip install "cohesive-rheology[plot]"``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import closures
from .closures import Regime
from .parameters import ParameterSet

__all__ = ["regime_map_figure", "model_curves_figure", "model_figures", "dem_points",
           "dem_figures", "PAPER_PHIS", "PAPER_BONDS"]

#: Volume fractions of the legend of Fig. 1.
PAPER_PHIS = (0.50, 0.55, 0.58, 0.60, 0.61, 0.614, 0.62, 0.63, 0.64)
#: Bond numbers of Figs. 1(a)-(c) and 11(a)-(c).
PAPER_BONDS = (0.0, 5e-6, 5e-5)

_REGIME_COLORS = {Regime.QUASISTATIC: "#4c72b0", Regime.INTERMEDIATE: "#dd8452",
                  Regime.INERTIAL: "#55a868", Regime.COHESIVE: "#c44e52"}


def _pyplot():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError('figures need matplotlib: pip install "cohesive-rheology[plot]"') from exc
    return plt


def _label(ps: ParameterSet) -> str:
    return f"{ps.name}, $\\mu$ = {ps.mu:g}"


def regime_map_figure(ps: ParameterSet, bonds=PAPER_BONDS, path: Path | None = None,
                      points=None):
    """Regime map (dominant term of Eq. 10) in the (gamma_hat, phi) plane for each Bo*.

    Parameters
    ----------
    ps : ParameterSet
        A complete parameter set.
    bonds : sequence of float
        Bond numbers, one panel each.
    path : Path, optional
        Where to save the PNG.
    points : pandas.DataFrame, optional
        DEM state points (columns phi, gamma_hat, bond) drawn as markers on their panel.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    g = np.logspace(-7, 0, 300)
    phi = np.linspace(0.50, 0.66, 241)
    G, P = np.meshgrid(g, phi)
    order = list(Regime)
    cmap = ListedColormap([_REGIME_COLORS[r] for r in order])
    fig, axes = plt.subplots(1, len(bonds), figsize=(4.2 * len(bonds), 3.8), sharey=True,
                             constrained_layout=True)
    axes = np.atleast_1d(axes)
    for ax, b in zip(axes, bonds):
        names = closures.regime(P, G, b, ps)
        idx = np.zeros(names.shape, dtype=int)
        for i, r in enumerate(order):
            idx[names == r.value] = i
        ax.pcolormesh(G, P, idx, cmap=cmap, vmin=-0.5, vmax=len(order) - 0.5, shading="auto")
        ax.axhline(ps.phi_c, color="k", lw=0.8, ls="--")
        if b > 0:
            ax.axvline(ps.alpha_4 * np.sqrt(b), color="k", lw=0.8, ls=":")
        if points is not None and len(points):
            sel = points[np.isclose(points["bond"], b, rtol=1e-6, atol=0)]
            ax.plot(sel["gamma_hat"], sel["phi"], "o", mfc="white", mec="k", ms=4,
                    label="DEM runs" if len(sel) else None)
        ax.set_xscale("log")
        ax.set_xlabel(r"$\hat\gamma$")
        ax.set_title(f"Bo* = {b:g}")
    axes[0].set_ylabel(r"$\phi$")
    handles = [Patch(color=_REGIME_COLORS[r], label=r.value) for r in order]
    if points is not None and len(points):
        from matplotlib.lines import Line2D
        handles.append(Line2D([], [], marker="o", ls="", mfc="white", mec="k",
                              label="DEM runs (data/dem)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False)
    fig.suptitle(f"Regime map of Eq. (10), {_label(ps)} "
                 r"(dashed: $\phi_c$; dotted: $\alpha_4\sqrt{Bo^*}$)")
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def model_curves_figure(ps: ParameterSet, quantity: str = "pressure", bonds=PAPER_BONDS,
                        phis=PAPER_PHIS, path: Path | None = None, points=None):
    """Model curves of Fig. 1 (``quantity="pressure"``) or Fig. 11 (``"stress_ratio"``).

    Parameters
    ----------
    ps : ParameterSet
    quantity : {"pressure", "stress_ratio"}
    bonds, phis : sequences of float
        One panel per Bo*, one line per phi.
    path : Path, optional
        Where to save the PNG.
    points : pandas.DataFrame, optional
        DEM points to overlay, with columns phi, gamma_hat, bond, and pressure / stress_ratio
        (and optional ``*_err`` columns).
    """
    plt = _pyplot()
    g = np.logspace(-6, -0.5, 200)
    fig, axes = plt.subplots(1, len(bonds), figsize=(4.2 * len(bonds), 3.8), sharey=True,
                             constrained_layout=True)
    axes = np.atleast_1d(axes)
    colors = plt.cm.viridis(np.linspace(0, 0.95, len(phis)))
    f = closures.pressure if quantity == "pressure" else closures.stress_ratio
    for ax, b in zip(axes, bonds):
        for c, phi in zip(colors, phis):
            ax.plot(g, f(phi, g, b, ps), color=c, label=f"{phi:g}")
            if points is not None and len(points):
                sel = points[(np.isclose(points["phi"], phi)) & np.isclose(points["bond"], b)]
                if len(sel):
                    err = sel.get(f"{quantity}_err")
                    ax.errorbar(sel["gamma_hat"], sel[quantity], yerr=err, fmt="o", color=c,
                                ms=4, capsize=2)
        ax.set_xscale("log")
        if quantity == "pressure":
            ax.set_yscale("log")
        ax.set_xlabel(r"$\hat\gamma$")
        ax.set_title(f"Bo* = {b:g}")
    scale = "p d/k" if ps.contact == "hookean" else "p/k"
    axes[0].set_ylabel(scale if quantity == "pressure" else r"$\eta = \tau/p$")
    axes[-1].legend(title=r"$\phi$", fontsize=7, loc="best")
    fig_no = "Fig. 1" if quantity == "pressure" else "Fig. 11"
    fig.suptitle(f"{fig_no} model curves, {_label(ps)}")
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def model_figures(ps: ParameterSet, outdir: Path) -> list[Path]:
    """Write the regime map and the Fig. 1 / Fig. 11 curves of one parameter set to ``outdir``."""
    plt = _pyplot()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    stem = f"{ps.name}_mu{ps.mu:g}"
    paths = [outdir / f"regime_map_{stem}.png", outdir / f"fig01_pressure_{stem}.png",
             outdir / f"fig11_stress_ratio_{stem}.png"]
    for fig in (regime_map_figure(ps, path=paths[0]),
                model_curves_figure(ps, "pressure", path=paths[1]),
                model_curves_figure(ps, "stress_ratio", path=paths[2])):
        plt.close(fig)
    return paths


def dem_points(data_dir: Path, ps: ParameterSet, n_particles: int = 2000):
    """Good DEM runs of ``data_dir/*.csv`` that match a parameter set's contact, cohesion, mu.

    Returns a pandas DataFrame (possibly empty), or None when pandas or the folder is missing.
    Failed and inhomogeneous runs (status != "ok") and sweep dry-run rows (engine ``"model"``,
    closure values) are left out.
    """
    data_dir = Path(data_dir)
    files = sorted(data_dir.glob("*.csv")) if data_dir.is_dir() else []
    if not files:
        return None
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover - calibration extra missing
        return None
    frames = [pd.read_csv(f) for f in files]
    df = pd.concat([f for f in frames if {"phi", "gamma_hat", "bond", "status"} <= set(f)],
                   ignore_index=True)
    cohesion = ("none", ps.cohesion)
    real = (df["engine"].astype(str) != "model") if "engine" in df else True  # no dry-run rows
    sel = df[real & (df["status"] == "ok") & np.isclose(df["mu"], ps.mu)
             & (df["contact"] == ps.contact)
             & df["cohesion"].isin(cohesion) & (df["n_particles"] == n_particles)]
    return sel.reset_index(drop=True)


def dem_figures(ps: ParameterSet, data_dir: Path, outdir: Path) -> list[Path]:
    """Regime map and Fig. 1 pressure curves with the project's DEM points (if any match)."""
    pts = dem_points(data_dir, ps)
    if pts is None or not np.any(pts["cohesion"] == ps.cohesion):
        return []  # no cohesive runs of this set's cohesion model
    plt = _pyplot()
    bonds = tuple(sorted(set(np.round(pts["bond"], 12))))[:4]
    phis = tuple(sorted(set(np.round(pts["phi"], 6))))
    stem = f"{ps.name}_mu{ps.mu:g}"
    paths = [Path(outdir) / f"regime_map_dem_{stem}.png",
             Path(outdir) / f"fig01_pressure_dem_{stem}.png"]
    fig = regime_map_figure(ps, bonds=bonds, path=paths[0], points=pts)
    plt.close(fig)
    fig = model_curves_figure(ps, "pressure", bonds=bonds, phis=phis, path=paths[1], points=pts)
    plt.close(fig)
    return paths
