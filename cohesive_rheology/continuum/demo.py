"""Demo of the continuum solvers: a cohesive chute profile and a plane-shear run near the
cohesive-to-inertial transition. ``run_demo(outdir) -> list[Path]`` (figures + CSV)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..parameters import parameter_set
from .chute import solve_chute, yield_plug_depth
from .plane_shear import flow_curve, solve_plane_shear_scaled
from ._common import ConvergenceError

__all__ = ["run_demo"]


def run_demo(outdir: Path, *, max_strain: float = 1850.0) -> list[Path]:
    """Write the demo figures into ``outdir``; return their paths.

    1. Chute, hertz-vdw mu = 0.1, theta = 20 deg, H = 40 d, Bo* = 0, 2e-6, 4e-6: velocity
       profiles with the near-surface plug, against the yield-criterion plug depth.
    2. Plane shear at imposed load p = 0.68 Bo* (Bo* = 1e-5) with the Table I (Hookean) value
       alpha_4 = 0.1 (with the Sec. VI value alpha_4 = 3 the flow curve is monotone, see
       docs/continuum.md): the fixed-pressure flow curve and the shear-rate profile reached from a
       perturbed homogeneous start (H = 100 d, xi = 2 d), up to ``max_strain``.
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
    bond, P, gm = 1e-5, 6.8e-6, 2e-4
    g = np.geomspace(1e-8, 2e-3, 400)
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    for a4, pset in ((3.0, ps), (0.1, ps4)):
        tau, _ = flow_curve(pset, g, bond, p_hat=P)
        ax[0].semilogx(g, tau / P, label=f"alpha_4={a4:g}")
    ax[0].axvline(gm, color="gray", ls=":")
    ax[0].set_xlabel("gamma_hat")
    ax[0].set_ylabel("tau / p at fixed p = 0.68 Bo*")
    ax[0].legend(fontsize=8)
    try:
        r = solve_plane_shear_scaled(ps4, gap_hat=100.0, gamma_mean=gm, bond=bond, p_hat=P,
                                     xi_d=2.0, n_cells=100, regularization=1e-2,
                                     max_strain=max_strain, steady_tol=1e-5)
        z, gg, lab = r.z_hat, r.gamma_hat, f"steady ({r.info['steady_reason']})"
    except ConvergenceError as e:
        z, gg = e.state["z_hat"], e.state["gamma_hat"]
        lab = f"not yet steady at strain {e.state['strain']:.0f}"
    ax[1].plot(gg / gm, z, label=lab)
    ax[1].set_xlabel("gamma / gamma_mean")
    ax[1].set_ylabel("z / d")
    ax[1].legend(fontsize=8)
    ax[1].set_title("plane shear, xi = 2 d, N = 100", fontsize=9)
    fig.tight_layout()
    p = outdir / "continuum_plane_shear_bands.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)
    return paths
