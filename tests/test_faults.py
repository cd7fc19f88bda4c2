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

HERE = Path(__file__).resolve().parent

TOML = """
name = "faults"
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
seed = [0, 1, 2]
"""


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
    toml = write_toml(tmp_path)
    s = sw.load_sweep(toml)
    ckpt = s.checkpoint(s.points[1])
    kw = {"hang_seed": 1, "hang_seconds": 600.0}
    proc = start_sweep(toml, kw, workers=1)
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
    toml = write_toml(tmp_path)
    s = sw.load_sweep(toml)
    ckpt = s.checkpoint(s.points[1])
    kw = {"hang_seed": 1, "hang_seconds": 600.0}
    proc = start_sweep(toml, kw, workers=1)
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
