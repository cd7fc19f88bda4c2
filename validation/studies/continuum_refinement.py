"""Mesh refinement of the continuum solvers (docs/validation/continuum.md, "Refinement").

Chute (``chute``): ``solve_chute`` at N = 50 ... 1600 cells for three cases, each against
``chute_quadrature`` of the same model at the same points (n_nodes = 4800); error = max |u - u_q|
over the cell centres relative to max u_q, plug depth against the quadrature's.

Plane shear (``plane-shear``): ``solve_plane_shear_scaled`` at N = 25 ... 800 for the same three
material cases; the monotone ones stay homogeneous (exact at every N); the banding case
(Hookean mu = 0.1, Table I alpha_4 = 0.1, gradient length 2 d) is measured against the finest
mesh: velocity at the faces, selected stress, lever-rule band width.

Writes data/continuum_refinement_<part>.csv with provenance columns (code version, engine,
parameters, wall time) and prints the tables with observed orders log2(e_N / e_2N).

    python validation/studies/continuum_refinement.py chute [N ...] [case-prefix ...]
    python validation/studies/continuum_refinement.py plane-shear [N ...]
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

import cohesive_rheology as cr
from cohesive_rheology.continuum import chute_quadrature, solve_chute, solve_plane_shear_scaled
from cohesive_rheology.provenance import code_version

ROOT = Path(__file__).resolve().parents[2]
GEOM = dict(depth=0.04, diameter=1e-3, density=2500.0)
CHUTE_CASES = {
    "noncohesive (hertz-vdw, Bo*=0, 24 deg)":
        dict(set="hertz-vdw", stiffness=1e7, bond=0.0, theta_deg=24.0),
    "Hertz cohesive (hertz-vdw, Bo*=4e-6, 20 deg)":
        dict(set="hertz-vdw", stiffness=1e7, bond=4e-6, theta_deg=20.0),
    "Hookean cohesive (hookean-vdw, Bo*=4e-6, 20 deg)":
        dict(set="hookean-vdw", stiffness=1e4, bond=4e-6, theta_deg=20.0),
}
PS_CASES = {
    "noncohesive (hertz-vdw, Bo*=0)": dict(set="hertz-vdw", bond=0.0, p_hat=1e-4,
                                           gamma_mean=1e-4, gap_hat=40.0, xi_d=2.0),
    "Hertz cohesive (hertz-vdw, Bo*=1e-5)": dict(set="hertz-vdw", bond=1e-5, p_hat=6.8e-6,
                                                 gamma_mean=2e-4, gap_hat=100.0, xi_d=2.0),
    "Hookean cohesive (hookean-vdw, Bo*=1e-5)": dict(set="hookean-vdw", bond=1e-5,
                                                     p_hat=6.8e-6, gamma_mean=2e-4,
                                                     gap_hat=100.0, xi_d=2.0),
}


def orders(e):
    e = np.asarray(e, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.concatenate([[np.nan], np.log2(e[:-1] / e[1:])])


def chute(ns, out, only=None):
    rows = []
    for case, c in CHUTE_CASES.items():
        if only and not any(case.startswith(o) for o in only):
            continue
        ps = cr.parameter_set(c["set"], mu=0.1)
        kw = dict(GEOM, stiffness=c["stiffness"], bond=c["bond"], theta_deg=c["theta_deg"])
        for n in ns:
            t0 = time.perf_counter()
            r = solve_chute(ps, n_cells=n, **kw)
            wall = time.perf_counter() - t0
            q = chute_quadrature(ps, n_out=n, n_nodes=4800, **kw)
            err = float(np.max(np.abs(r.u_hat - q.u_hat)) / np.max(q.u_hat))
            d_r, d_q = r.plug_depth() / 1e-3, q.plug_depth() / 1e-3
            rows.append(dict(case=case, N=n, err_u=err, plug_depth_d=d_r, plug_depth_ref_d=d_q,
                             plug_rel_err=abs(d_r - d_q) / d_q if d_q > 0 else abs(d_r),
                             u_surface_rel_err=abs(r.surface_velocity / q.surface_velocity - 1),
                             steps=r.info["steps"], sweeps=r.info["sweeps"],
                             rate_residual=r.info["steady_residual"],
                             branch_faces_moved=r.info["branch_faces_moved"], wall_s=wall,
                             set=c["set"], mu=0.1, stiffness=c["stiffness"], bond=c["bond"],
                             theta_deg=c["theta_deg"], depth_m=GEOM["depth"],
                             diameter_m=GEOM["diameter"], density=GEOM["density"],
                             regularization=r.info["regularization"], engine="fipy",
                             reference="chute_quadrature n_nodes=4800",
                             code_version=code_version()))
            pd.DataFrame(rows).to_csv(out, index=False)         # progress survives a crash
            print(f"{case:48s} N={n:5d} err_u={err:.3e} plug={d_r:.5f} d (ref {d_q:.5f}) "
                  f"moved={r.info['branch_faces_moved']} {wall:.1f} s", flush=True)
    return pd.DataFrame(rows)


def plane_shear(ns):
    rows = []
    for case, c in PS_CASES.items():
        ps = cr.parameter_set(c["set"], mu=0.1)
        kw = {k: v for k, v in c.items() if k != "set"}
        res = []
        for n in ns:
            t0 = time.perf_counter()
            r = solve_plane_shear_scaled(ps, n_cells=n, **kw)
            res.append((r, time.perf_counter() - t0))
            print(f"{case:42s} N={n:4d} {r.info['steady_reason']} S={np.mean(r.s_hat):.9g} "
                  f"w={r.bands['width_high']:.5f} {res[-1][1]:.1f} s", flush=True)
        H, U = kw["gap_hat"], kw["gamma_mean"] * kw["gap_hat"]

        def faces(r):
            m = r.gamma_hat.size
            return np.linspace(0, H, m + 1), np.concatenate([[0.0],
                                                             np.cumsum(r.gamma_hat * H / m)])
        zr, ur = faces(res[-1][0])
        s_ref = float(np.mean(res[-1][0].s_hat))
        w_ref = res[-1][0].bands["width_high"]
        for n, (r, wall) in zip(ns, res):
            err = float(np.max(np.abs(np.interp(zr, *faces(r)) - ur)) / U)
            rows.append(dict(case=case, N=n, steady_reason=r.info["steady_reason"],
                             err_u_vs_finest=err,
                             S_rel_vs_finest=abs(float(np.mean(r.s_hat)) / s_ref - 1.0),
                             width_high_d=r.bands["width_high"],
                             width_err_vs_finest_d=abs(r.bands["width_high"] - w_ref),
                             n_interfaces=r.bands["n_interfaces"], wall_s=wall, set=c["set"],
                             mu=0.1, **kw, engine="fipy", code_version=code_version()))
    return pd.DataFrame(rows)


def main(argv):
    part = argv[0] if argv else "chute"
    out = ROOT / "data" / f"continuum_refinement_{part.replace('-', '_')}.csv"
    nums = [int(a) for a in argv[1:] if a.isdigit()]
    only = [a for a in argv[1:] if not a.isdigit()]        # case name prefixes
    if part == "chute":
        df = chute(nums or [50, 100, 200, 400, 800, 1600], out, only)
        key = "err_u"
    else:
        df = plane_shear(nums or [25, 50, 100, 200, 400, 800])
        key = "err_u_vs_finest"
    df.to_csv(out, index=False)
    for case, g in df.groupby("case", sort=False):
        print(f"\n{case}")
        o = orders(g[key].to_numpy())
        for (_, row), oo in zip(g.iterrows(), o):
            extra = (f" plug {row['plug_depth_d']:.5f} d (rel err {row['plug_rel_err']:.2e})"
                     if part == "chute" else f" S rel {row['S_rel_vs_finest']:.2e} width "
                     f"{row['width_high_d']:.4f} d")
            print(f"  N={int(row['N']):5d}  error {row[key]:.3e}  order "
                  f"{'' if math.isnan(oo) else f'{oo:.2f}'}{extra}")
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
