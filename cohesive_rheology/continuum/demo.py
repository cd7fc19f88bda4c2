"""Demo of the continuum solvers: a cohesive chute profile and a plane-shear run near the
cohesive-to-inertial transition (steady banded state). ``run_demo(outdir) -> list[Path]``
(figures + CSV)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..parameters import parameter_set
from .chute import solve_chute
from .chute_reference import yield_plug_depth
from .plane_shear import equal_area_bands, flow_curve, solve_plane_shear_scaled

__all__ = ["run_demo"]


def run_demo(outdir: Path, *, n_cells: int = 100) -> list[Path]:
    """Write the demo figures (and the banded profile as CSV) into ``outdir``; return the paths.

    1. Chute, hertz-vdw mu = 0.1, theta = 20 deg, H = 40 d, Bo* = 0, 2e-6, 4e-6: velocity
       profiles with the near-surface plug, against the yield-criterion plug depth.
    2. Plane shear at imposed load p = 0.68 Bo* (Bo* = 1e-5) with the Table I (Hookean) value
       alpha_4 = 0.1 (with the Sec. VI value alpha_4 = 3 the flow curve is monotone, see
       docs/validation/continuum.md): the fixed-pressure flow curve with the equal-area stress, and
       the **steady** banded state reached by time integration from a perturbed homogeneous start
       (H = 100 d, U/H = 2e-4, xi = 2 d, ``n_cells`` cells; ~15-30 s). A run that does not reach
       a steady, linearly stable state raises :class:`ConvergenceError` (never plotted as one).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    ps = parameter_set("hertz-vdw", mu=0.1)
    kw = dict(theta_deg=20.0, depth=0.04, diameter=1e-3, density=2500.0, stiffness=1e7)
    fig, ax = plt.subplots(figsize=(4.5, 4))
    for bond in (0.0, 2e-6, 4e-6):
        r = solve_chute(ps, bond=bond, n_cells=200, **kw)
        r.plot(ax=ax, label=f"Bo*={bond:g}: plug {r.plug_depth() / 1e-3:.2f} d (yield "
                            f"{yield_plug_depth(ps, 20.0, r.info['g_hat'], bond):.2f} d)")
    ax.legend(fontsize=7)
    ax.set_title("chute, hertz-vdw mu=0.1, 20 deg, H=40 d", fontsize=9)
    p = outdir / "continuum_chute_plug.png"
    fig.tight_layout()
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)

    ps4 = dataclasses.replace(ps, alpha_4=0.1, name="hertz-vdw mu=0.1, alpha_4=0.1 (Table I)")
    bond, P, gm, H = 1e-5, 6.8e-6, 2e-4, 100.0
    greg = 1e-3 * gm
    r = solve_plane_shear_scaled(ps4, gap_hat=H, gamma_mean=gm, bond=bond, p_hat=P, xi_d=2.0,
                                 n_cells=n_cells, regularization=1e-3)
    ea = equal_area_bands(ps4, P, bond, greg, 1.6e-3)
    b = r.bands
    g = np.geomspace(2e-7, 1.6e-3, 400)
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.8))
    for a4, pset in ((3.0, ps), (0.1, ps4)):
        tau, _ = flow_curve(pset, g, bond, p_hat=P, gamma_reg=greg)
        ax[0].semilogx(g / gm, tau / P, label=f"alpha_4={a4:g}")
    ax[0].axhline(ea["S"] / P, color="k", ls="--", lw=0.8, label="equal area")
    s_p = r.selected_stress / P  # scaled: the run has no SI scales
    ax[0].axhline(s_p, color="r", ls=":", lw=1.0, label=f"selected S/p = {s_p:.4f}")
    ax[0].plot([b["gamma_low"] / gm, b["gamma_high"] / gm], [s_p] * 2, "ro",
               ms=4)
    ax[0].set_ylim(0.42, 0.50)
    ax[0].set_xlabel("gamma / gamma_mean")
    ax[0].set_ylabel("tau / p at fixed p = 0.68 Bo*")
    ax[0].legend(fontsize=7)
    ax[1].plot(r.gamma_hat / gm, r.z_hat / H, "r-")
    ax[1].set_xlabel("gamma / gamma_mean")
    ax[1].set_ylabel("z / H")
    ax[1].set_title(f"steady ({r.info['steady_reason']}), strain {r.info['strain']:.3g}, "
                    f"{r.info['wall_time_s']:.0f} s", fontsize=8)
    ax[2].plot(r.u_hat / (gm * H), r.z_hat / H, "b-", label="u / U")
    ax[2].plot(r.phi, r.z_hat / H, "g--", label="phi")
    ax[2].set_xlabel("u / U,  phi")
    ax[2].legend(fontsize=7)
    ax[2].set_title(f"flowing band {b['width_high']:.1f} d at {b['gamma_high'] / gm:.2f} gm, "
                    f"static {b['width_low']:.1f} d", fontsize=8)
    fig.suptitle("plane shear, hertz-vdw mu=0.1 with alpha_4=0.1 (modified), Bo*=1e-5, "
                 "H=100 d, U/H=2e-4, xi=2 d", fontsize=9)
    fig.tight_layout()
    p = outdir / "continuum_plane_shear_bands.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)
    p = outdir / "continuum_plane_shear_bands.csv"
    r.to_frame().to_csv(p, index=False)
    paths.append(p)
    return paths
