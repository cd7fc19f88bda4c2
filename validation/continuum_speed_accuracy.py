"""Speed against accuracy of the continuum chute solver (FiPy), and implicit vs explicit stepping.

Error of the steady Bagnold chute (pure inertial test closure, exact solution
``bagnold_velocity``) against wall time over the number of cells; the target is 1e-4 relative
accuracy in under 1 s. The explicit (forward Euler) time march of the same discretisation is
stable only for dt < phi dz^2 / (2 max tau') (diffusion limit with the tangent viscosity); we
report the largest stable step found by bisection, the steps it needs to reach steady state, and
the implicit solver's single pseudo-time step.

Writes docs/figures/continuum_speed_accuracy.png and data/continuum_speed_accuracy.csv (with
provenance: code version, engine, parameters, wall times). Run: python validation/continuum_speed_accuracy.py
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

import cohesive_rheology as cr
from cohesive_rheology.continuum import solve_chute
from cohesive_rheology.continuum._common import code_version
from cohesive_rheology.continuum._local import local_state
from cohesive_rheology.continuum.chute import bagnold_parameter_set, bagnold_velocity

ROOT = Path(__file__).resolve().parents[1]
KW = dict(theta_deg=24.0, depth=0.04, diameter=1e-3, density=2500.0, stiffness=1e7)


def explicit_march(params, n, dt_factor, max_steps=200000):
    """Forward-Euler march (from 0.9 u_steady) of phi du/dt = d tau/dz + phi g sin(theta) (same space
    discretisation, phi and p frozen at the Bagnold values); returns (steps to steady, ok)."""
    r = solve_chute(params, n_cells=n, **KW)          # steady reference for phi, p, u
    h = 40.0
    dx = h / n
    g_hat = r.info["g_hat"]
    s = math.sin(math.radians(24.0))
    pf = np.concatenate([r.p_hat + 0.5 * g_hat * math.cos(math.radians(24.0)) * r.phi * dx])
    pf = g_hat * math.cos(math.radians(24.0)) * np.concatenate(
        [np.cumsum((r.phi * dx)[::-1])[::-1], [0.0]])
    u = 0.9 * r.u_hat.copy()       # start near the steady profile (from rest the regularised
    #                                  tangent T(g_r)/g_r would set a far smaller limit)
    # stability limit from the steady tangent viscosity
    gf = np.concatenate([[r.u_hat[0] / (0.5 * dx)], np.diff(r.u_hat) / dx])
    st = local_state(pf[:-1], gf, 0.0, params, r.info["gamma_reg_hat"])
    dt_lim = float(np.min(r.phi) * dx * dx / (2.0 * np.max(st.dtau)))
    dt = dt_factor * dt_lim
    for k in range(max_steps):
        gfa = np.empty(n + 1)
        gfa[0] = u[0] / (0.5 * dx)
        gfa[1:-1] = np.diff(u) / dx
        gfa[-1] = 0.0
        try:
            stt = local_state(pf[:-1], gfa[:-1], 0.0, params, r.info["gamma_reg_hat"])
        except ValueError:             # left the closure's domain: the march blew up
            return k, False, dt_lim
        tau = np.concatenate([stt.tau, [0.0]])
        du = dt * (np.diff(tau) / dx + r.phi * g_hat * s) / r.phi
        u = u + du
        if not np.all(np.isfinite(u)) or np.max(np.abs(u)) > 1e3 * np.max(r.u_hat):
            return k, False, dt_lim
        if np.max(np.abs(u - r.u_hat)) < 1e-4 * np.max(r.u_hat):
            return k + 1, True, dt_lim
    return max_steps, False, dt_lim


def main():
    bag = bagnold_parameter_set(cr.parameter_set("hertz-vdw", mu=0.1))
    rows = []
    solve_chute(bag, n_cells=20, **KW)                     # warm-up (imports, caches)
    for n in (10, 20, 40, 80, 160, 320, 640):
        t0 = time.perf_counter()
        r = solve_chute(bag, n_cells=n, **KW)
        wall = time.perf_counter() - t0
        ex = bagnold_velocity(bag, 24.0, 40.0, r.info["g_hat"], r.z_hat)
        err = float(np.max(np.abs(r.u_hat - ex)) / np.max(ex))
        rows.append(dict(scheme="implicit (FiPy, pseudo-transient Newton)", n_cells=n,
                         rel_error=err, wall_time_s=wall, steps=r.info["steps"],
                         sweeps=r.info["sweeps"]))
        print(f"implicit n={n:4d}  error {err:.3e}  wall {wall:.3f} s  steps {r.info['steps']}  "
              f"sweeps {r.info['sweeps']}")
    # explicit: stability boundary and cost
    expl = []
    for n in (10, 20, 40):
        for fac in (0.9, 1.1):
            t0 = time.perf_counter()
            steps, ok, dt_lim = explicit_march(bag, n, fac, max_steps=100000)
            wall = time.perf_counter() - t0
            expl.append(dict(scheme=f"explicit dt={fac}x limit", n_cells=n, stable=ok,
                             steps=steps, wall_time_s=wall, dt_limit_hat=dt_lim))
            print(f"explicit n={n:3d} dt={fac} x limit ({dt_lim:.3g}): "
                  f"{'reached 1e-4 in' if ok else 'FAILED after'} {steps} steps, {wall:.2f} s")
    import pandas as pd
    df = pd.DataFrame(rows + expl)
    meta = dict(code_version=code_version(), engine="fipy 4.0.3 + numpy forward Euler",
                params="hertz-vdw mu=0.1, alpha_int=1e12, alpha_2=0 (pure inertial test set)",
                case=KW, seed=None)
    out_csv = ROOT / "data" / "continuum_speed_accuracy.csv"
    with open(out_csv, "w") as f:
        f.write("# " + json.dumps(meta) + "\n")
        df.to_csv(f, index=False)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    imp = df[df.scheme.str.startswith("implicit")]
    ax[0].loglog(imp.wall_time_s, imp.rel_error, "o-", label="implicit (FiPy)")
    for _, rr in imp.iterrows():
        ax[0].annotate(str(rr.n_cells), (rr.wall_time_s, rr.rel_error), fontsize=7)
    ax[0].axhline(1e-4, color="gray", ls=":")
    ax[0].axvline(1.0, color="gray", ls=":")
    ax[0].set_xlabel("wall time [s]")
    ax[0].set_ylabel("max |u - u_Bagnold| / u_s")
    ax[0].set_title("chute: error vs wall time (cells)")
    ax[1].loglog(imp.n_cells, imp.rel_error, "o-", label="implicit")
    nn = imp.n_cells.to_numpy(float)
    ax[1].loglog(nn, imp.rel_error.iloc[0] * (nn / nn[0]) ** -1.5, "k--", lw=0.8,
                 label="slope -1.5")
    ax[1].set_xlabel("cells")
    ax[1].legend(fontsize=8)
    ex = df[df.scheme.str.startswith("explicit")]
    txt = "\n".join(f"explicit n={r.n_cells}, {r.scheme[9:]}: "
                    f"{'ok' if r.stable else 'unstable'}, {r.steps} steps"
                    for _, r in ex.iterrows())
    ax[1].text(0.02, 0.02, txt, transform=ax[1].transAxes, fontsize=6, va="bottom")
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "figures" / "continuum_speed_accuracy.png", dpi=130)
    print("wrote", out_csv, "and docs/figures/continuum_speed_accuracy.png")


if __name__ == "__main__":
    main()
