"""Speed of the built-in DEM engine against LAMMPS (issue 3 speed benchmark, issue 4 speed table).

Part 1, the reference scene of issue 3: N = 2000, phi = 0.60, mu = 0.1, gamma_hat = 1e-3,
Hookean, (a) no cohesion and (b) vdW at Bo* = 5e-4.  Both engines run the same fixed number of
shear steps from the same packing, one after the other in this process, through the public
``run(..., engine=...)``; the figure of merit is particle-steps per second of the shear part
(``ShearResult.particle_steps_per_s``, sampling included).  For LAMMPS the pure loop rate that
LAMMPS itself reports ("Loop time" in log.lammps) is printed too, and for both engines the rate
per CPU second of this process (LAMMPS runs in-process on one rank), which other load on a
shared machine disturbs less.  Then the cost of cohesion: (a) vdW scene / no-cohesion scene
(physics included: the cohesive scene has about twice the contacts) and (b) vdW on / off on the
same configuration (both engines from the prepared packing; the built-in engine also from the
cohesive state after the shear steps, and its force loop alone on that frozen state).  Targets
(issue 3): ratio builtin / LAMMPS >= 1.0 for both scenes on one core (aim 1.5), and the built-in
engine's cost with cohesion within 1.3x of its cost without.

Profile (``--part profile``): the built-in engine's time step taken apart on the state after the
reference run (force loop, list traversal, vdW force, spring updates, list build and its
frequency, integration with the Lees-Edwards shift and wrap, sampling), CPU time.

Part 2, the speed table of issue 4: particle-steps per second for N = 1000 ... 64000 (periodic
tilings of prepared packings at phi = 0.60), built-in engine on one core, LAMMPS on 1 and 2 MPI
ranks, a few hundred steps each; figure of cost per particle-step against N.

Outputs: ``data/bench_dem_reference.csv``, ``data/bench_dem_profile.csv``,
``data/bench_dem_scaling.csv`` (with provenance: code version, LAMMPS version, load average,
date) and ``docs/figures/dem_speed_scaling.png``.

Usage::

    python validation/bench/bench_dem.py                 # both parts
    python validation/bench/bench_dem.py --part reference --steps 20000
    python validation/bench/bench_dem.py --part profile
    python validation/bench/bench_dem.py --part scaling --n-max 64000 --scaling-steps 300

The machine should be otherwise idle: the numbers are wall-clock rates.
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import os
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
# benchmark the working tree, not an installed copy of the package
sys.path.insert(0, str(ROOT))
REF_CSV = ROOT / "data" / "bench_dem_reference.csv"
SCALING_CSV = ROOT / "data" / "bench_dem_scaling.csv"
PROFILE_CSV = ROOT / "data" / "bench_dem_profile.csv"
FIGURE = ROOT / "docs" / "figures" / "dem_speed_scaling.png"
WORK = Path("/tmp/cohesive_rheology_bench")

REFERENCE = dict(phi=0.60, gamma_hat=1e-3, mu=0.1, contact="hookean", n_particles=2000, seed=1)


def _provenance() -> dict:
    from cohesive_rheology.dem.lammps import lammps_info
    from cohesive_rheology.provenance import code_version

    info = lammps_info()
    return {
        "code_version": code_version(),
        "lammps_version": info["lammps_version"],
        "loadavg_1min": os.getloadavg()[0],
        "cpu_count": os.cpu_count(),
        "date_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }


def _lammps_loop_rate(workdir: Path, cpu: bool = False) -> float:
    """Particle-steps/s of LAMMPS's shear runs from log.lammps: particle-steps over the summed
    'Loop time' (wall), or with ``cpu`` over the loop's CPU time ('Loop time' times the
    '% CPU use' LAMMPS prints after it)."""
    txt = (workdir / "log.lammps").read_text()
    loops = re.findall(
        r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms"
        r"(?:.*?\n([0-9.]+)% CPU use)?", txt, flags=re.S
    )
    tot_t = tot_ps = 0.0
    for t, _p, steps, atoms, use in loops:
        if int(steps) == 0:
            continue
        frac = float(use) / 100.0 if (cpu and use) else 1.0
        tot_t += float(t) * frac
        tot_ps += int(steps) * int(atoms)
    return tot_ps / tot_t if tot_t > 0 else float("nan")


def _write(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {path}")


# ---------------------------------------------------------------------------- part 1
def _copy_state(sc, src):
    """A copy of the state ``src`` (positions, velocities, spins, spring history, LE offset)
    for ``sc``, with the pair list rebuilt for ``sc``'s interaction range and forces computed."""
    from cohesive_rheology.dem.builtin import kernels as K
    from cohesive_rheology.dem.builtin import DEMState, kernel_params

    a = dict(src.arrays())
    scal = np.array(a["scalars"], float)
    scal[2] = sc.r_cut + src.skin
    scal[4] = max(1, int(src.L / scal[2]))
    a["scalars"] = scal
    st = DEMState.from_arrays(sc, a)
    st.rebuild()
    K.compute_forces(st.pos, st.vel, st.omega, st.nl_start, st.nl_j, st.hist, st.fl_start,
                     st.fl_j, st.L, st.sf[1], st.gdot, kernel_params(sc), sc.dt, False, st.force,
                     st.torque, np.zeros(K.N_ACC), False)
    return st


def _pair_loop(state, prm, dt, update_hist=True, do_acc=False, nl=None, fl=None):
    """A callable that runs the pair loop of the time loop alone (``_kernels._pair_forces``,
    with its scratch arrays and the row of every pair prepared once, as ``run_steps`` holds
    them) on the frozen ``state``'s near and far lists, or on the near list
    ``nl = (nl_start, nl_j, hist)`` and the far list ``fl = (fl_start, fl_j)``; forces and
    torques go to throw-away arrays."""
    from cohesive_rheology.dem.builtin import kernels as K

    start, nl_j, hist = (state.nl_start, state.nl_j, state.hist) if nl is None else nl
    fstart, fl_j = (state.fl_start, state.fl_j) if fl is None else fl
    f = np.zeros_like(state.force)
    t = np.zeros_like(state.torque)
    a = np.zeros(K.N_ACC)
    fb, ib = K.pair_scratch()
    pi = np.empty(max(int(start[-1]), 1), np.int64)
    K.pair_rows(start, state.n, pi)
    fpi = np.empty(max(int(fstart[-1]), 1), np.int64)
    K.pair_rows(fstart, state.n, fpi)

    def go():
        K._pair_forces(state.pos, state.vel, state.omega, start, nl_j, hist, fstart, fl_j,
                       state.L, state.sf[1], state.gdot, prm, dt, update_hist, f, t, a, do_acc,
                       fb, ib, pi, fpi)
    return go


def _builtin_steps_rate(sc, make, steps: int, repeats: int) -> tuple[float, float]:
    """Best-of particle-steps per CPU second of the built-in time loop (``advance``) over
    ``steps`` steps from the state ``make()`` returns, and the coordination number at the end."""
    from cohesive_rheology.dem.builtin import kernels as K
    from cohesive_rheology.dem.builtin import observables as obs
    from cohesive_rheology.dem.builtin import advance, kernel_params

    prm = kernel_params(sc)
    best = 0.0
    z = 0.0
    for _ in range(repeats):
        st = make()
        acc = np.zeros(K.N_ACC)
        t0 = time.process_time()
        advance(st, prm, sc.dt, steps, acc, 4)
        best = max(best, sc.n_particles * steps / (time.process_time() - t0))
        z = obs.contact_numbers(st)["coordination"]
    return best, z


def same_configuration(sc_vdw, sc_none, pos0, st_sheared, steps: int, repeats: int,
                       wd: Path) -> dict:
    """Cost of the cohesion model itself, the vdW force on (Bo* = 5e-4, cut-off s_max) against
    off (no cohesion) on the SAME configuration, over ``steps`` steps:

    * both engines from the prepared packing ``pos0`` at rest (LAMMPS can only be started from
      positions with a zero Lees-Edwards offset);
    * the built-in engine alone from the cohesive state ``st_sheared`` (the vdW scene after the
      benchmark's shear steps: positions, velocities, spins, springs and LE offset).
    """
    from cohesive_rheology.dem import run
    from cohesive_rheology.dem.builtin import make_state

    out = {}
    on0, z_on0 = _builtin_steps_rate(sc_vdw, lambda: make_state(sc_vdw, pos0), steps, repeats)
    off0, z_off0 = _builtin_steps_rate(sc_none, lambda: make_state(sc_none, pos0), steps, repeats)
    strain = steps / sc_vdw.steps_per_strain
    loops = {}
    for label, sc in (("on", sc_vdw), ("off", sc_none)):
        best = 0.0
        for _ in range(repeats):
            run(sc, strain=strain, average_strain=strain / 2, engine="lammps", progress=False,
                workdir=wd / label, positions=pos0)
            best = max(best, _lammps_loop_rate(wd / label, cpu=True))
        loops[label] = best
    on1, z_on1 = _builtin_steps_rate(sc_vdw, lambda: _copy_state(sc_vdw, st_sheared), steps, repeats)
    off1, z_off1 = _builtin_steps_rate(sc_none, lambda: _copy_state(sc_none, st_sheared), steps,
                                       repeats)
    out.update(
        samecfg_steps=steps,
        builtin_packing_vdw_on=on0, builtin_packing_vdw_off=off0,
        builtin_packing_cost_on_over_off=off0 / on0,
        lammps_packing_vdw_on=loops["on"], lammps_packing_vdw_off=loops["off"],
        lammps_packing_cost_on_over_off=loops["off"] / loops["on"],
        packing_z_end_on=z_on0, packing_z_end_off=z_off0,
        builtin_sheared_vdw_on=on1, builtin_sheared_vdw_off=off1,
        builtin_sheared_cost_on_over_off=off1 / on1,
        sheared_z_end_on=z_on1, sheared_z_end_off=z_off1,
    )
    return out


def _force_loop_on_off(sc_vdw, sc_none, st) -> dict:
    """Force loop alone on the frozen configuration ``st`` (vdW scene): vdW on with its pair
    list, vdW off on the same list (the force arithmetic) and off with the contact-only list."""
    from cohesive_rheology.dem.builtin import kernel_params

    def t_forces(state, prm, reps=200):
        """CPU time of the pair loop alone (as the time loop runs it), best of 5."""
        go = _pair_loop(state, prm, sc_vdw.dt)
        h0 = state.hist.copy()
        best = 1e30
        for _ in range(5):
            t0 = time.process_time()
            for _ in range(reps):
                go()
            best = min(best, (time.process_time() - t0) / reps)
        state.hist[:] = h0
        return best

    prm_on = kernel_params(sc_vdw)
    prm_off = kernel_params(sc_none)
    on = t_forces(st, prm_on)
    off_same_list = t_forces(st, prm_off)
    off = t_forces(_copy_state(sc_none, st), prm_off)
    return {"force_on_us": on * 1e6, "force_off_same_list_us": off_same_list * 1e6,
            "force_off_us": off * 1e6}


def reference(steps: int, repeats: int = 2, samecfg_steps: int = 200) -> list[dict]:
    from cohesive_rheology.dem import Scene, run
    from cohesive_rheology.dem.builtin import kernels as K
    from cohesive_rheology.dem.builtin import advance, kernel_params, prepare

    rows = []
    load0 = os.getloadavg()
    prov = _provenance()
    # warm-up: numba compilation (cached) and LAMMPS library load stay out of the timings
    tiny = Scene(phi=0.6, gamma_hat=1e-2, n_particles=200, cohesion="vdw", bond=5e-4)
    run(tiny, strain=0.05, average_strain=0.05, progress=False)
    run(tiny.replace(cohesion="none", bond=0.0), strain=0.05, average_strain=0.05, progress=False)
    print(f"reference scene {REFERENCE}, {steps} shear steps each, best of {repeats}; "
          f"load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} at the start")
    print(
        f"{'scene':10s} {'builtin':>14s} {'LAMMPS run()':>14s} {'LAMMPS loop':>14s} "
        f"{'ratio':>7s} {'ratio(loop)':>11s}   (particle-steps/s)"
    )
    rates = {}
    cpu_rates = {}
    scenes = {}
    for label, kw in (("none", {}), ("vdw", dict(cohesion="vdw", bond=5e-4))):
        sc = Scene(**REFERENCE, **kw)
        scenes[label] = sc
        c0 = time.process_time()
        pos = np.array(prepare(sc).pos)
        cpu_prep = time.process_time() - c0  # the built-in run() prepares the same packing
        strain = steps / sc.steps_per_strain
        wd = WORK / f"reference_{label}"
        # best of `repeats` alternating runs: on a shared machine the fastest run is the one
        # least disturbed by other processes.  Besides the wall-clock rates (the figure of
        # merit), rates per CPU second of this process (LAMMPS runs in-process on one rank)
        # are less sensitive to other load: the numbers a quiet machine would give.
        rb = rl = loop = cb_ = cl_ = cloop = 0.0
        for _ in range(repeats):
            c0 = time.process_time()
            res_b = run(
                sc, strain=strain, average_strain=strain / 2, engine="builtin", progress=False
            )
            c1 = time.process_time()
            res_l = run(
                sc,
                strain=strain,
                average_strain=strain / 2,
                engine="lammps",
                progress=False,
                workdir=wd,
                positions=pos,
            )
            c2 = time.process_time()
            ps = sc.n_particles * res_b.steps
            rb = max(rb, res_b.particle_steps_per_s)
            rl = max(rl, res_l.particle_steps_per_s)
            loop = max(loop, _lammps_loop_rate(wd))
            cb_ = max(cb_, ps / (c1 - c0 - cpu_prep))
            cl_ = max(cl_, sc.n_particles * res_l.steps / (c2 - c1))
            cloop = max(cloop, _lammps_loop_rate(wd, cpu=True))
        rates[label] = (rb, rl, loop)
        cpu_rates[label] = (cb_, cl_, cloop)
        print(f"{label:10s} {rb:14.4g} {rl:14.4g} {loop:14.4g} {rb / rl:7.2f} {rb / loop:11.2f}"
              f"   wall clock", flush=True)
        print(f"{'':10s} {cb_:14.4g} {cl_:14.4g} {cloop:14.4g} {cb_ / cl_:7.2f} {cb_ / cloop:11.2f}"
              f"   per CPU second", flush=True)
        rows.append(
            dict(
                scene=label,
                bond=sc.bond,
                steps=res_b.steps,
                n_particles=sc.n_particles,
                builtin_particle_steps_per_s=rb,
                lammps_particle_steps_per_s=rl,
                lammps_loop_particle_steps_per_s=loop,
                ratio_builtin_over_lammps=rb / rl,
                ratio_builtin_over_lammps_loop=rb / loop,
                builtin_cpu_particle_steps_per_s=cb_,
                lammps_cpu_particle_steps_per_s=cl_,
                lammps_loop_cpu_particle_steps_per_s=cloop,
                ratio_cpu_builtin_over_lammps=cb_ / cl_,
                ratio_cpu_builtin_over_lammps_loop=cb_ / cloop,
                builtin_p=res_b.pressure,
                lammps_p=res_l.pressure,
                builtin_z=res_b.coordination,
                lammps_z=res_l.coordination,
                best_of=repeats,
                **prov,
            )
        )
    cb = rates["none"][0] / rates["vdw"][0]
    cl = rates["none"][1] / rates["vdw"][1]
    cll = rates["none"][2] / rates["vdw"][2]
    ccb = cpu_rates["none"][0] / cpu_rates["vdw"][0]
    ccl = cpu_rates["none"][1] / cpu_rates["vdw"][1]
    ccll = cpu_rates["none"][2] / cpu_rates["vdw"][2]
    print(f"(a) cost vdW scene / no-cohesion scene (physics included: Z "
          f"{rows[1]['builtin_z']:.2f} vs {rows[0]['builtin_z']:.2f}): builtin {cb:.2f}x "
          f"(target <= 1.3x), LAMMPS {cl:.2f}x (loop {cll:.2f}x); per CPU second: builtin "
          f"{ccb:.2f}x, LAMMPS {ccl:.2f}x (loop {ccll:.2f}x)")
    # (b) the cohesion model itself: the same configuration with the vdW force on and off
    sc_v, sc_n = scenes["vdw"], scenes["none"]
    st = prepare(sc_v)
    pos0 = np.array(st.pos)
    advance(st, kernel_params(sc_v), sc_v.dt, steps, np.zeros(K.N_ACC), 4)
    same = same_configuration(sc_v, sc_n, pos0, st, samecfg_steps, repeats,
                              WORK / "same_configuration")
    fl = _force_loop_on_off(sc_v, sc_n, st)
    same.update(fl)
    print(f"(b) cost vdW on / off on the same configuration, {samecfg_steps} steps (per CPU second):")
    print(f"    from the prepared packing at rest: builtin "
          f"{same['builtin_packing_cost_on_over_off']:.2f}x, LAMMPS (loop) "
          f"{same['lammps_packing_cost_on_over_off']:.2f}x (Z at the end "
          f"{same['packing_z_end_on']:.2f} on, {same['packing_z_end_off']:.2f} off)")
    print(f"    from the cohesive state after {steps} steps (Z {same['sheared_z_end_on']:.2f} on, "
          f"{same['sheared_z_end_off']:.2f} off at the end): builtin "
          f"{same['builtin_sheared_cost_on_over_off']:.2f}x (LAMMPS cannot be started from a "
          "sheared Lees-Edwards offset through the backend)")
    print(f"    force loop alone on that frozen configuration (CPU time): vdW on "
          f"{fl['force_on_us']:.0f} us, off with the same pair list "
          f"{fl['force_off_same_list_us']:.0f} us ({fl['force_on_us'] / fl['force_off_same_list_us']:.2f}x: "
          f"the force arithmetic), off with the contact-only list {fl['force_off_us']:.0f} us "
          f"({fl['force_on_us'] / fl['force_off_us']:.2f}x: arithmetic + pairs inside s_max)")
    print("anchor: issue 3 targets ratio >= 1.0 (aim 1.5) for both scenes on one core, "
          "and the builtin cost with cohesion within 1.3x of the cost without")
    load1 = os.getloadavg()
    print(f"load average at the end {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    for r in rows:
        r["builtin_cost_vdw_over_none"] = cb
        r["lammps_cost_vdw_over_none"] = cl
        r["lammps_loop_cost_vdw_over_none"] = cll
        r["builtin_cpu_cost_vdw_over_none"] = ccb
        r["lammps_cpu_cost_vdw_over_none"] = ccl
        r["lammps_loop_cpu_cost_vdw_over_none"] = ccll
        r.update(same)
        r["loadavg_1min_start"] = load0[0]
        r["loadavg_1min_end"] = load1[0]
    _write(REF_CSV, rows)
    return rows


# ---------------------------------------------------------------------------- profile
def profile(steps: int) -> list[dict]:
    """Step-by-step cost of the built-in engine on the two reference scenes, measured on the
    state each reaches after ``steps`` shear steps (CPU time, best of several, so that other
    processes on a shared machine disturb it less).  Prints and returns the breakdown."""
    from numba import njit

    from cohesive_rheology.dem import Scene
    from cohesive_rheology.dem.builtin import kernels as K
    from cohesive_rheology.dem.builtin import DEMState, advance, kernel_params, prepare
    from cohesive_rheology.dem.builtin import observables as obs
    from cohesive_rheology.dem.builtin.layout import COH_NONE

    @njit(cache=True, error_model="numpy", fastmath={"contract"})
    def traverse(pos, nl_start, nl_j, L, offset, rc2, d2):
        """Minimum image and r^2 of every listed pair (the list traversal alone)."""
        s = 0.0
        nin = 0
        nc = 0
        for i in range(pos.shape[0]):
            xi = pos[i, 0]
            yi = pos[i, 1]
            zi = pos[i, 2]
            for k in range(nl_start[i], nl_start[i + 1]):
                j = nl_j[k]
                dx, dy, dz = K.min_image(xi - pos[j, 0], yi - pos[j, 1], zi - pos[j, 2], L, offset)
                r2 = dx * dx + dy * dy + dz * dz
                s += r2
                nin += 1 if r2 < rc2 else 0
                nc += 1 if r2 < d2 else 0
        return s, nin, nc

    def sublist(st, kind_of, kind):
        """The near pairs whose kind (0 touching, 1 inside r_c, 2 skin only) is ``kind``, as a
        CSR list with their springs."""
        keep = kind_of[: st.n_near] == kind
        rows = np.repeat(np.arange(st.n), np.diff(st.nl_start))
        counts = np.bincount(rows[keep], minlength=st.n)
        start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        return start, st.nl_j[: st.n_near][keep].copy(), st.hist[: st.n_near][keep].copy()

    @njit(cache=True, error_model="numpy", fastmath={"contract"})
    def pair_kinds(pos, nl_start, nl_j, L, offset, rc2, d2, out):
        """Kind of every listed pair: 0 touching, 1 inside r_c (vdW only), 2 skin only."""
        for i in range(pos.shape[0]):
            for k in range(nl_start[i], nl_start[i + 1]):
                j = nl_j[k]
                dx, dy, dz = K.min_image(pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1],
                                         pos[i, 2] - pos[j, 2], L, offset)
                r2 = dx * dx + dy * dy + dz * dz
                out[k] = 0 if r2 < d2 else (1 if r2 < rc2 else 2)

    rows = []
    us = 1e6
    print(f"profile of the built-in engine after {steps} shear steps of each reference scene "
          f"(CPU time per step, parts interleaved, best of 7; load average "
          f"{os.getloadavg()[0]:.2f})")
    for label, kw in (("none", {}), ("vdw", dict(cohesion="vdw", bond=5e-4))):
        sc = Scene(**REFERENCE, **kw)
        prm = kernel_params(sc)
        st = prepare(sc)
        acc = np.zeros(K.N_ACC)
        advance(st, prm, sc.dt, steps, acc, 4)
        n = sc.n_particles
        snap = st.arrays()

        def fresh():
            return DEMState.from_arrays(sc, snap)

        # whole step (time loop, rebuilds included) over 2000 steps from the snapshot
        nstep = 2000
        box = {}

        def whole():
            s = fresh()
            advance(s, prm, sc.dt, nstep, np.zeros(K.N_ACC), 4)
            box["rebuilds"] = s.rebuilds - st.rebuilds

        # force loop on the frozen configuration: full, without history update, vdW off
        h0 = st.hist.copy()

        def forces(p, upd, do_acc):
            return _pair_loop(st, p, sc.dt, upd, do_acc)

        prm_off = prm.copy()
        prm_off[K.P_COH] = COH_NONE
        rc2 = sc.r_cut**2
        d2 = sc.diameter**2
        _, nin_n, nc = traverse(st.pos, st.nl_start, st.nl_j, st.L, st.sf[1], rc2, d2)
        _, nin_f, nc_f = traverse(st.pos, st.fl_start, st.fl_j, st.L, st.sf[1], rc2, d2)
        assert nc_f == 0  # no far pair touches
        nin = nin_n + nin_f
        m = st.n_pairs
        # list build (with and without carrying the history over)
        st._ensure_scratch()
        sc_ = st.scratch
        empty_start = np.zeros(n + 1, np.int64)

        def build(old_start):
            def go():
                K.build_neighbor_list(st.pos, st.L, st.sf[1], st.r_list, st.r_near, st.ncell,
                                      sc_["head"], sc_["nxt"], sc_["stamp"], old_start, st.nl_j,
                                      st.hist, sc_["nb_start"], sc_["nb_j"], sc_["nb_hist"],
                                      sc_["nbf_start"], sc_["nbf_j"])
            return go

        # integration + LE shift/wrap: the time loop with an empty pair list, no rebuild
        def integ():
            s = fresh()
            s.nl_start[:] = 0
            s.fl_start[:] = 0
            s.skin = 1e9
            advance(s, prm, sc.dt, nstep, np.zeros(K.N_ACC), 4)

        # sampling: one obs.sample per sample interval of the benchmark's run()
        nb = obs.n_profile_bins(sc.box_length)
        acc1 = np.zeros(K.N_ACC)
        acc1[18] = 1.0
        # every part timed in turn within each round (interleaved), best of the rounds: a
        # shared machine's load then biases no part against another
        # the force loop on the pairs of one kind only (same state): cost per pair of each kind
        kinds = np.empty(st.n_near, np.int64)
        pair_kinds(st.pos, st.nl_start, st.nl_j, st.L, st.sf[1], rc2, d2, kinds)
        kind_lists = {kd: sublist(st, kinds, kd) for kd in range(3)}
        no_far = (np.zeros(n + 1, np.int64), np.zeros(1, np.int64))
        no_near = (np.zeros(n + 1, np.int64), np.zeros(1, np.int64), np.zeros((1, 3)))

        def forces_kind(kd):  # (the springs of these copies may grow: the Coulomb limit caps them)
            if kd == 3:  # the far list alone
                return _pair_loop(st, prm, sc.dt, nl=no_near)
            return _pair_loop(st, prm, sc.dt, nl=kind_lists[kd], fl=no_far)

        parts = {
            "k0": (forces_kind(0), 100, 1), "k1": (forces_kind(1), 100, 1),
            "k2": (forces_kind(2), 100, 1), "k3": (forces_kind(3), 100, 1),
            "step": (whole, 1, nstep), "f": (forces(prm, True, False), 100, 1),
            "fa": (forces(prm, True, True), 100, 1), "fr": (forces(prm, False, False), 100, 1),
            "foff": (forces(prm_off, True, False), 100, 1),
            "tr": (lambda: (traverse(st.pos, st.nl_start, st.nl_j, st.L, st.sf[1], rc2, d2),
                            traverse(st.pos, st.fl_start, st.fl_j, st.L, st.sf[1], rc2, d2)), 100, 1),
            "b": (build(st.nl_start), 10, 1), "b0": (build(empty_start), 10, 1),
            "int": (integ, 1, nstep), "s": (lambda: obs.sample(st, acc1, nb), 20, 1),
        }
        tb = {k: 1e30 for k in parts}
        for _ in range(7):
            for k, (fn, reps, per) in parts.items():
                st.hist[:] = h0
                t0 = time.process_time()
                for _ in range(reps):
                    fn()
                tb[k] = min(tb[k], (time.process_time() - t0) / reps / per)
        st.hist[:] = h0
        every = nstep / max(box["rebuilds"], 1)
        t_step, t_f, t_fa, t_fr, t_foff = tb["step"], tb["f"], tb["fa"], tb["fr"], tb["foff"]
        t_tr, t_b, t_b0, t_int, t_s = tb["tr"], tb["b"], tb["b0"], tb["int"], tb["s"]
        sample_every = int(min(2000, max(50, steps // 1000)))
        t_force = 0.75 * t_f + 0.25 * t_fa  # stresses accumulated every 4th step
        row = dict(
            scene=label, n_particles=n, pairs=m, near_pairs=st.n_near, far_pairs=st.n_far,
            contacts=nc, vdw_only_pairs=nin - nc,
            skin_pairs=m - nin, z=2.0 * nc / n, rebuild_every_steps=every,
            step_us=t_step * us, force_loop_us=t_force * us, force_virial_extra_us=(t_fa - t_f) * us,
            traversal_us=t_tr * us, history_update_us=(t_f - t_fr) * us,
            vdw_force_us=(t_f - t_foff) * us, build_us=t_b * us,
            build_history_carry_us=(t_b - t_b0) * us, build_per_step_us=t_b / every * us,
            integration_us=t_int * us, sampling_per_step_us=t_s / sample_every * us,
            sample_every=sample_every,
        )
        for kd, name in enumerate(("contact", "vdw_only", "skin", "far")):
            npk = int(kind_lists[kd][0][-1]) if kd < 3 else st.n_far
            row[f"force_{name}_pairs_us"] = tb[f"k{kd}"] * us
            row[f"force_per_{name}_pair_ns"] = tb[f"k{kd}"] / npk * 1e9 if npk else float("nan")
        row["remainder_us"] = row["step_us"] - row["force_loop_us"] - row["build_per_step_us"] - row["integration_us"]
        rows.append(row)
        print(f"--- {label}: {m} listed pairs ({m / n:.2f} per particle): {nc} contacts (Z = "
              f"{2 * nc / n:.2f}), {nin - nc} inside s_max not touching, {m - nin} in the skin "
              f"only; r_list = {st.r_list:.3f} d; {st.n_near} near pairs (r < {st.r_near:.3f} d "
              f"at the build), {st.n_far} far pairs (vdW only)")
        pct = lambda x: f"{x / row['step_us'] * 100:5.1f} %"  # noqa: E731
        print(f"  time step, all included        {row['step_us']:7.1f} us  ({n / t_step:.3g} particle-steps/s)")
        print(f"  force loop                     {row['force_loop_us']:7.1f} us  {pct(row['force_loop_us'])}"
              "  (the pair loop alone, as the time loop runs it)")
        print(f"    traversal (min image + r^2)  {row['traversal_us']:7.1f} us  (all listed pairs)")
        print(f"    contact + cohesion physics   {row['force_loop_us'] - row['traversal_us']:7.1f} us  "
              f"({(row['force_loop_us'] - row['traversal_us']) / max(nc, 1) * 1e3:.1f} ns per contact incl. vdW pairs)")
        print(f"    of which vdW force           {row['vdw_force_us']:7.1f} us  (vdW on - off, same list)")
        print("    force loop on one kind of pair alone (near list: contact, vdW only, skin "
              "only; the far list): "
              + ", ".join(f"{name} {row[f'force_per_{name}_pair_ns']:.1f} ns per pair"
                          for name in ("contact", "vdw_only", "skin", "far")))
        print(f"    of which history update      {row['history_update_us']:7.1f} us  (springs advanced and stored vs read only)")
        print(f"    stress virial (every 4th)    {0.25 * row['force_virial_extra_us']:7.1f} us")
        print(f"  list build                     {row['build_us']:7.1f} us  every {every:.0f} steps "
              f"-> {row['build_per_step_us']:.2f} us/step {pct(row['build_per_step_us'])} "
              f"(history carry-over {row['build_history_carry_us']:.0f} us of it)")
        print(f"  integration + LE shift/wrap    {row['integration_us']:7.1f} us  {pct(row['integration_us'])}")
        print(f"  remainder                      {row['remainder_us']:7.1f} us  {pct(row['remainder_us'])} "
              "(what the parts above do not account for)")
        print(f"  sampling in run()              {row['sampling_per_step_us']:7.2f} us/step "
              f"(one sample of {t_s * us:.0f} us every {sample_every} steps)")
    prov = _provenance()
    for r in rows:
        r.update(prov)
    _write(PROFILE_CSV, rows)
    return rows


# ---------------------------------------------------------------------------- part 2
def _tiled(base_pos: np.ndarray, base_L: float, k: int) -> np.ndarray:
    shifts = (
        np.array([(i, j, m) for i in range(k) for j in range(k) for m in range(k)], float) * base_L
    )
    return (base_pos[None, :, :] + shifts[:, None, :]).reshape(-1, 3)


def scaling(n_values: list[int], steps: int, ranks_list: list[int], repeats: int = 2) -> list[dict]:
    from cohesive_rheology.dem import Scene, run
    from cohesive_rheology.dem.builtin import kernels as K
    from cohesive_rheology.dem.builtin import advance, kernel_params, make_state, prepare

    prov = _provenance()
    base = {}
    rows = []
    print(
        f"{'N':>7s} {'builtin':>12s} "
        + " ".join(f"{'LAMMPS ' + str(r) + 'r':>12s}" for r in ranks_list)
        + "   (particle-steps/s)"
    )
    for n in n_values:
        # a packing of n particles: prepared directly up to 4000, tiled 2x2x2 / 4x4x4 beyond
        for k in (1, 2, 3, 4):
            if n % k**3 == 0 and n // k**3 <= 4000:
                nb = n // k**3
                break
        else:  # pragma: no cover
            raise ValueError(f"no tiling for N={n}")
        sc_b = Scene(**dict(REFERENCE, n_particles=nb))
        if nb not in base:
            base[nb] = np.array(prepare(sc_b).pos)
        sc = Scene(**dict(REFERENCE, n_particles=n))
        pos = _tiled(base[nb], sc_b.box_length, k)
        # built-in engine: the time loop itself (make_state + advance), after a warm-up call
        st = make_state(sc, pos)
        prm = kernel_params(sc)
        acc = np.zeros(K.N_ACC)
        advance(st, prm, sc.dt, 10, acc)
        rb = 0.0
        for _ in range(repeats):  # best of `repeats` (shared machine)
            t0 = time.perf_counter()
            advance(st, prm, sc.dt, steps, acc)
            rb = max(rb, n * steps / (time.perf_counter() - t0))
        row = dict(n_particles=n, steps=steps, best_of=repeats, builtin_particle_steps_per_s=rb)
        strain = steps / sc.steps_per_strain
        for r in ranks_list:
            wd = WORK / f"scaling_{n}_{r}"
            best, best_loop = 0.0, 0.0
            for _ in range(repeats):
                res = run(
                    sc,
                    strain=strain,
                    average_strain=strain,
                    engine="lammps",
                    ranks=r,
                    progress=False,
                    workdir=wd,
                    positions=pos,
                    timeout=1200,
                )
                best = max(best, res.particle_steps_per_s)
                best_loop = max(best_loop, _lammps_loop_rate(wd))
            row[f"lammps_{r}rank_particle_steps_per_s"] = best
            row[f"lammps_{r}rank_loop_particle_steps_per_s"] = best_loop
        row.update(prov)
        rows.append(row)
        print(
            f"{n:7d} {rb:12.4g} "
            + " ".join(f"{row[f'lammps_{r}rank_particle_steps_per_s']:12.4g}" for r in ranks_list),
            flush=True,
        )
        _write(SCALING_CSV, rows)
    _figure(rows, ranks_list)
    return rows


def _figure(rows: list[dict], ranks_list: list[int]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = np.array([r["n_particles"] for r in rows], float)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    series = [("built-in (1 core)", "builtin_particle_steps_per_s", "o-")]
    series += [
        (f"LAMMPS {r} rank{'s' if r > 1 else ''}", f"lammps_{r}rank_particle_steps_per_s", "s--")
        for r in ranks_list
    ]
    for label, key, fmt in series:
        rate = np.array([r[key] for r in rows], float)
        axes[0].loglog(n, 1e6 / rate, fmt, label=label)
        axes[1].loglog(n, n / rate * 1e3, fmt, label=label)
    axes[0].set_xlabel("N particles")
    axes[0].set_ylabel("cost per particle-step (microseconds)")
    axes[1].set_xlabel("N particles")
    axes[1].set_ylabel("wall time per step (ms)")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(
        "phi = 0.60, gamma_hat = 1e-3, mu = 0.1, Hookean, no cohesion (shared 2-core machine)",
        fontsize=9,
    )
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=120)
    print(f"wrote {FIGURE}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--part", choices=("reference", "profile", "scaling", "both"), default="both",
                    help="both = reference + scaling; profile = step-by-step cost breakdown")
    ap.add_argument("--steps", type=int, default=20000, help="shear steps of the reference runs")
    ap.add_argument("--scaling-steps", type=int, default=300)
    ap.add_argument("--n-max", type=int, default=64000)
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--repeats", type=int, default=2, help="best of this many runs")
    ap.add_argument("--samecfg-steps", type=int, default=200,
                    help="steps of the same-configuration vdW on/off comparison (a few "
                    "collision times, so that the configuration stays the one compared)")
    args = ap.parse_args(argv)
    if args.part in ("reference", "both"):
        reference(args.steps, args.repeats, args.samecfg_steps)
    if args.part == "profile":
        profile(args.steps)
    if args.part in ("scaling", "both"):
        ns = [n for n in (1000, 2000, 4000, 8000, 16000, 32000, 64000) if n <= args.n_max]
        scaling(ns, args.scaling_steps, [int(r) for r in args.ranks.split(",")], args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
