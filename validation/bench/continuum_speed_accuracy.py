"""Speed against accuracy of the continuum solvers (FiPy), and implicit vs explicit stepping.

Part 1, chute:
Error of the steady Bagnold chute (pure inertial test closure, exact solution
``bagnold_velocity``) against wall time over the number of cells; the target is 1e-4 relative
accuracy in under 1 s. The explicit (forward Euler) time march of the same discretisation is
stable only for dt < phi dz^2 / (2 max tau') (diffusion limit with the tangent viscosity); we
report the largest stable step found by bisection, the steps it needs to reach steady state, and
the implicit solver's single pseudo-time step.

Part 2, banding (plane shear, the case of validation/studies/continuum_plane_shear_bands.py:
xi = 2 d, H = 100 d): error of the steady banded state against the finest grid (N = 800) versus
wall time over the number of cells (the mesh series of data/continuum_plane_shear_bands.csv/.npz,
run first); over the time step: the error tolerance ``time_tol`` of the adaptive implicit steps and
fixed implicit steps (too large a fixed step damps the instability, which the solver's stability
check refuses, or fails in the band-forming transient); explicit forward Euler of the same
discretisation: its stability limit (grid mode k = 2/dz, diffusion by tau' and the 4th-order
gradient term) at the homogeneous and at the banded state, runs at 0.9x and 1.1x that limit,
and the steps it would need to reach steady state.

Writes docs/figures/continuum_speed_accuracy.png and data/continuum_speed_accuracy.csv,
data/continuum_speed_accuracy_banding.csv (with provenance: code version, engine, parameters,
wall times). Run: python validation/bench/continuum_speed_accuracy.py [--skip-chute]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")          # one core
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

import cohesive_rheology as cr
from cohesive_rheology.continuum import solve_chute
from cohesive_rheology.provenance import code_version
from cohesive_rheology.continuum._local import local_state
from cohesive_rheology.continuum.chute_reference import bagnold_parameter_set, bagnold_velocity

ROOT = Path(__file__).resolve().parents[2]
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


def chute_study():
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
    return fig, ax, df


# ---------------------------------------------------------------------------------------------
# banding (plane shear)
# ---------------------------------------------------------------------------------------------

BAND_CASE = dict(gap_hat=100.0, gamma_mean=2e-4, bond=1e-5, p_hat=6.8e-6)


def _ps4():
    return dataclasses.replace(cr.parameter_set("hertz-vdw", mu=0.1), alpha_4=0.1,
                               name="hertz-vdw mu=0.1 with alpha_4=0.1 (Table I value; modified)")


def _face_u(gamma, h):
    n = gamma.size
    return np.linspace(0.0, h, n + 1), np.concatenate([[0.0], np.cumsum(gamma * h / n)])


def _errors(gamma, s, ref_gamma, ref_s):
    """max |u - u_ref| / U (face velocities, interpolated to the reference faces), relative
    error of the selected stress, flowing-band width error / H."""
    from cohesive_rheology.continuum.plane_shear import band_analysis

    h, gm = BAND_CASE["gap_hat"], BAND_CASE["gamma_mean"]
    zf, uf = _face_u(gamma, h)
    zr, ur = _face_u(ref_gamma, h)
    eu = float(np.max(np.abs(np.interp(zr, zf, uf) - ur)) / (gm * h))
    es = float(abs(np.mean(s) / np.mean(ref_s) - 1.0))
    n, nr = gamma.size, ref_gamma.size
    w = band_analysis((np.arange(n) + 0.5) * h / n, gamma, h / n)["width_high"]
    wr = band_analysis((np.arange(nr) + 0.5) * h / nr, ref_gamma, h / nr)["width_high"]
    return eu, es, abs(w - wr) / h


def explicit_march_banding(law, g0, dx, kxi2, dt, n_steps, gm):
    """Forward Euler of d gamma/dt = d/dz[M dS/dz] (same finite volumes as the implicit
    solver). Returns (ok, steps done, max |gamma - g0| / gm at the end, wall per step)."""
    from cohesive_rheology.continuum.plane_shear import _mobility, _rate, _stress

    g = g0.copy()
    t0 = time.perf_counter()
    for k in range(n_steps):
        try:
            st = law(g)
        except ValueError:
            return False, k, math.inf, (time.perf_counter() - t0) / max(k, 1)
        g = g + dt * _rate(_stress(g, st, dx, kxi2), _mobility(st.phi), dx)
        if not np.all(np.isfinite(g)) or np.max(np.abs(g)) > 1e3 * gm:
            return False, k + 1, math.inf, (time.perf_counter() - t0) / (k + 1)
    return True, n_steps, float(np.max(np.abs(g - g0)) / gm), \
        (time.perf_counter() - t0) / n_steps


def banding_study():
    import pandas as pd

    from cohesive_rheology.continuum import ConvergenceError, solve_plane_shear_scaled
    from cohesive_rheology.continuum.plane_shear import _Law, explicit_stable_dt

    ps4 = _ps4()
    gm, h = BAND_CASE["gamma_mean"], BAND_CASE["gap_hat"]
    npz = ROOT / "data" / "continuum_plane_shear_bands.npz"
    csv = ROOT / "data" / "continuum_plane_shear_bands.csv"
    if not npz.exists():
        raise SystemExit("run validation/studies/continuum_plane_shear_bands.py first "
                         "(mesh series)")
    prof = np.load(npz)
    series = pd.read_csv(csv, comment="#")
    series = series[(series.model == "gradient") & (series.regularization == 1e-3)]
    nref = int(series.n_cells.max())
    rg, rs = prof[f"gradient_{nref}__gamma"], prof[f"gradient_{nref}__s"]
    rows = []
    print(f"banding: reference = gradient model, N = {nref} (wall "
          f"{float(series[series.n_cells == nref].wall_time_s.iloc[0]):.1f} s)")
    for _, r in series.iterrows():
        n = int(r.n_cells)
        if n == nref:
            continue
        eu, es, ew = _errors(prof[f"gradient_{n}__gamma"], prof[f"gradient_{n}__s"], rg, rs)
        rows.append(dict(study="cells", scheme="implicit adaptive (time_tol 1e-2)", n_cells=n,
                         time_tol=1e-2, fixed_dt_strain=None, err_u=eu, err_S=es, err_w=ew,
                         wall_time_s=float(r.wall_time_s), steps=int(r.steps), outcome="steady"))
        print(f"  cells N={n:4d}: |u-u_ref|/U {eu:.2e}  dS/S {es:.2e}  dw/H {ew:.2e}  "
              f"wall {r.wall_time_s:.1f} s  steps {int(r.steps)}")
    # time step: adaptive tolerance, and fixed implicit steps (N = 100)
    n = 100
    ref100 = solve_plane_shear_scaled(ps4, xi_d=2.0, n_cells=n, time_tol=1e-3, **BAND_CASE)
    for tol in (1e-1, 3e-2, 1e-2, 1e-3):
        t0 = time.perf_counter()
        r = ref100 if tol == 1e-3 else solve_plane_shear_scaled(ps4, xi_d=2.0, n_cells=n,
                                                                time_tol=tol, **BAND_CASE)
        wall = r.info["wall_time_s"] if tol == 1e-3 else time.perf_counter() - t0
        eu, es, ew = _errors(r.gamma_hat, r.s_hat, rg, rs)
        eu1, _, _ = _errors(r.gamma_hat, r.s_hat, ref100.gamma_hat, ref100.s_hat)
        rows.append(dict(study="time_tol", scheme="implicit adaptive", n_cells=n, time_tol=tol,
                         fixed_dt_strain=None, err_u=eu, err_S=es, err_w=ew,
                         err_u_same_mesh=eu1, wall_time_s=wall, steps=r.info["steps"],
                         outcome=f"steady ({r.bands['n_interfaces']} interface)"))
        print(f"  time_tol {tol:g}: |u-u_ref(N={nref})|/U {eu:.2e}, vs time_tol 1e-3 same mesh "
              f"{eu1:.2e}, wall {wall:.1f} s, steps {r.info['steps']}")
    for fdt in (10.0, 100.0, 1e6):
        t0 = time.perf_counter()
        try:
            r = solve_plane_shear_scaled(ps4, xi_d=2.0, n_cells=n, fixed_dt_strain=fdt,
                                         max_steps=400, **BAND_CASE)
            eu, es, ew = _errors(r.gamma_hat, r.s_hat, rg, rs)
            outcome, steps = "steady", r.info["steps"]
        except ConvergenceError as e:
            eu = es = ew = float("nan")
            outcome, steps = f"refused: {str(e)[:90]}", e.state.get("steps")
        wall = time.perf_counter() - t0
        rows.append(dict(study="fixed_dt", scheme="implicit fixed dt", n_cells=n, time_tol=None,
                         fixed_dt_strain=fdt, err_u=eu, err_S=es, err_w=ew, wall_time_s=wall,
                         steps=steps, outcome=outcome))
        print(f"  fixed dt = {fdt:g} strain: {outcome}; wall {wall:.1f} s, steps {steps}")
    # explicit forward Euler
    dx = h / n
    law = _Law(ps4, BAND_CASE["bond"], gm, 1e-3 * gm, n, BAND_CASE["p_hat"], None, True)
    kxi2 = ref100.info["K_hat"] * 4.0
    z = (np.arange(n) + 0.5) * dx
    g_hom = gm * (1 + 1e-2 * np.cos(np.pi * z / h))
    st_h = law(g_hom)
    st_b = law(ref100.gamma_hat)
    lim_h = explicit_stable_dt(st_h.dtau, st_h.phi, dx, kxi2)
    lim_b = explicit_stable_dt(st_b.dtau, st_b.phi, dx, kxi2)
    strain_needed = ref100.info["strain"]
    print(f"  explicit limit: homogeneous dt*gm = {lim_h * gm:.3e}, banded dt*gm = "
          f"{lim_b * gm:.3e} (static band tau' = {st_b.dtau.max():.3g})")
    cases = [("homogeneous start", g_hom, lim_h, 0.9, 20000),
             ("homogeneous start", g_hom, lim_h, 1.1, 20000),
             ("steady banded state", ref100.gamma_hat, lim_b, 0.9, 5000),
             ("steady banded state", ref100.gamma_hat, lim_b, 1.1, 5000),
             ("steady banded state", ref100.gamma_hat, lim_h, 0.9, 5000)]
    for name, g0, lim, fac, ns in cases:
        ok, k, dev, per = explicit_march_banding(law, g0, dx, kxi2, fac * lim, ns, gm)
        lab = f"{fac:g} x limit({'banded' if lim is lim_b else 'homogeneous'})"
        rows.append(dict(study="explicit", scheme=f"explicit {lab}", n_cells=n, time_tol=None,
                         fixed_dt_strain=fac * lim * gm, err_u=float("nan"),
                         err_S=float("nan"), err_w=float("nan"), wall_time_s=per * k,
                         steps=k, outcome=(f"stable over {k} steps (drift {dev:.1e} gm)"
                                           if ok else f"blew up after {k} steps"),
                         start=name))
        print(f"  explicit from {name}, dt = {lab}: "
              f"{'stable, drift %.1e gm over %d steps' % (dev, k) if ok else 'BLEW UP after %d steps' % k}"
              f" ({per * 1e6:.0f} us/step)")
    per = explicit_march_banding(law, ref100.gamma_hat, dx, kxi2, 0.9 * lim_b, 200, gm)[3]
    need = strain_needed / (0.9 * lim_b * gm)
    print(f"  explicit to steady state: strain {strain_needed:.3g} at dt*gm <= {lim_b * gm:.2e} "
          f"-> >= {need:.2e} steps, ~{need * per / 3600:.3g} h at {per * 1e6:.0f} us/step; "
          f"implicit: {ref100.info['steps']} steps, {ref100.info['wall_time_s']:.1f} s")
    rows.append(dict(study="explicit", scheme="explicit to steady (extrapolated)", n_cells=n,
                     time_tol=None, fixed_dt_strain=0.9 * lim_b * gm, err_u=float("nan"),
                     err_S=float("nan"), err_w=float("nan"), wall_time_s=need * per,
                     steps=need, outcome="not run: extrapolated from the per-step cost"))
    df = pd.DataFrame(rows)
    meta = dict(code_version=code_version(), engine="fipy implicit Newton / numpy forward Euler",
                params=ps4.name, case=BAND_CASE, xi_d=2.0, regularization=1e-3,
                reference=f"gradient model N={nref}", seed=None,
                machine="2-core box shared with other jobs; OMP/BLAS threads = 1")
    out = ROOT / "data" / "continuum_speed_accuracy_banding.csv"
    with open(out, "w") as f:
        f.write("# " + json.dumps(meta) + "\n")
        df.to_csv(f, index=False)
    np.savez_compressed(ROOT / "data" / "continuum_speed_accuracy_banding_history.npz",
                        strain=ref100.history["strain"], dt_strain=ref100.history["dt"],
                        spread=ref100.history["spread"], newton=ref100.history["newton"])
    return df, lim_h, lim_b, ref100.history


def main():
    import matplotlib
    matplotlib.use("Agg")
    import sys

    import matplotlib.pyplot as plt
    if "--skip-chute" in sys.argv:
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    else:
        fig, ax, _ = chute_study()
    fig.set_size_inches(9, 7.4)
    for a in ax:
        a.set_position([a.get_position().x0, 0.56, a.get_position().width, 0.38])
    bx = [fig.add_axes([0.08, 0.07, 0.38, 0.36]), fig.add_axes([0.58, 0.07, 0.38, 0.36])]
    df, lim_h, lim_b, hist = banding_study()
    c = df[df.study == "cells"]
    bx[0].loglog(c.wall_time_s, c.err_u, "o-", label="|u-u_ref|/U, cells")
    bx[0].loglog(c.wall_time_s, c.err_S, "s-", label="|S-S_ref|/S, cells")
    for _, r in c.iterrows():
        bx[0].annotate(str(r.n_cells), (r.wall_time_s, r.err_u), fontsize=7)
    t = df[(df.study == "time_tol") & (df.time_tol > 1e-3)]
    bx[0].loglog(t.wall_time_s, t.err_u_same_mesh, "^", color="C2",
                 label="N=100, time_tol 0.1/0.03/0.01: |u - u(tol 1e-3)|/U")
    bx[0].axvline(60.0, color="gray", ls=":")
    bx[0].set_xlabel("wall time [s] (shared 2-core box, 1 thread)")
    bx[0].set_ylabel("error vs N=800")
    bx[0].set_title("banding (xi = 2 d, H = 100 d): steady state vs finest grid", fontsize=8)
    bx[0].legend(fontsize=6)
    gm = BAND_CASE["gamma_mean"]
    bx[1].loglog(hist["strain"], hist["dt"], ".-", ms=3, label="implicit Newton, accepted dt "
                 "(time_tol 1e-3)")
    bx[1].axhline(lim_h * gm, color="C1", ls="--", label="explicit limit, homogeneous state")
    bx[1].axhline(lim_b * gm, color="C3", ls="--", label="explicit limit, banded state")
    bx[1].set_xlabel("strain gamma_mean t")
    bx[1].set_ylabel("time step x gamma_mean")
    e = df[df.study == "explicit"]
    f = df[df.study == "fixed_dt"]
    txt = []
    for _, r in e.iterrows():
        if "extrapolated" in r.scheme:
            txt.append(f"explicit to steady: >= {r.steps:.2g} steps, ~{r.wall_time_s / 3600:.2g} h")
        else:
            txt.append(f"{r.scheme[9:]}, {r.start}: {str(r.outcome).split(' (')[0]}")
    for _, r in f.iterrows():
        o = str(r.outcome)
        short = ("refused: linearly unstable" if "unstable" in o else
                 "Newton fails in the transient" if "failed" in o else
                 "not steady in 400 steps" if "no steady" in o else o[:30])
        txt.append(f"implicit fixed dt={r.fixed_dt_strain:g}/gm: {short}")
    bx[1].text(0.02, 0.98, "\n".join(txt), fontsize=5.5, va="top", transform=bx[1].transAxes)
    bx[1].legend(fontsize=6, loc="lower right")
    bx[1].set_title("time step: implicit (adaptive) vs explicit stability limit", fontsize=8)
    fig.savefig(ROOT / "docs" / "figures" / "continuum_speed_accuracy.png", dpi=130)
    print("wrote data/continuum_speed_accuracy*.csv and docs/figures/continuum_speed_accuracy.png")


if __name__ == "__main__":
    main()
