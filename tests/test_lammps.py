"""LAMMPS backend: translation of the scene (Eqs. (1)-(5)), the vdW table, runs on 1 and 2 ranks.

The strongest checks compare LAMMPS with the built-in engine on the *same* configuration:
per-particle forces and the stress tensor of Eq. (5) at one instant must agree to round-off
(to the table accuracy with vdW), and a two-particle oblique collision must end with the same
velocities and spins.  The rest are analytic: e = 0.7 (Sec. II), the saturated vdW force
(Eq. (3)), the Rognon maximum attraction -N_A at delta = N_A / k (Eq. (4)).
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cohesive_rheology.dem import Scene, ShearResult, run
from cohesive_rheology.dem.lammps import lib
from cohesive_rheology.dem.lammps.driver import _cwd

lammps_ok = True
try:
    lib.load_lammps()
except lib.LammpsMissingError:  # pragma: no cover - depends on the environment
    lammps_ok = False
needs_lammps = pytest.mark.skipif(
    not lammps_ok, reason='needs pip install "cohesive-rheology[lammps]"'
)

BIG = dict(n_particles=2000, phi=0.3)  # any valid scene; the small systems get their own box


# ---------------------------------------------------------------------------- helpers
def lammps_instance():
    cls = lib.load_lammps()
    return cls(cmdargs=["-log", "none", "-screen", "none", "-nocite"])


def lammps_few(scene: Scene, pos, vel, omega=None, L: float = 8.0, steps: int = 0, tmp_path=None):
    """Particles in a periodic cube of edge L with the deck's pair commands; returns the lammps
    instance after ``run steps`` (the caller closes it)."""
    from cohesive_rheology.dem.lammps.deck import TABLE_FILE
    from cohesive_rheology.dem.lammps.table import make_vdw_table

    table = None
    if scene.cohesion == "vdw" and scene.bond > 0:
        table = make_vdw_table(scene)
        table.write(tmp_path / TABLE_FILE)
    lmp = lammps_instance()
    with _cwd(tmp_path or Path.cwd()):
        _setup_few(lmp, scene, pos, vel, omega, L, steps, table)
    return lmp


def _setup_few(lmp, scene, pos, vel, omega, L, steps, table):
    from cohesive_rheology.dem.lammps.deck import pair_commands

    lmp.commands_string(
        f"""
units lj
atom_style sphere
boundary p p p
comm_modify vel yes
region box block 0 {L} 0 {L} 0 {L}
create_box 1 box
"""
    )
    for p in pos:
        lmp.command(f"create_atoms 1 single {p[0]:.17g} {p[1]:.17g} {p[2]:.17g} units box")
    lmp.command(f"set type 1 diameter {scene.diameter}")
    lmp.command(f"set type 1 density {scene.density}")
    for i, v in enumerate(vel):
        lmp.command(f"group g{i} id {i + 1}")
        lmp.command(f"velocity g{i} set {v[0]:.17g} {v[1]:.17g} {v[2]:.17g} units box")
        if omega is not None:
            lmp.command(
                f"set atom {i + 1} omega {omega[i][0]:.17g} {omega[i][1]:.17g} {omega[i][2]:.17g}"
            )
    lmp.commands_list(pair_commands(scene, table=table))
    lmp.commands_string(
        f"timestep {scene.dt:.17g}\nneighbor 0.3 bin\nneigh_modify delay 0 every 1\n"
        "fix 1 all nve/sphere"
    )
    lmp.command(f"run {steps}")


def by_id(lmp, name):
    n = lmp.extract_global("nlocal")
    ids = np.array(lmp.numpy.extract_atom("id")[:n])
    a = np.array(lmp.numpy.extract_atom(name)[:n], dtype=float)
    return a[np.argsort(ids)]


def lammps_collision(scene: Scene, v_impact: float, b: float = 0.0, tmp_path=None):
    """Collision along x at relative speed v_impact and impact parameter b (in z);
    returns velocities and spins after it (sorted by id) and the lammps steps run."""
    L = 8.0
    gap = 0.05
    pos = np.array(
        [
            [L / 2 - 0.5 - gap / 2, L / 2, L / 2 - b / 2],
            [L / 2 + 0.5 + gap / 2, L / 2, L / 2 + b / 2],
        ]
    )
    vel = np.array([[v_impact / 2, 0, 0], [-v_impact / 2, 0, 0]])
    t_total = gap / v_impact + 3 * scene.t_c * (1 + 1 / max(v_impact, 1e-3) ** 0.2)
    steps = int(t_total / scene.dt) + 10
    lmp = lammps_few(scene, pos, vel, L=L, steps=steps, tmp_path=tmp_path)
    try:
        return by_id(lmp, "v"), by_id(lmp, "omega"), pos, vel, steps
    finally:
        lmp.close()


# ---------------------------------------------------------------------------- loading
def test_missing_lammps_gives_clear_error(monkeypatch):
    # no lammps package at all: the error names the extra to install
    monkeypatch.setitem(sys.modules, "lammps", None)
    with pytest.raises(lib.LammpsMissingError, match=r"cohesive-rheology\[lammps\]"):
        lib.load_lammps()
    scene = Scene(phi=0.6, gamma_hat=1e-2, n_particles=200)
    with pytest.raises(ImportError, match=r"cohesive-rheology\[lammps\]"):
        run(scene, strain=0.1, average_strain=0.05, engine="lammps", progress=False)


@needs_lammps
def test_wheel_libraries_found_without_environment():
    # libmpi.so.12 from the mpich wheel is preloaded; nothing on LD_LIBRARY_PATH is needed
    assert (lib.mpich_libdir() / "libmpi.so.12").exists()
    assert lib.mpiexec_path().exists()
    info = lib.lammps_info()
    assert info["lammps_version"] >= 20240000 and info["lammps_mpi"]
    code = (
        "import os; os.environ.pop('LD_LIBRARY_PATH', None);"
        "from cohesive_rheology.dem.lammps.lib import load_lammps; load_lammps(); print('ok')"
    )
    env = {k: v for k, v in lib.lammps_env().items() if k != "LD_LIBRARY_PATH"}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.stdout.strip() == "ok", out.stderr


# ---------------------------------------------------------------------------- translation
def test_pair_coefficients_are_the_scene_values():
    from cohesive_rheology.dem.lammps.deck import pair_commands

    for contact, style in (("hookean", "gran/hooke/history"), ("hertz", "gran/hertz/history")):
        sc = Scene(contact=contact, gamma_hat=1e-3, mu=0.3, **BIG)
        cmds = pair_commands(sc)
        words = cmds[0].split()
        assert words[:2] == ["pair_style", style]
        kn, kt, gn, gt, mu, damp = map(float, words[2:8])
        # Eq. (1)-(2): LAMMPS's gamma_n multiplies m_eff exactly as in Eq. (1): passed unchanged
        assert (kn, kt, gn, gt, mu, damp) == (sc.k_n, sc.k_n * 2 / 7, sc.gamma_n, 0.0, 0.3, 0.0)
        # e = 0.7 (Sec. II)
        w0sq = sc.k_n / sc.m_eff
        assert math.exp(-gn * math.pi / math.sqrt(4 * w0sq - gn**2)) == pytest.approx(
            0.7, rel=1e-12
        )
    ro = Scene(cohesion="rognon", bond=1e-3, gamma_hat=1e-3, **BIG)
    cmds = pair_commands(ro)
    assert "hybrid/overlay" in cmds[0] and cmds[0].split()[-2:] == ["lepton", "1"]
    # the lepton energy E(r) must differentiate to Eq. (4): F = -dE/dr = -sqrt(4 k N_A (d - r))
    expr = cmds[-1].split('"')[1].replace("^", "**")
    for r in (0.999, 0.99, 0.95):
        h = 1e-7
        f = -(eval(expr.replace("r", f"({r + h})")) - eval(expr.replace("r", f"({r - h})"))) / (
            2 * h
        )
        assert f == pytest.approx(-math.sqrt(4 * ro.k_n * ro.n_a * (1 - r)), rel=1e-6)


def test_vdw_table_accuracy_against_eq3():
    # the issue: force error below 1e-3 relative, in particular near s_min where Eq. (3) is steep
    from cohesive_rheology.dem.lammps.table import make_vdw_table, vdw_force

    for kw in (
        dict(contact="hookean", bond=5e-4),
        dict(contact="hertz", bond=1e-3),
        dict(contact="hookean", bond=1e-2, theta=1e-5, s_max=0.1),
    ):
        sc = Scene(cohesion="vdw", gamma_hat=1e-3, **kw, **BIG)
        tab = make_vdw_table(sc)
        assert tab.rel_err < 1e-3
        rng = np.random.default_rng(3)
        s_min = sc.s_min
        r = np.concatenate(
            [
                1.0 + s_min * rng.uniform(0.0, 20.0, 20000),  # the steep part and the kink at s_min
                rng.uniform(tab.near.r_lo, 1.0, 2000),  # overlap: saturated
                rng.uniform(1.0, tab.far.r[-2], 20000),  # everywhere up to the last cell
            ]
        )
        exact = vdw_force(r, sc)
        assert np.max(np.abs(tab.lookup(r) / exact - 1)) < 1e-3
        # saturated value in overlap and at s < s_min (Eq. (3) at s = s_min)
        th = sc.theta
        f_sat = -sc.hamaker / (6 * th**2 * (th + 2) ** 2 * (th + 1) ** 3)
        assert tab.lookup(np.array([0.999, 1.0 + 0.5 * s_min]))[0] == pytest.approx(f_sat, rel=1e-3)
        # nothing beyond s_max
        assert np.all(tab.lookup(np.array([1.0 + sc.s_max, 1.0 + sc.s_max + 0.01])) == 0.0)


@needs_lammps
def test_vdw_table_as_lammps_reads_it(tmp_path, monkeypatch):
    # LAMMPS's own pair_write of the two overlaid tables against Eq. (3)
    from cohesive_rheology.dem.lammps.deck import TABLE_FILE
    from cohesive_rheology.dem.lammps.table import make_vdw_table, vdw_force

    sc = Scene(cohesion="vdw", bond=5e-4, gamma_hat=1e-3, **BIG)
    tab = make_vdw_table(sc)
    tab.write(tmp_path / TABLE_FILE)
    monkeypatch.chdir(tmp_path)
    lmp = lammps_instance()
    try:
        lmp.commands_string(
            "units lj\natom_style sphere\nregion b block 0 5 0 5 0 5\ncreate_box 1 b\n"
            f"pair_style hybrid/overlay table linear {tab.near.n} table linear {tab.far.n}\n"
            f"pair_coeff * * table 1 {TABLE_FILE} NEAR {tab.near.cutoff_str}\n"
            f"pair_coeff * * table 2 {TABLE_FILE} FAR {tab.far.cutoff_str}\n"
        )
        for name, lo, hi in (("a", 0.95, 1.0 + 30 * sc.s_min), ("b", 1.0 + 30 * sc.s_min, 1.249)):
            lmp.command(f"pair_write 1 1 4001 r {lo} {hi} pw.txt {name.upper()}")
    finally:
        lmp.close()
    lines = (tmp_path / "pw.txt").read_text().splitlines()
    data = np.array(
        [
            [float(x) for x in ln.split()]
            for ln in lines
            if ln.strip() and ln.split()[0].isdigit() and len(ln.split()) == 4
        ]
    )
    r, f = data[:, 1], data[:, 3]
    assert r.size == 8002
    assert np.max(np.abs(f / vdw_force(r, sc) - 1)) < 1e-3


# ------------------------------------------------------------------ same state, same forces
def _packing(scene):
    from cohesive_rheology.dem.builtin import prepare

    return np.array(prepare(scene).pos)


@needs_lammps
@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(contact="hertz"),
        dict(cohesion="vdw", bond=1e-3),
        dict(cohesion="rognon", bond=1e-3),
    ],
)
def test_forces_and_stress_match_builtin_on_same_configuration(kw, tmp_path, monkeypatch):
    # One instant of the sheared packing (t = 0: linear velocity profile, no spin, no tangential
    # history): per-particle forces and the stress tensor of Eq. (5) from LAMMPS's deck and from
    # the built-in engine.  The dashpot sees the affine relative velocity gdot dz e_x, including
    # the Lees-Edwards jump for pairs across the boundary, in both.
    from cohesive_rheology.dem.builtin import kernels as K
    from cohesive_rheology.dem.lammps.deck import DECK_FILE
    from cohesive_rheology.dem.builtin import kernel_params, make_state
    from cohesive_rheology.dem.lammps import write_deck
    from cohesive_rheology.dem.builtin.observables import stress_from_accumulator

    sc = Scene(phi=0.64, gamma_hat=0.05, n_particles=250, seed=4, **kw)
    pos = _packing(sc)
    st = make_state(sc, pos)
    acc = np.zeros(K.N_ACC)
    K.compute_forces(
        st.pos,
        st.vel,
        st.omega,
        st.nl_start,
        st.nl_j,
        st.hist,
        st.fl_start,
        st.fl_j,
        st.L,
        st.sf[1],
        st.gdot,
        kernel_params(sc),
        sc.dt,
        False,
        st.force,
        st.torque,
        acc,
        True,
    )
    acc[18] = 1.0
    stress_b = stress_from_accumulator(acc, sc.volume)
    write_deck(sc, tmp_path, shear_steps=0, positions=pos)
    cls = lib.load_lammps()
    monkeypatch.chdir(tmp_path)
    lmp = cls(cmdargs=["-log", "none", "-screen", "none", "-nocite", "-var", "shear_steps", "0"])
    try:
        lmp.file(str(tmp_path / DECK_FILE))
        # the step-0 forces of a real run (fix deform sets the image velocity jump only for a
        # run of nonzero length; "run 0" would see no jump)
        lmp.command("dump fd all custom 1 forces.dump id fx fy fz")
        lmp.command("dump_modify fd sort id format float %.17g")
        lmp.command("run 1")
    finally:
        lmp.close()
    dump = (tmp_path / "forces.dump").read_text().split("ITEM: ATOMS id fx fy fz")[1]
    f_l = np.array(
        [[float(x) for x in ln.split()[1:]] for ln in dump.strip().splitlines()[: sc.n_particles]]
    )
    from cohesive_rheology.dem.lammps.driver import read_timeseries

    p_l = read_timeseries(tmp_path / "timeseries.dat")[0, 1:7]
    tol = 1e-3 if sc.cohesion == "vdw" else 1e-9  # vdW: the table's 5e-4
    scale = np.abs(st.force).max()
    assert np.max(np.abs(f_l - st.force)) < tol * scale
    voigt = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]
    s_b = np.array([stress_b[i, j] for i, j in voigt])
    assert np.max(np.abs(p_l - s_b)) < max(tol, 1e-10) * abs(np.trace(stress_b) / 3)
    assert p_l[4] != 0.0  # a real shear stress was compared


# ---------------------------------------------------------------------------- collisions
@needs_lammps
def test_lammps_binary_collision_restitution_0p7(tmp_path):
    # Sec. II: e = 0.7 for Hookean; LAMMPS's velocity Verlet sees the half-step velocity in the
    # dashpot, so e converges at first order in dt: within 1e-2 at t_c/50, 1e-3 at t_c/500.
    for frac, tol in ((1 / 50, 1e-2), (1 / 500, 1e-3)):
        sc = Scene(gamma_hat=1e-3, dt_fraction=frac, **BIG)
        for v in (0.1, 0.01):
            vel, _, _, _, _ = lammps_collision(sc, v, tmp_path=tmp_path)
            e = (vel[1, 0] - vel[0, 0]) / v
            assert e == pytest.approx(0.7, abs=tol)
    # Hertz: the same gamma_n / sqrt(k_n / m_eff) gives e depending on impact velocity
    hz = Scene(contact="hertz", gamma_hat=1e-3, **BIG)
    es = []
    for v in (0.001, 0.03):
        vel, _, _, _, _ = lammps_collision(hz, v, tmp_path=tmp_path)
        es.append((vel[1, 0] - vel[0, 0]) / v)
    assert 0.0 < es[1] < es[0] < 1.0 and es[0] - es[1] > 0.02


@needs_lammps
@pytest.mark.parametrize("contact", ["hookean", "hertz"])
def test_oblique_collision_matches_builtin(contact, tmp_path):
    # tangential spring, Coulomb limit and spin (Eq. (2)): an oblique frictional impact ends with
    # the same velocities and spins in both engines (small dt: both integrators converge).
    from cohesive_rheology.dem.builtin import kernels as K
    from cohesive_rheology.dem.builtin import advance, kernel_params, make_state

    sc = Scene(contact=contact, gamma_hat=1e-3, mu=0.3, dt_fraction=1 / 400, **BIG)
    v_l, w_l, pos, vel, steps = lammps_collision(sc, 0.05, b=0.6, tmp_path=tmp_path)
    st = make_state(sc, pos, vel, box_length=8.0, gdot=0.0)
    advance(st, kernel_params(sc), sc.dt, steps, np.zeros(K.N_ACC))
    assert np.abs(w_l[0, 1]) > 1e-4  # the impact did spin the particles
    assert np.max(np.abs(st.vel - v_l)) < 2e-3 * 0.05
    assert np.max(np.abs(st.omega - w_l)) < 2e-3 * np.abs(w_l).max()


@needs_lammps
def test_vdw_and_rognon_static_forces_in_lammps(tmp_path):
    # Eq. (3): two particles at rest with s < s_min feel the saturated attraction ~ Bo* k d.
    # Eq. (4): at rest the total normal force is k delta - sqrt(4 k N_A delta), -N_A at
    # delta = N_A / k (Hookean).
    from cohesive_rheology.dem.lammps.table import vdw_force

    sc = Scene(cohesion="vdw", bond=1e-3, gamma_hat=1e-3, **BIG)
    for r in (1.0 + 0.5 * sc.s_min, 1.0 + 3 * sc.s_min, 1.1):
        lmp = lammps_few(sc, [[3, 4, 4], [3 + r, 4, 4]], [[0, 0, 0], [0, 0, 0]], tmp_path=tmp_path)
        f = by_id(lmp, "f")[1, 0]
        lmp.close()
        assert f == pytest.approx(float(vdw_force(np.array(r), sc)), rel=1e-3)
    assert float(vdw_force(np.array(1.0), sc)) == pytest.approx(-1e-3, rel=2e-4)  # ~ Bo* k d
    ro = Scene(cohesion="rognon", bond=2e-3, gamma_hat=1e-3, **BIG)
    for delta in (ro.n_a / ro.k_n, 0.3 * ro.n_a, 3 * ro.n_a):
        lmp = lammps_few(
            ro, [[3, 4, 4], [4 - delta, 4, 4]], [[0, 0, 0], [0, 0, 0]], tmp_path=tmp_path
        )
        f = by_id(lmp, "f")[1, 0]
        lmp.close()
        assert f == pytest.approx(ro.k_n * delta - math.sqrt(4 * ro.k_n * ro.n_a * delta), rel=1e-9)
    lmp = lammps_few(ro, [[3, 4, 4], [4 - ro.n_a, 4, 4]], [[0, 0, 0], [0, 0, 0]], tmp_path=tmp_path)
    assert by_id(lmp, "f")[1, 0] == pytest.approx(-ro.n_a, rel=1e-9)
    lmp.close()


# ---------------------------------------------------------------------------- runs
TINY = dict(phi=0.60, gamma_hat=2e-2, n_particles=200, seed=2)


@needs_lammps
def test_short_sheared_run_returns_shear_result(tmp_path):
    sc = Scene(**TINY)
    res = run(sc, strain=0.6, average_strain=0.3, engine="lammps", workdir=tmp_path, progress=False)
    assert isinstance(res, ShearResult) and res.engine == "lammps"
    assert res.scene == sc
    assert res.pressure > 0 and res.shear_stress > 0 and 0.05 < res.stress_ratio < 2
    assert res.pressure_err > 0 and res.n_samples > 10
    assert res.steps == math.ceil(0.6 * sc.steps_per_strain)
    assert res.coordination > 0 and res.z2 >= res.coordination
    assert res.z_ext + res.z_com == pytest.approx(res.coordination, rel=0.15)
    assert res.z_com > res.z_ext  # contacts gather along the compression axis (Fig. 5)
    assert 0 < res.mean_overlap < 0.05 and res.granular_temperature > 0
    assert res.homogeneous is not None and res.profiles["phi"].size == res.profiles["z"].size
    assert np.trace(res.stress) / 3 == pytest.approx(res.pressure, rel=1e-12)
    assert res.stress[0, 2] == pytest.approx(-res.shear_stress)  # compression-positive tensor
    deck = (tmp_path / "in.lammps").read_text()
    for needle in (
        "gran/hooke/history",
        "fix shear all deform 1 xz erate",
        "remap v",
        "comm_modify vel yes",
        "compute tdef all temp/deform",
        "compute pr all pressure tdef",
        "contact/atom",
        "nve/sphere",
        "read_data packing.data",
    ):
        assert needle in deck
    assert res.extra["ranks"] == 1 and res.extra["lammps_version"] > 0
    row = res.to_row()
    assert row["engine"] == "lammps" and row["pressure"] == res.pressure


@needs_lammps
def test_two_ranks(tmp_path):
    sc = Scene(**TINY)
    res = run(
        sc,
        strain=0.3,
        average_strain=0.15,
        engine="lammps",
        ranks=2,
        workdir=tmp_path,
        progress=False,
    )
    assert res.extra["ranks"] == 2
    assert "2 MPI tasks" in (tmp_path / "log.lammps").read_text()
    assert res.pressure > 0 and res.shear_stress > 0 and res.coordination > 0
    # quadrant counts summed over the ranks' local pair lists, and Z from the same contacts
    assert res.z_ext + res.z_com == pytest.approx(res.coordination, rel=0.15)


@needs_lammps
def test_written_deck_runs_with_the_lmp_binary(tmp_path):
    # the deck next to the results is a plain LAMMPS input: run it with the wheel's lmp
    from cohesive_rheology.dem.lammps import write_deck

    sc = Scene(cohesion="vdw", bond=1e-3, **TINY)
    write_deck(sc, tmp_path, shear_steps=200, sample_every=50)
    assert not (tmp_path / "timeseries.dat").exists()
    out = subprocess.run(
        [str(lib.lmp_path()), "-in", "in.lammps", "-screen", "none"],
        cwd=tmp_path,
        env=lib.lammps_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    rows = [
        ln
        for ln in (tmp_path / "timeseries.dat").read_text().splitlines()
        if not ln.startswith("#")
    ]
    assert len(rows) == 200 // 50 + 1
    # and its files read back into the same result type
    from cohesive_rheology.dem.lammps import read_lammps_run

    res = read_lammps_run(sc, tmp_path, average_strain=100 / sc.steps_per_strain)
    assert res.engine == "lammps" and res.steps == 200 and res.n_samples == 3
    assert res.pressure > 0 and res.extra["read_from_files"]


def test_bad_inputs_refused_before_work(tmp_path):
    from cohesive_rheology.dem.lammps import run_lammps, write_deck

    sc = Scene(**TINY)
    with pytest.raises(ValueError, match="ranks"):
        run_lammps(sc, strain=0.1, average_strain=0.05, ranks=0)
    with pytest.raises(ValueError, match="average_strain"):
        run_lammps(sc, strain=0.1, average_strain=0.5)
    with pytest.raises(ValueError, match="unknown options"):
        run_lammps(sc, strain=0.1, average_strain=0.05, checkpoint="x")
    with pytest.raises(ValueError, match="preparation"):
        write_deck(sc, tmp_path, shear_steps=10, preparation="magic")


@needs_lammps
@pytest.mark.slow
def test_lammps_preparation_and_target_error(tmp_path):
    # LAMMPS's own insertion + compression, and the early stop on a target relative error
    sc = Scene(**TINY)
    res = run(
        sc,
        strain=0.5,
        average_strain=0.4,
        engine="lammps",
        preparation="lammps",
        target_rel_err=0.05,
        max_strain=3.0,
        workdir=tmp_path,
        progress=False,
    )
    assert res.extra["preparation"] == "lammps"
    assert res.strain <= 3.0 + 1e-6
    if res.extra["stopped_by"] == "target_rel_err":
        assert (
            res.pressure_err / res.pressure < 0.05
            and res.shear_stress_err / res.shear_stress < 0.05
        )
