"""Speed of the built-in DEM engine against LAMMPS (issue 3 speed benchmark, issue 4 speed table).

Part 1, the reference scene of issue 3: N = 2000, phi = 0.60, mu = 0.1, gamma_hat = 1e-3,
Hookean, (a) no cohesion and (b) vdW at Bo* = 5e-4.  Both engines run the same fixed number of
shear steps from the same packing, one after the other in this process, through the public
``run(..., engine=...)``; the figure of merit is particle-steps per second of the shear part
(``ShearResult.particle_steps_per_s``, sampling included).  For LAMMPS the pure loop rate that
LAMMPS itself reports ("Matom-step/s" in log.lammps) is printed too.  Targets (issue 3): ratio
builtin / LAMMPS >= 1.0 for both scenes on one core (aim 1.5), and the built-in engine's cost
with cohesion within 1.3x of its cost without.

Part 2, the speed table of issue 4: particle-steps per second for N = 1000 ... 64000 (periodic
tilings of prepared packings at phi = 0.60), built-in engine on one core, LAMMPS on 1 and 2 MPI
ranks, a few hundred steps each; figure of cost per particle-step against N.

Outputs: ``data/bench_dem_reference.csv``, ``data/bench_dem_scaling.csv`` (with provenance:
code version, LAMMPS version, load average, date) and ``docs/figures/dem_speed_scaling.png``.

Usage::

    python validation/bench_dem.py                 # both parts
    python validation/bench_dem.py --part reference --steps 20000
    python validation/bench_dem.py --part scaling --n-max 64000 --scaling-steps 300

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

ROOT = Path(__file__).resolve().parents[1]
REF_CSV = ROOT / "data" / "bench_dem_reference.csv"
SCALING_CSV = ROOT / "data" / "bench_dem_scaling.csv"
FIGURE = ROOT / "docs" / "figures" / "dem_speed_scaling.png"
WORK = Path("/tmp/cohesive_rheology_bench")

REFERENCE = dict(phi=0.60, gamma_hat=1e-3, mu=0.1, contact="hookean", n_particles=2000, seed=1)


def _provenance() -> dict:
    from cohesive_rheology.dem.lammps import lammps_info
    from cohesive_rheology.dem.result import code_version

    info = lammps_info()
    return {
        "code_version": code_version(),
        "lammps_version": info["lammps_version"],
        "loadavg_1min": os.getloadavg()[0],
        "cpu_count": os.cpu_count(),
        "date_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }


def _lammps_loop_rate(workdir: Path) -> float:
    """Particle-steps/s that LAMMPS reports for its shear runs (mean of the 'Performance' lines
    after the preparation, weighted by steps), from log.lammps."""
    txt = (workdir / "log.lammps").read_text()
    loops = re.findall(
        r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", txt
    )
    tot_t = tot_ps = 0.0
    for t, _p, steps, atoms in loops:
        if int(steps) == 0:
            continue
        tot_t += float(t)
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
def reference(steps: int, repeats: int = 2) -> list[dict]:
    from cohesive_rheology.dem import Scene, run
    from cohesive_rheology.dem.engine import prepare

    rows = []
    prov = _provenance()
    # warm-up: numba compilation (cached) and LAMMPS library load stay out of the timings
    tiny = Scene(phi=0.6, gamma_hat=1e-2, n_particles=200, cohesion="vdw", bond=5e-4)
    run(tiny, strain=0.05, average_strain=0.05, progress=False)
    run(tiny.replace(cohesion="none", bond=0.0), strain=0.05, average_strain=0.05, progress=False)
    print(f"reference scene {REFERENCE}, {steps} shear steps each")
    print(
        f"{'scene':10s} {'builtin':>14s} {'LAMMPS run()':>14s} {'LAMMPS loop':>14s} "
        f"{'ratio':>7s} {'ratio(loop)':>11s}"
    )
    rates = {}
    for label, kw in (("none", {}), ("vdw", dict(cohesion="vdw", bond=5e-4))):
        sc = Scene(**REFERENCE, **kw)
        pos = np.array(prepare(sc).pos)
        strain = steps / sc.steps_per_strain
        wd = WORK / f"reference_{label}"
        # best of `repeats` alternating runs: on a shared machine the fastest run is the one
        # least disturbed by other processes
        rb = rl = loop = 0.0
        for _ in range(repeats):
            res_b = run(
                sc, strain=strain, average_strain=strain / 2, engine="builtin", progress=False
            )
            res_l = run(
                sc,
                strain=strain,
                average_strain=strain / 2,
                engine="lammps",
                progress=False,
                workdir=wd,
                positions=pos,
            )
            rb = max(rb, res_b.particle_steps_per_s)
            rl = max(rl, res_l.particle_steps_per_s)
            loop = max(loop, _lammps_loop_rate(wd))
        rates[label] = (rb, rl, loop)
        print(f"{label:10s} {rb:14.4g} {rl:14.4g} {loop:14.4g} {rb / rl:7.2f} {rb / loop:11.2f}")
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
                builtin_p=res_b.pressure,
                lammps_p=res_l.pressure,
                best_of=repeats,
                **prov,
            )
        )
    cb = rates["none"][0] / rates["vdw"][0]
    cl = rates["none"][1] / rates["vdw"][1]
    print(f"cost with vdW / without: builtin {cb:.2f}x (target <= 1.3x), LAMMPS {cl:.2f}x")
    print("anchor: issue 3 targets ratio >= 1.0 (aim 1.5) for both scenes on one core")
    for r in rows:
        r["builtin_cost_vdw_over_none"] = cb
        r["lammps_cost_vdw_over_none"] = cl
    _write(REF_CSV, rows)
    return rows


# ---------------------------------------------------------------------------- part 2
def _tiled(base_pos: np.ndarray, base_L: float, k: int) -> np.ndarray:
    shifts = (
        np.array([(i, j, m) for i in range(k) for j in range(k) for m in range(k)], float) * base_L
    )
    return (base_pos[None, :, :] + shifts[:, None, :]).reshape(-1, 3)


def scaling(n_values: list[int], steps: int, ranks_list: list[int], repeats: int = 2) -> list[dict]:
    from cohesive_rheology.dem import Scene, run
    from cohesive_rheology.dem import _kernels as K
    from cohesive_rheology.dem.engine import advance, kernel_params, make_state, prepare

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
    ap.add_argument("--part", choices=("reference", "scaling", "both"), default="both")
    ap.add_argument("--steps", type=int, default=20000, help="shear steps of the reference runs")
    ap.add_argument("--scaling-steps", type=int, default=300)
    ap.add_argument("--n-max", type=int, default=64000)
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--repeats", type=int, default=2, help="best of this many runs")
    args = ap.parse_args(argv)
    if args.part in ("reference", "both"):
        reference(args.steps, args.repeats)
    if args.part in ("scaling", "both"):
        ns = [n for n in (1000, 2000, 4000, 8000, 16000, 32000, 64000) if n <= args.n_max]
        scaling(ns, args.scaling_steps, [int(r) for r in args.ranks.split(",")], args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
