"""Tests of cohesive_rheology.sweep: TOML sweeps, resume after a kill, failure recording.

The DEM is replaced by the closure runner of the dry run with failures injected
(``sweep_faults.faulty_runner``), so these tests take seconds; the kill test really kills a
sweep process with SIGKILL mid-scene.
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from cohesive_rheology import sweep as sw
from cohesive_rheology.dem import Scene
from sweep_faults import crashing_runner, faulty_runner

TOML = """
name = "test"
output = "{out}"
[run]
strain = 2.0
average_strain = 1.0
[scene]
mu = 0.1
n_particles = 500
[[grid]]
phi = 0.58
gamma_hat = 1e-3
seed = [0, 1, 2, 3, 4]
"""


def write_toml(tmp_path: Path) -> Path:
    out = tmp_path / "dem" / "test.csv"
    path = tmp_path / "sweep.toml"
    path.write_text(TOML.format(out=out))
    return path


def n_calls(calls_dir: Path, key: str) -> int:
    return len(list(calls_dir.glob(f"{key}.*"))) if calls_dir.exists() else 0


def test_toml_grid_and_points(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent("""
        name = "g"
        [run]
        strain = 3.0
        average_strain = 1.5
        target_rel_err = 0.05
        max_strain = 9.0
        [scene]
        n_particles = 600
        [[grid]]
        phi = [0.55, 0.58]
        gamma_hat = [1e-3, 1e-2]
        [[points]]
        phi = 0.614
        gamma_hat = 1e-3
        bond = 1e-3
        strain = 6.0
        average_strain = 3.0
        """))
    s = sw.load_sweep(path)
    assert len(s.points) == 5
    assert s.output == Path("data/dem/g.csv")
    last = s.points[-1]
    assert last.scene.cohesion == "vdw" and last.scene.bond == 1e-3     # bond implies vdW
    assert last.strain == 6.0 and last.max_strain == 9.0 and last.target_rel_err == 0.05
    assert all(p.scene.n_particles == 600 for p in s.points)
    assert len({p.key for p in s.points}) == 5
    # same as the Python grid
    g = sw.grid({"phi": [0.55, 0.58], "gamma_hat": [1e-3, 1e-2]}, n_particles=600,
                run={"strain": 3.0, "average_strain": 1.5, "target_rel_err": 0.05,
                     "max_strain": 9.0})
    assert [p.key for p in g] == [p.key for p in s.points[:4]]


def test_bad_sweep_files(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[[grid]]\nphi = [0.5]\ngamma_hat = 1e-3\nfrobnicate = 1\n')
    with pytest.raises(ValueError, match="frobnicate"):
        sw.load_sweep(path)
    path.write_text('[run]\nstrain = 1.0\n')
    with pytest.raises(ValueError, match="no points"):
        sw.load_sweep(path)
    path.write_text('[[points]]\nphi = 0.5\ngamma_hat = 1e-3\n[[points]]\nphi = 0.5\n'
                    'gamma_hat = 1e-3\n')
    with pytest.raises(ValueError, match="twice"):
        sw.load_sweep(path)


def test_sweep_survives_kill_and_restart(tmp_path):
    """SIGKILL during scene seed=2; the rerun skips seeds 0, 1 and resumes seed 2."""
    toml = write_toml(tmp_path)
    calls = tmp_path / "calls"
    kw = {"calls_dir": str(calls), "hang_seed": 2}
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})
        from cohesive_rheology import sweep as sw
        from sweep_faults import faulty_runner
        s = sw.load_sweep({str(toml)!r})
        sw.run_sweep(s, workers=0, runner=faulty_runner, runner_kw={kw!r}, progress=False,
                     order="as-given")
        """)
    s = sw.load_sweep(toml)
    ckpt2 = s.checkpoint(s.points[2])
    proc = subprocess.Popen([sys.executable, "-c", script])
    try:
        t0 = time.monotonic()
        while not ckpt2.exists():
            assert proc.poll() is None, "sweep process ended before reaching scene 2"
            assert time.monotonic() - t0 < 120, "sweep never reached scene 2"
            time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    df = sw.read_results(s.output)
    assert sorted(df["seed"]) == [0, 1]            # finished scenes were written as they ended
    assert set(df["status"]) == {"ok"}
    rep = sw.run_sweep(s, workers=0, runner=faulty_runner, runner_kw=kw, progress=False)
    assert (rep.skipped, rep.ran, rep.failed) == (2, 3, 0)
    df = sw.read_results(s.output)
    assert sorted(df["seed"]) == [0, 1, 2, 3, 4] and df["key"].is_unique
    row2 = df[df["seed"] == 2].iloc[0]
    assert bool(row2["resumed"]) and bool(row2["extra_resumed_from_checkpoint"])
    assert not ckpt2.exists()                       # removed once the scene finished
    for p in s.points[:2]:
        assert n_calls(calls, p.key) == 1            # never rerun
    assert n_calls(calls, s.points[2].key) == 2      # killed once, resumed once
    # a third run has nothing to do
    rep = sw.run_sweep(s, workers=0, runner=faulty_runner, runner_kw=kw, progress=False)
    assert rep.ran == 0 and rep.skipped == 5
    # provenance columns present
    for c in sw.PROVENANCE_COLUMNS:
        assert c in df.columns, c


def test_failures_are_recorded_and_excluded_from_fits(tmp_path):
    pytest.importorskip("lmfit")
    from cohesive_rheology.calibration import good_points

    s = sw.load_sweep(write_toml(tmp_path))
    kw = {"fail_seed": 1, "inhomogeneous_seed": 3}
    rep = sw.run_sweep(s, workers=0, runner=faulty_runner, runner_kw=kw, progress=False)
    assert (rep.ok, rep.failed) == (3, 2)
    df = sw.read_results(s.output)
    f1 = df[df.seed == 1].iloc[0]
    f3 = df[df.seed == 3].iloc[0]
    assert f1["status"] == "failed" and "FloatingPointError" in f1["failure"]
    assert f3["status"] == "failed" and f3["failure"].startswith("inhomogeneous")
    assert set(good_points(df)["seed"]) == {0, 2, 4}
    # failed scenes are finished: a rerun skips them unless asked to retry
    assert sw.run_sweep(s, workers=0, runner=faulty_runner, runner_kw=kw,
                        progress=False).ran == 0
    rep = sw.run_sweep(s, workers=0, runner=faulty_runner, retry_failed=True, progress=False)
    assert (rep.ran, rep.ok) == (2, 2)
    df = sw.read_results(s.output)
    assert len(df) == 5 and set(df["status"]) == {"ok"}


def test_classify_blow_up():
    assert sw.classify({"pressure": float("nan"), "shear_stress": 1.0})[0] == "failed"
    st, why = sw.classify({"pressure": 1.0, "shear_stress": 0.3, "extra_max_overlap": 0.6})
    assert st == "failed" and "overlap" in why
    assert sw.classify({"pressure": 1.0, "shear_stress": 0.3, "homogeneous": True}) == ("ok", "")


def test_process_pool(tmp_path):
    """Local parallel execution gives the same rows as the serial run."""
    s = sw.load_sweep(write_toml(tmp_path))
    rep = sw.run_sweep(s, workers=2, runner=faulty_runner, progress=False)
    assert rep.ok == 5
    df = sw.read_results(s.output)
    assert df["key"].is_unique and len(df) == 5
    assert (df["pressure"] > 0).all()


def test_real_engine_tiny_scene(tmp_path):
    """One short built-in DEM scene through the sweep (default runner)."""
    pytest.importorskip("numba")
    pts = [sw.SweepPoint(Scene(phi=0.58, gamma_hat=1e-2, n_particles=200, seed=0), strain=0.3,
                         average_strain=0.2)]
    s = sw.Sweep("tiny", pts, tmp_path / "tiny.csv")
    rep = sw.run_sweep(s, workers=0, progress=False)
    df = sw.read_results(s.output)
    assert rep.ran == 1, rep.failures
    assert df.loc[0, "engine"] == "builtin" and df.loc[0, "steps"] > 0
    assert df.loc[0, "status"] in ("ok", "failed")


def test_dask_scheduler(tmp_path):
    """The same sweep on a dask.distributed cluster given by its scheduler address."""
    distributed = pytest.importorskip("distributed")
    s = sw.load_sweep(write_toml(tmp_path))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        rep = sw.run_sweep(s, scheduler=cluster.scheduler_address, runner=faulty_runner,
                           progress=False)
    assert rep.ok == 5
    df = sw.read_results(s.output)
    assert df["key"].is_unique and len(df) == 5


def test_a_crashing_worker_is_recorded_and_the_sweep_goes_on(tmp_path):
    """A scene that kills its worker process (abort, as a numba segfault would) is failed;
    the other scenes, broken with the pool, are rerun and finish."""
    s = sw.load_sweep(write_toml(tmp_path))
    rep = sw.run_sweep(s, workers=2, runner=crashing_runner, runner_kw={"crash_seed": 3},
                       progress=False)
    assert (rep.ok, rep.failed) == (4, 1)
    df = sw.read_results(s.output)
    bad = df[df["status"] == "failed"]
    assert list(bad["seed"]) == [3] and "worker process died" in bad.iloc[0]["failure"]
    assert df["key"].is_unique and len(df) == 5


LAMMPS_TOML = """
name = "tiny-lammps"
output = "{out}"
engine = "lammps"
[run]
strain = 0.6
average_strain = 0.3
[scene]
mu = 0.1
n_particles = 200
seed = 2
[[points]]
phi = 0.60
gamma_hat = 2e-2
"""


def test_lammps_engine_end_to_end(tmp_path):
    """A TOML sweep with engine = "lammps": one tiny scene run by LAMMPS, its CSV row with
    provenance engine = lammps, and a rerun that skips it (the tiny run of test_lammps.py)."""
    from cohesive_rheology.dem.lammps import lib

    try:
        lib.load_lammps()
    except lib.LammpsMissingError:
        pytest.skip('needs pip install "cohesive-rheology[lammps]"')
    path = tmp_path / "lammps.toml"
    path.write_text(LAMMPS_TOML.format(out=tmp_path / "dem" / "tiny-lammps.csv"))
    s = sw.load_sweep(path)
    assert [p.engine for p in s.points] == ["lammps"]
    rep = sw.run_sweep(s, workers=0, progress=False)
    assert (rep.ran, rep.ok) == (1, 1), rep.failures
    df = sw.read_results(s.output)
    assert len(df) == 1
    row = df.iloc[0]
    assert row["engine"] == "lammps" and row["status"] == "ok"
    assert row["key"] == s.points[0].key and row["sweep"] == "tiny-lammps"
    for c in sw.PROVENANCE_COLUMNS:
        assert c in df.columns, c
    assert row["n_particles"] == 200 and row["seed"] == 2 and row["phi"] == 0.60
    sc = s.points[0].scene
    assert row["steps"] == math.ceil(0.6 * sc.steps_per_strain)
    assert row["pressure"] > 0 and row["shear_stress"] > 0 and row["pressure_err"] > 0
    assert 0.05 < row["stress_ratio"] < 2
    assert row["wall_time"] > 0 and str(row["code_version"])
    again = sw.run_sweep(s, workers=0, progress=False)
    assert (again.skipped, again.ran) == (1, 0)


def test_transient_run_setting(tmp_path, monkeypatch):
    """``transient`` is a run setting: validated, in the key only when not "fixed" (the keys of
    the committed fixed-transient runs stay what they were), and passed on to dem.run."""
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent("""
        [run]
        strain = 3.0
        average_strain = 1.5
        transient = "auto"
        max_strain = 9.0
        [[grid]]
        phi = 0.55
        gamma_hat = 1e-2
        [[points]]
        phi = 0.58
        gamma_hat = 1e-2
        transient = "fixed"
        """))
    s = sw.load_sweep(path)
    auto, fixed = s.points
    assert auto.transient == "auto" and fixed.transient == "fixed"
    same = sw.SweepPoint(auto.scene, strain=3.0, average_strain=1.5, max_strain=9.0)
    assert same.transient == "fixed" and same.key != auto.key
    with pytest.raises(ValueError, match="transient"):
        sw.SweepPoint(auto.scene, transient="sometimes")
    # every committed run of the inertial campaign keeps its key
    root = Path(__file__).resolve().parents[1]
    committed = sw.load_sweep(root / "data" / "dem" / "inertial-mu0.1.toml")
    done = set(sw.read_results(root / "data" / "dem" / "inertial-mu0.1.csv")["key"])
    assert {p.key for p in committed.points} <= done
    # the default runner hands the setting to dem.run (a keyword run_sweep's runner_kw overrides)
    import cohesive_rheology.dem as dem

    seen = []
    monkeypatch.setattr(dem, "run", lambda scene, **kw: seen.append(kw))
    sw.default_runner(auto, None)
    sw.default_runner(auto, None, transient="fixed")
    assert [k["transient"] for k in seen] == ["auto", "fixed"]
