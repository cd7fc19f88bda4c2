"""A/B of the far pair list (docs/validation/dem.md, Speed): the kernels of a base revision with one
pair list against the working tree's near + far lists, in one process.

On the N = 2000 reference states of ``bench_dem.py`` (phi = 0.60, mu = 0.1, gamma_hat = 1e-3,
Hookean; no cohesion and vdW at Bo* = 5e-4) after 20000 shear steps, both versions' time loops
(``run_steps``, 2000 steps, list builds included) start from the same state (positions,
velocities, spins, springs, a fresh list build of each version), and their pair loops and list
builds run on that frozen state; every part is timed in turn within each round (interleaved,
the order reversed every other round), CPU time, best and median of the rounds.  Three
variants of the far loop are timed alone as well: the blocked scan / vdW block / scatter the
engine uses, a row-wise loop with i's force in registers skipping the pairs beyond d + s_max,
and a branch-free row-wise loop.

The base revision's ``_kernels.py`` (self-contained: numpy, numba) is extracted with
``git show`` and imported as a separate module.  Usage::

    python validation/ab_far_list.py [--base 9375077] [--rounds 11] [--steps 2000]
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cohesive_rheology.dem import Scene  # noqa: E402
from cohesive_rheology.dem.builtin import kernels as KB  # noqa: E402
from cohesive_rheology.dem.builtin.loop import OVERLAP_LIMIT  # noqa: E402
from cohesive_rheology.dem.builtin import (  # noqa: E402
    DEMState,
    advance,
    kernel_params,
    prepare,
)

REFERENCE = dict(phi=0.60, gamma_hat=1e-3, mu=0.1, contact="hookean", n_particles=2000, seed=1)
WORK = Path("/tmp/cohesive_rheology_ab_far_list")


def base_kernels(rev: str):
    """The ``_kernels`` module of git revision ``rev``, imported under another name."""
    WORK.mkdir(parents=True, exist_ok=True)
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:cohesive_rheology/dem/_kernels.py"],
                         check=True, capture_output=True, text=True).stdout
    path = WORK / f"kernels_{rev}.py"
    if not path.exists() or path.read_text() != src:
        path.write_text(src)
    # registered in sys.modules (and its folder on sys.path) before it runs, so that numba's
    # on-disk cache, which pickles the module name, can import it again in a later process
    if str(WORK) not in sys.path:
        sys.path.insert(0, str(WORK))
    spec = importlib.util.spec_from_file_location(f"kernels_{rev}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def far_rows(pos, fl_start, fl_j, L, offset, ham, d, s_min, s_max, force, branch_free):
    """Row-wise far loop (i's force in registers); ``branch_free``: compute every pair and
    zero the force beyond d + s_max instead of skipping it."""
    n = pos.shape[0]
    rc2 = (d + s_max) * (d + s_max)
    c6 = ham * d ** 6 / 6.0
    for i in range(n):
        k0 = fl_start[i]
        k1 = fl_start[i + 1]
        if k0 == k1:
            continue
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        fxi = 0.0
        fyi = 0.0
        fzi = 0.0
        for k in range(k0, k1):
            j = fl_j[k]
            dx, dy, dz = KB.min_image(xi - pos[j, 0], yi - pos[j, 1], zi - pos[j, 2], L, offset)
            r2 = dx * dx + dy * dy + dz * dz
            if branch_free or r2 < rc2:
                r = math.sqrt(r2)
                s = max(r - d, s_min)
                a = s + 2.0 * d
                b = s + d
                fn = -(c6 / (s * s * a * a * b * b * b)) / r
                if not (r2 < rc2):
                    fn = 0.0
                fx = fn * dx
                fy = fn * dy
                fz = fn * dz
                fxi += fx
                fyi += fy
                fzi += fz
                force[j, 0] -= fx
                force[j, 1] -= fy
                force[j, 2] -= fz
        force[i, 0] += fxi
        force[i, 1] += fyi
        force[i, 2] += fzi


def state_after(sc: Scene, steps: int) -> DEMState:
    """The reference state after ``steps`` shear steps (cached in /tmp between calls)."""
    f = WORK / f"state_{sc.cohesion}_{steps}.npz"
    if f.exists():
        with np.load(f) as z:
            return DEMState.from_arrays(sc, {k: z[k] for k in z.files})
    st = prepare(sc)
    advance(st, kernel_params(sc), sc.dt, steps, np.zeros(KB.N_ACC), 4)
    WORK.mkdir(parents=True, exist_ok=True)
    np.savez(f, **st.arrays())
    return st


def ab_scene(KM, label: str, sc: Scene, rounds: int, nstep: int, warm: int) -> dict:
    prm = kernel_params(sc)
    st = state_after(sc, warm)
    st.rebuild()
    n = st.n
    s = st.scratch
    cap = 20 * n
    M = dict(nl_start=np.zeros(n + 1, np.int64), nl_j=np.zeros(cap, np.int64), hist=np.zeros((cap, 3)),
             nb_start=np.zeros(n + 1, np.int64), nb_j=np.zeros(cap, np.int64), nb_hist=np.zeros((cap, 3)))
    # the base's one list from the same positions, springs carried over from the near list
    m = KM.build_neighbor_list(st.pos, st.L, st.sf[1], st.r_list, st.ncell, s["head"], s["nxt"],
                               s["stamp"], st.nl_start, st.nl_j, st.hist, M["nl_start"], M["nl_j"],
                               M["hist"])
    assert m == st.n_pairs, (m, st.n_pairs)
    vel_limit = max(2.0, 20.0 * st.gdot * st.L)
    base = {k: getattr(st, k).copy() for k in ("pos", "vel", "omega", "force", "torque", "disp", "sf",
                                               "nl_start", "nl_j", "hist", "fl_start", "fl_j")}

    def step_base():
        c = {k: v.copy() for k, v in base.items()}
        mm = {k: v.copy() for k, v in M.items()}
        t0 = time.process_time()
        out = KM.run_steps(c["pos"], c["vel"], c["omega"], c["force"], c["torque"], c["disp"],
                           mm["nl_start"], mm["nl_j"], mm["hist"], mm["nb_start"], mm["nb_j"],
                           mm["nb_hist"], s["head"], s["nxt"], s["stamp"], st.L, st.ncell, st.r_list,
                           st.skin, st.gdot, prm, sc.dt, nstep, c["sf"], np.zeros(KM.N_ACC),
                           OVERLAP_LIMIT, vel_limit, 4)
        t = time.process_time() - t0
        assert out[0] == KM.OK
        return t / nstep, c

    def step_new():
        c = {k: v.copy() for k, v in base.items()}
        t0 = time.process_time()
        out = KB.run_steps(c["pos"], c["vel"], c["omega"], c["force"], c["torque"], c["disp"],
                           c["nl_start"], c["nl_j"], c["hist"], c["fl_start"], c["fl_j"],
                           s["nb_start"], s["nb_j"], s["nb_hist"], s["nbf_start"], s["nbf_j"],
                           s["head"], s["nxt"], s["stamp"], st.L, st.ncell, st.r_list, st.r_near,
                           st.skin, st.gdot, prm, sc.dt, nstep, c["sf"], np.zeros(KB.N_ACC),
                           OVERLAP_LIMIT, vel_limit, 4)
        t = time.process_time() - t0
        assert out[0] == KB.OK
        return t / nstep, c

    fb, ib = KB.pair_scratch()
    pim = np.empty(m, np.int64)
    KM.pair_rows(M["nl_start"], n, pim)
    pin = np.empty(max(st.n_near, 1), np.int64)
    KB.pair_rows(st.nl_start, n, pin)
    pif = np.empty(max(st.n_far, 1), np.int64)
    KB.pair_rows(st.fl_start, n, pif)
    F = np.zeros((n, 3))
    T = np.zeros((n, 3))
    A = np.zeros(KB.N_ACC)
    hm = M["hist"].copy()
    hb = st.hist.copy()
    ham, smin, smax, d = prm[KB.P_HAM], prm[KB.P_SMIN], prm[KB.P_SMAX], prm[KB.P_DIAM]

    def rep(fn, k):
        def go():
            t0 = time.process_time()
            for _ in range(k):
                fn()
            return (time.process_time() - t0) / k
        return go

    parts = {
        "step_base": lambda: step_base()[0],
        "step_new": lambda: step_new()[0],
        "force_base": rep(lambda: KM._pair_forces(
            st.pos, st.vel, st.omega, M["nl_start"], M["nl_j"], hm, st.L, st.sf[1], st.gdot, prm,
            sc.dt, True, F, T, A, False, fb, ib, pim), 200),
        "force_new": rep(lambda: KB._pair_forces(
            st.pos, st.vel, st.omega, st.nl_start, st.nl_j, hb, st.fl_start, st.fl_j, st.L,
            st.sf[1], st.gdot, prm, sc.dt, True, F, T, A, False, fb, ib, pin, pif), 200),
        "build_base": rep(lambda: KM.build_neighbor_list(
            st.pos, st.L, st.sf[1], st.r_list, st.ncell, s["head"], s["nxt"], s["stamp"],
            M["nl_start"], M["nl_j"], M["hist"], M["nb_start"], M["nb_j"], M["nb_hist"]), 10),
        "build_new": rep(lambda: KB.build_neighbor_list(
            st.pos, st.L, st.sf[1], st.r_list, st.r_near, st.ncell, s["head"], s["nxt"], s["stamp"],
            st.nl_start, st.nl_j, st.hist, s["nb_start"], s["nb_j"], s["nb_hist"], s["nbf_start"],
            s["nbf_j"]), 10),
    }
    if st.n_far:
        parts.update({
            "far_blocked": rep(lambda: KB._far_forces(st.pos, st.fl_j, pif, st.n_far, st.L, st.sf[1],
                                                      ham, d, smin, smax, F, False, fb, ib,
                                                      *([0.0] * 9)), 200),
            "far_rows": rep(lambda: far_rows(st.pos, st.fl_start, st.fl_j, st.L, st.sf[1], ham, d,
                                             smin, smax, F, False), 200),
            "far_rows_branch_free": rep(lambda: far_rows(st.pos, st.fl_start, st.fl_j, st.L,
                                                         st.sf[1], ham, d, smin, smax, F, True), 200),
        })
    _, cb = step_base()
    _, cn = step_new()
    dpos = float(np.abs(cb["pos"] - cn["pos"]).max())
    times = {k: [] for k in parts}
    for r in range(rounds):
        for k in (list(parts) if r % 2 == 0 else list(parts)[::-1]):
            hm[:] = M["hist"]
            hb[:] = st.hist
            times[k].append(parts[k]() * 1e6)
    print(f"--- {label}: {m} pairs ({st.n_near} near, {st.n_far} far); the two time loops "
          f"agree to {dpos:.1e} d in position after {nstep} steps")
    out = {}
    for k, v in times.items():
        v = np.array(v)
        out[k] = (v.min(), float(np.median(v)))
        per = f"  ({v.min() * 1e3 / st.n_far:.2f} ns per far pair)" if k.startswith("far") else ""
        print(f"  {k:22s} best {v.min():8.1f} us   median {np.median(v):8.1f} us{per}")
    for what in ("step", "force", "build"):
        b, nw = out[f"{what}_base"], out[f"{what}_new"]
        print(f"  {what:6s} base / new: x{b[0] / nw[0]:.3f} (best), x{b[1] / nw[1]:.3f} (median)")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default="9375077", help="git revision with the one-list kernels")
    ap.add_argument("--rounds", type=int, default=11)
    ap.add_argument("--steps", type=int, default=2000, help="time-loop steps per timing")
    ap.add_argument("--warm", type=int, default=20000, help="shear steps before the state is frozen")
    args = ap.parse_args(argv)
    KM = base_kernels(args.base)
    print(f"A/B base {args.base} (one pair list) vs working tree (near + far lists), CPU time, "
          f"{args.rounds} interleaved rounds; load average {os.getloadavg()[0]:.2f}")
    for label, kw in (("none", {}), ("vdw", dict(cohesion="vdw", bond=5e-4))):
        ab_scene(KM, label, Scene(**REFERENCE, **kw), args.rounds, args.steps, args.warm)
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
