"""Fault injection for the sweep: SIGKILL of the sweep process and of a worker, two sweeps
writing one CSV, corrupt checkpoints, dry-run rows beside DEM rows.

The DEM is replaced by the closure runner of the dry run (``sweep_faults.faulty_runner``), so
every test takes seconds; the kills are real SIGKILLs of real processes.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from cohesive_rheology import sweep as sw
from cohesive_rheology.cli import main
from sweep_faults import checkpoint_pid, faulty_runner
from test_sweep import TOML as SWEEP_TOML

HERE = Path(__file__).resolve().parent

#: test_sweep's sweep with three seeds
TOML = SWEEP_TOML.replace('name = "test"', 'name = "faults"').replace("[0, 1, 2, 3, 4]",
                                                                       "[0, 1, 2]")
assert "[0, 1, 2]" in TOML


def write_toml(tmp_path: Path) -> Path:
    path = tmp_path / "faults.toml"
    path.write_text(TOML.format(out=tmp_path / "dem" / "faults.csv"))
    return path


def start_sweep(toml: Path, kw: dict, workers: int) -> subprocess.Popen:
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(HERE)!r})
        from cohesive_rheology import sweep as sw
        from sweep_faults import faulty_runner
        s = sw.load_sweep({str(toml)!r})
        sw.run_sweep(s, workers={workers}, runner=faulty_runner, runner_kw={kw!r},
                     progress=False, order="as-given")
        """)
    return subprocess.Popen([sys.executable, "-c", script])


def wait_for(cond, proc: subprocess.Popen | None, what: str, limit: float = 120.0) -> None:
    t0 = time.monotonic()
    while not cond():
        if proc is not None:
            assert proc.poll() is None, f"sweep process ended before {what}"
        assert time.monotonic() - t0 < limit, f"never: {what}"
        time.sleep(0.05)


def sweep_hanging_at_seed_1(tmp_path: Path):
    """A pool sweep (one worker) in a subprocess whose scene seed=1 writes its checkpoint and
    hangs: (sweep, that checkpoint, runner keywords, process)."""
    toml = write_toml(tmp_path)
    s = sw.load_sweep(toml)
    kw = {"hang_seed": 1, "hang_seconds": 600.0}
    return s, s.checkpoint(s.points[1]), kw, start_sweep(toml, kw, workers=1)


def alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie counts as ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state not in ("Z", "X")


def test_killed_sweep_parent_stops_its_worker_and_keeps_the_checkpoint(tmp_path):
    """SIGKILL of the sweep process while a pool worker runs a scene: the worker ends on its
    own, the checkpoint survives, and a restarted sweep resumes the scene from it."""
    s, ckpt, kw, proc = sweep_hanging_at_seed_1(tmp_path)
    try:
        wait_for(lambda: ckpt.exists() and len(sw.read_results(s.output)) == 1, proc,
                 "the worker wrote its checkpoint and the first row was recorded")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    worker = checkpoint_pid(ckpt)
    assert worker != proc.pid
    wait_for(lambda: not alive(worker), None, "the orphaned worker ended", limit=60.0)
    assert ckpt.exists()
    rep = sw.run_sweep(s, workers=0, runner=faulty_runner, runner_kw=kw, progress=False)
    assert (rep.skipped, rep.ran, rep.failed) == (1, 2, 0)
    df = sw.read_results(s.output)
    assert sorted(df["seed"]) == [0, 1, 2] and df["key"].is_unique
    assert bool(df.loc[df["seed"] == 1, "extra_resumed_from_checkpoint"].iloc[0])
    assert not ckpt.exists()           # deleted once its row is in the CSV


def test_killed_worker_is_replaced_and_its_scene_resumes(tmp_path):
    """SIGKILL of the worker running a scene: the sweep goes on, the scene is rerun from its
    checkpoint in a fresh pool and every row ends ok."""
    s, ckpt, kw, proc = sweep_hanging_at_seed_1(tmp_path)
    try:
        wait_for(ckpt.exists, proc, "the worker wrote its checkpoint")
        os.kill(checkpoint_pid(ckpt), signal.SIGKILL)
        assert proc.wait(timeout=120) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    df = sw.read_results(s.output)
    assert sorted(df["seed"]) == [0, 1, 2] and set(df["status"]) == {"ok"}
    assert bool(df.loc[df["seed"] == 1, "extra_resumed_from_checkpoint"].iloc[0])


def test_second_writer_of_one_csv_is_refused(tmp_path, capsys):
    """Two sweeps on one CSV: the second is refused, naming the first one's PID, and the
    first one's rows are all there."""
    toml = write_toml(tmp_path)
    s = sw.load_sweep(toml)
    ckpt = s.checkpoint(s.points[0])
    proc = start_sweep(toml, {"hang_seed": 0, "hang_seconds": 600.0}, workers=0)
    try:
        wait_for(ckpt.exists, proc, "the first sweep started its scene")
        with pytest.raises(sw.OutputLockedError, match=f"pid {proc.pid} "):
            sw.run_sweep(s, workers=0, runner=faulty_runner, progress=False)
        assert main(["sweep", str(toml), "--workers", "0", "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert f"pid {proc.pid}" in err and len(err.strip().splitlines()) == 1
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    # the kernel dropped the killed holder's lock: the sweep now runs and resumes
    rep = sw.run_sweep(s, workers=0, runner=faulty_runner, progress=False)
    assert rep.ok == 3 and len(sw.read_results(s.output)) == 3


def test_corrupt_checkpoint_is_moved_aside_and_retried(tmp_path, capsys, monkeypatch):
    """A truncated checkpoint fails its scene with one message naming the file; the file is
    moved aside, the exit status is 1, and --retry-failed then runs the scene afresh."""
    toml = write_toml(tmp_path)
    s = sw.load_sweep(toml)
    ckpt = s.checkpoint(s.points[2])
    ckpt.parent.mkdir(parents=True)
    ckpt.write_bytes(b"PK\x03\x04 truncated")
    argv = ["sweep", str(toml), "--workers", "0", "--no-progress"]
    monkeypatch.setattr(sw.run, "default_runner", faulty_runner)  # the CLI's DEM runner
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert str(ckpt) in err and "--retry-failed" in err and "allow_pickle" not in err
    assert not ckpt.exists() and list(ckpt.parent.glob(ckpt.name + ".corrupt-*"))
    assert main(argv + ["--retry-failed"]) == 0
    df = sw.read_results(s.output)
    assert set(df["status"]) == {"ok"} and len(df) == 3


def test_check_checkpoint_names_the_file(tmp_path):
    for content in (b"", b"not a zip", b"PK\x03\x04"):
        f = tmp_path / "c.npz"
        f.write_bytes(content)
        with pytest.raises(sw.CorruptCheckpointError, match="c.npz"):
            sw.check_checkpoint(f)


def test_dry_run_and_dem_rows_never_share_a_csv(tmp_path):
    """A dry run into a DEM CSV is refused, a DEM sweep into a dry-run CSV too (it would skip
    its scenes), and no fit selects a dry-run row."""
    toml = write_toml(tmp_path)
    s = sw.load_sweep(toml)
    sw.run_sweep(s, workers=0, runner=sw.model_runner, progress=False)
    with pytest.raises(ValueError, match="dry-run rows"):
        sw.run_sweep(s, workers=0, runner=faulty_runner, progress=False)
    assert main(["sweep", str(toml), "--workers", "0", "--no-progress"]) == 2
    dem = tmp_path / "dem.csv"
    sw.run_sweep(sw.Sweep("dem", s.points, dem), workers=0, runner=faulty_runner,
                 progress=False)
    with pytest.raises(ValueError, match="DEM rows"):
        sw.run_sweep(sw.Sweep("dem", s.points, dem), workers=0, runner=sw.model_runner,
                     progress=False)
    from cohesive_rheology.calibration import good_points, load_dataset

    df = load_dataset([s.output, dem])
    good = good_points(df)
    assert set(good["engine"]) == {"builtin"} and len(good) == 3
    assert any("dry-run" in k for k in good.attrs["excluded"])
    assert len(good_points(df[df["engine"] == "model"])) == 0


# ------------------------------------------------------------------ DEM runs and checkpoints
@pytest.fixture
def tiny():
    pytest.importorskip("numba")
    from cohesive_rheology.dem import Scene

    return Scene(phi=0.55, gamma_hat=1e-2, n_particles=100, seed=1)


def interrupted(tmp_path, scene, **kw):
    from cohesive_rheology.dem import run
    from cohesive_rheology.dem.builtin.loop import RunInterrupted

    ck = tmp_path / "run.npz"
    with pytest.raises(RunInterrupted):
        run(scene, checkpoint=ck, checkpoint_every=1e9, _interrupt_at_strain=0.06,
            **{"progress": False, **kw})
    return ck


def test_checkpoint_of_other_run_settings_is_refused(tmp_path, tiny):
    from cohesive_rheology.dem import run
    from cohesive_rheology.dem.builtin.checkpoint import CheckpointError

    ck = interrupted(tmp_path, tiny, strain=0.2, average_strain=0.1)
    for kw, word in ((dict(strain=0.1, average_strain=0.05), "strain=0.2"),
                     (dict(strain=0.2, average_strain=0.15), "average_strain=0.1"),
                     (dict(strain=0.2, average_strain=0.1, target_rel_err=0.1),
                      "target_rel_err=None"),
                     (dict(strain=0.2, average_strain=0.1, transient="auto"), "'fixed'")):
        with pytest.raises(CheckpointError, match=word) as exc:
            run(tiny, checkpoint=ck, progress=False, **kw)
        assert str(ck) in str(exc.value)


def test_damaged_checkpoint_arrays_are_refused(tmp_path, tiny):
    import numpy as np

    from cohesive_rheology.dem import run
    from cohesive_rheology.dem.builtin.checkpoint import CheckpointError

    kw = dict(strain=0.1, average_strain=0.05, progress=False)
    ck = interrupted(tmp_path, tiny, **kw)
    with np.load(ck, allow_pickle=False) as z:
        a = {k: z[k] for k in z.files}
    short = dict(a, sample_strain=a["sample_strain"][:-1])      # samples cut short
    edited = dict(a, pos=a["pos"] + 1e-9)                        # one array edited
    for name, arrays, word in (("short", short, "unequal lengths|checksum"),
                               ("edited", edited, "checksum")):
        f = tmp_path / f"{name}.npz"
        np.savez(f, **arrays)
        with pytest.raises(CheckpointError, match=word):
            run(tiny, checkpoint=f, **kw)


def test_unreadable_checkpoint_is_one_clear_error(tmp_path, tiny):
    from cohesive_rheology.dem import run
    from cohesive_rheology.dem.builtin.checkpoint import CheckpointError

    f = tmp_path / "bad.npz"
    for content in (b"", b"garbage", b"PK\x03\x04"):
        f.write_bytes(content)
        with pytest.raises(CheckpointError, match="bad.npz.*resume=False") as exc:
            run(tiny, strain=0.1, average_strain=0.05, checkpoint=f, progress=False)
        assert "allow_pickle" not in str(exc.value)


def test_max_overlap_survives_a_resume(tmp_path, tiny):
    import json

    import numpy as np

    from cohesive_rheology.dem import run

    kw = dict(strain=0.1, average_strain=0.05, progress=False)
    ck = interrupted(tmp_path, tiny, **kw)
    with np.load(ck, allow_pickle=False) as z:
        assert json.loads(str(z["meta"]))["max_overlap"] > 0
    res = run(tiny, checkpoint=ck, **kw)
    ref = run(tiny, **kw)
    assert res.extra["max_overlap"] == ref.extra["max_overlap"] > 0


def test_committed_old_checkpoint_resumes_with_a_warning(tmp_path):
    """The committed format-3 checkpoint has no settings or checksum: accepted, with a
    warning that only the scene and the shapes were checked."""
    pytest.importorskip("numba")
    import shutil

    from cohesive_rheology.dem.builtin.checkpoint import load_checkpoint
    from test_dem_reference import CHECKPOINT, SCENES

    ck = tmp_path / "old.npz"
    shutil.copy(CHECKPOINT, ck)
    with pytest.warns(UserWarning, match="no run settings"):
        state, rows, meta = load_checkpoint(ck, SCENES["hookean"][0], {"strain": 1.0})
    assert rows and "settings" not in meta


def test_unwritable_checkpoint_is_refused_before_the_work(tmp_path, tiny, monkeypatch):
    from cohesive_rheology.dem import run
    from cohesive_rheology.dem.builtin import loop

    def no_work(*a, **k):
        raise AssertionError("the run started before its checkpoint path was checked")

    monkeypatch.setattr(loop, "prepare", no_work)
    (tmp_path / "a-file").write_text("")
    with pytest.raises(OSError, match="a-file"):
        run(tiny, strain=0.1, average_strain=0.05, progress=False,
            checkpoint=tmp_path / "a-file" / "c.npz")
    monkeypatch.undo()
    res = run(tiny, strain=0.1, average_strain=0.05, progress=False,
              checkpoint=tmp_path / "new" / "sub" / "c.npz")     # a missing folder is created
    assert res.steps > 0 and (tmp_path / "new" / "sub" / "c.npz").exists()


@pytest.mark.parametrize("engine", ["builtin", "lammps"])
@pytest.mark.parametrize("kw,word", [
    (dict(strain=float("inf"), average_strain=1.0), "strain must be finite"),
    (dict(strain=1.0, average_strain=float("nan")), "average_strain must be finite"),
    (dict(strain=1.0, average_strain=0.5, max_strain=float("nan"), target_rel_err=0.1),
     "max_strain must be finite"),
    (dict(strain=1.0, average_strain=0.5, target_rel_err=float("inf")), "target_rel_err"),
    (dict(strain=1e4, average_strain=0.5), "max_steps"),
])
def test_absurd_runs_are_refused_before_any_work(kw, word, engine):
    from cohesive_rheology.dem import Scene, run

    with pytest.raises(ValueError, match=word):
        run(Scene(phi=0.6, gamma_hat=1e-3, n_particles=100), engine=engine, progress=False,
            **kw)


@pytest.mark.parametrize("field,value", [
    ("gamma_hat", 1e-300), ("gamma_hat", 10.0), ("mu", 1e9), ("n_particles", 10**9),
    ("seed", 2**40), ("dt_fraction", 1e-12), ("bond", 5.0)])
def test_scene_fields_have_sane_bounds(field, value):
    from cohesive_rheology.dem import Scene

    kw = {"phi": 0.6, "gamma_hat": 1e-3, field: value}
    if field == "bond":
        kw["cohesion"] = "vdw"
    with pytest.raises(ValueError, match=field):
        Scene(**kw)


def test_long_run_is_allowed_when_asked(monkeypatch):
    """max_steps=None lifts the limit (the run itself is stubbed: only the check is tested)."""
    from cohesive_rheology.dem import Scene, run
    from cohesive_rheology.dem.builtin import loop

    monkeypatch.setattr(loop, "run_builtin", lambda *a, **k: "ran")
    sc = Scene(phi=0.6, gamma_hat=1e-7, n_particles=100)
    with pytest.raises(ValueError, match="1.24e\\+09 time steps"):
        run(sc, strain=4.0, average_strain=2.0, progress=False)
    assert run(sc, strain=4.0, average_strain=2.0, progress=False, max_steps=None) == "ran"
