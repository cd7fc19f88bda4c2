"""Running a scene with LAMMPS: the same :class:`Scene` in, the same :class:`ShearResult` out.

``cohesive_rheology.dem.run(scene, strain, average_strain, engine="lammps", ranks=n)`` calls
:func:`run_lammps`, which

1. prepares the packing (by default the built-in engine's
   :func:`~cohesive_rheology.dem.builtin.prepare`: random sequential addition, frictionless
   compression to phi; written as a LAMMPS data file, so both engines start from the identical
   configuration), or inside LAMMPS (``preparation="lammps"``);
2. writes a self-contained LAMMPS input deck ``in.lammps`` (plus ``packing.data`` and, for vdW,
   ``vdw.table``) into ``workdir`` (see :mod:`.deck` for the translation of Eqs. (1)-(5));
3. runs it through the LAMMPS Python module from the PyPI wheel, in this process for
   ``ranks=1`` or under ``mpiexec -n ranks`` of the ``mpich`` wheel for ``ranks > 1``;
4. reads the time series the deck wrote (stress tensor of Eq. (5), Z, Z_2, overlaps,
   temperature, velocity and volume-fraction profiles) and builds the :class:`ShearResult` with
   the same block averaging as the built-in engine
   (:func:`~cohesive_rheology.dem.result.result_from_samples`).

The deck in ``workdir`` runs by hand as well: ``lmp -in in.lammps`` or
``mpirun -n 4 lmp -in in.lammps`` (see ``docs/running_at_scale.md``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from .deck import (
    DATA_FILE,
    DECK_FILE,
    PROFILE_FILE,
    TABLE_FILE,
    TS_COLUMNS,
    TS_FILE,
    DeckOptions,
    build_deck,
    write_data_file,
)
from .driver import (
    CONFIG_FILE,
    STATUS_FILE,
    LammpsRunError,
    drive,
    read_profiles,
    read_timeseries,
)
from .lib import (
    INSTALL_HINT,
    LammpsMissingError,
    lammps_env,
    lammps_info,
    load_lammps,
    mpiexec_path,
)
from ...provenance import code_version
from ..result import ShearResult, result_from_samples
from ..scene import Scene, check_run_lengths
from ..stationarity import TRANSIENT_MODES

__all__ = [
    "run_lammps",
    "write_deck",
    "read_lammps_run",
    "LammpsMissingError",
    "LammpsRunError",
    "PREPARATIONS",
]

PREPARATIONS = ("builtin", "lammps")


def _sample_every(scene: Scene) -> int:
    """Steps between samples: every 0.005 strain, but at least 20 steps."""
    return max(20, int(round(0.005 * scene.steps_per_strain)))


def _packing(scene: Scene) -> np.ndarray:
    """Positions of the built-in engine's preparation for ``scene`` (same seed, same packing)."""
    from ..builtin import prepare

    st = prepare(scene)
    return np.array(st.pos, dtype=float)


def write_deck(
    scene: Scene,
    workdir: str | Path,
    *,
    shear_steps: int,
    preparation: str = "builtin",
    positions: np.ndarray | None = None,
    sample_every: int | None = None,
    skin: float = 0.1,
    n_bins: int | None = None,
    prep_steps: int | None = None,
    vdw_rel_tol: float = 5e-4,
) -> dict[str, Any]:
    """Write the LAMMPS input deck (and data / table files) for ``scene`` into ``workdir``.

    Parameters
    ----------
    scene : Scene
        State point and model.
    workdir : path
        Directory for the deck and everything LAMMPS writes (created if needed).
    shear_steps : int
        Shear steps the deck runs when started by hand (``lmp -in in.lammps``).
    preparation : {"builtin", "lammps"}
        "builtin": the built-in engine's packing (or ``positions``) as ``packing.data``;
        "lammps": random insertion at phi = 0.3 and frictionless compression inside LAMMPS.
    positions : ndarray, shape (N, 3), optional
        A packing to use instead of preparing one ("builtin" preparation only).
    sample_every : int, optional
        Steps between samples (default every 0.005 strain, at least 20 steps).
    skin : float
        Neighbour skin (units of d).
    n_bins : int, optional
        Profile bins across z (default as the built-in engine: about 2 d wide).
    prep_steps : int, optional
        Compression steps of the "lammps" preparation (default ``40 L / dt``, about 0.025 d per
        unit time wall speed).
    vdw_rel_tol : float
        Largest relative force error of the vdW table (Eq. (3)).

    Returns
    -------
    dict
        ``deck`` (path), ``sample_every``, ``n_bins``, ``prep_wall`` (seconds of the built-in
        preparation), and for vdW ``table_rel_err`` and ``table_points``.
    """
    from ..builtin.observables import n_profile_bins

    if preparation not in PREPARATIONS:
        raise ValueError(f"preparation must be one of {PREPARATIONS}, got {preparation!r}")
    if shear_steps < 0:
        raise ValueError(f"shear_steps must be >= 0, got {shear_steps}")
    if not 0.0 < skin <= 1.0:
        raise ValueError(f"skin must be in (0, 1] (units of d), got {skin}")
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    info: dict[str, Any] = {}
    ns = _sample_every(scene) if sample_every is None else int(sample_every)
    if ns < 1:
        raise ValueError(f"sample_every must be >= 1, got {sample_every}")
    nb = n_profile_bins(scene.box_length) if n_bins is None else int(n_bins)
    table = None
    if scene.cohesion == "vdw" and scene.bond > 0:
        from .table import make_vdw_table

        table = make_vdw_table(scene, rel_tol=vdw_rel_tol)
        table.write(workdir / TABLE_FILE)
        info["table_rel_err"] = table.rel_err
        info["table_points"] = table.near.n + table.far.n
    t0 = time.perf_counter()
    if preparation == "builtin":
        pos = _packing(scene) if positions is None else np.asarray(positions, dtype=float)
        write_data_file(workdir / DATA_FILE, scene, pos)
        prep = "data"
    else:
        if positions is not None:
            raise ValueError("positions are only used with preparation='builtin'")
        prep = "lammps"
    info["prep_wall"] = time.perf_counter() - t0
    if prep_steps is None:
        prep_steps = int(40.0 * scene.box_length / scene.dt)
    opts = DeckOptions(
        shear_steps=int(shear_steps),
        sample_every=ns,
        n_bins=nb,
        skin=skin,
        prep=prep,
        prep_steps=int(prep_steps),
    )
    header = (
        f"cohesive_rheology {code_version()} LAMMPS deck (engine='lammps')\n"
        f"preparation: {preparation}; steps per unit strain: {scene.steps_per_strain:.6g}"
    )
    text = build_deck(scene, opts, table=table, header=header)
    deck = workdir / DECK_FILE
    deck.write_text(text)
    info.update({"deck": str(deck), "sample_every": ns, "n_bins": nb, "skin": skin})
    return info


def run_lammps(
    scene: Scene,
    *,
    strain: float,
    average_strain: float,
    ranks: int = 1,
    workdir: str | Path | None = None,
    target_rel_err: float | None = None,
    max_strain: float | None = None,
    progress: bool = True,
    quiet: bool = False,
    preparation: str = "builtin",
    positions: np.ndarray | None = None,
    sample_every: int | None = None,
    skin: float = 0.1,
    chunk_strain: float | None = None,
    timeout: float | None = None,
    transient: str = "fixed",
    **kw: Any,
) -> ShearResult:
    """Run ``scene`` in LAMMPS and return a :class:`ShearResult` with ``engine="lammps"``.

    Parameters
    ----------
    scene : Scene
        State point and model (every contact and cohesion model of the built-in engine).
    strain : float
        Total shear strain ``gdot t`` (> 0).
    average_strain : float
        Strain at the end over which averages are taken, ``0 < average_strain <= strain``.
    ranks : int
        MPI ranks; ``ranks > 1`` launches ``mpiexec -n ranks`` of the ``mpich`` wheel.
    workdir : path, optional
        Where the deck, the data and LAMMPS's output go (default: a new temporary directory,
        kept; its path is in ``result.extra["workdir"]``).
    target_rel_err : float, optional
        Stop once the relative standard errors of p and tau are both below this value (checked
        after ``strain``; the transient ``strain - average_strain`` is always discarded),
        up to ``max_strain``.
    max_strain : float, optional
        Upper bound with ``target_rel_err`` or ``transient="auto"`` (default ``4 * strain``).
    progress : bool
        tqdm progress bar with strain, running p and eta.
    transient : {"fixed", "auto"}
        Window rule, as for the built-in engine (:func:`cohesive_rheology.dem.run`): with
        ``"auto"`` the start of the window moves by the MSER rule when it drifts, and the run
        goes on (up to ``max_strain``) until the window is stationary.
    quiet : bool
        Same as ``progress=False``.
    preparation : {"builtin", "lammps"}
        Packing from the built-in engine's preparation (default; identical start for both
        engines) or LAMMPS's own insertion and compression.
    positions : ndarray, optional
        A ready packing (N, 3) to start from.
    sample_every : int, optional
        Steps between samples (default every 0.005 strain, at least 20).
    skin : float
        Neighbour skin (d).
    chunk_strain : float, optional
        Strain per ``run`` chunk of the driver (fabric sampling and target checks; default
        ``min(strain / 40, 0.25)``).
    timeout : float, optional
        Seconds after which an ``mpiexec`` run is killed (``ranks > 1``).

    Returns
    -------
    ShearResult
        ``engine="lammps"``; ``extra`` holds the LAMMPS version, ranks, workdir, deck path,
        preparation, table error and timings.

    Raises
    ------
    LammpsMissingError
        If LAMMPS is not installed (``pip install "cohesive-rheology[lammps]"``).
    LammpsRunError
        If LAMMPS stops with an error or the run blows up.
    """
    if kw:
        raise ValueError(f"unknown options for the LAMMPS engine: {sorted(kw)}")
    strain, average_strain = check_run_lengths(scene, strain, average_strain)
    if isinstance(ranks, bool) or not isinstance(ranks, (int, np.integer)) or ranks < 1:
        raise ValueError(f"ranks must be a positive integer, got {ranks!r}")
    if target_rel_err is not None and not target_rel_err > 0:
        raise ValueError(f"target_rel_err must be > 0 or None, got {target_rel_err}")
    if transient not in TRANSIENT_MODES:
        raise ValueError(f"transient must be one of {TRANSIENT_MODES}, got {transient!r}")
    open_ended = target_rel_err is not None or transient == "auto"
    if max_strain is None:
        max_strain = 4.0 * strain if open_ended else strain
    if max_strain < strain:
        raise ValueError(f"max_strain must be >= strain={strain}, got {max_strain}")
    if not open_ended:
        max_strain = strain
    if chunk_strain is not None and not chunk_strain > 0:
        raise ValueError(f"chunk_strain must be > 0, got {chunk_strain}")
    progress = bool(progress) and not quiet
    load_lammps()  # fail early and clearly if LAMMPS is missing
    t_start = time.perf_counter()

    if workdir is None:
        workdir = Path(tempfile.mkdtemp(prefix="cohesive_rheology_lammps_"))
    workdir = Path(workdir).resolve()
    steps_per_strain = scene.steps_per_strain
    min_steps = int(math.ceil(strain * steps_per_strain))
    max_steps = int(math.ceil(max_strain * steps_per_strain))
    info = write_deck(
        scene,
        workdir,
        shear_steps=min_steps,
        preparation=preparation,
        positions=positions,
        sample_every=sample_every,
        skin=skin,
    )
    ns = info["sample_every"]
    cs = min(strain / 40.0, 0.25) if chunk_strain is None else chunk_strain
    chunk = max(ns, int(round(cs * steps_per_strain / ns)) * ns)
    transient_steps = int((strain - average_strain) * steps_per_strain)
    cfg = {
        "workdir": str(workdir),
        "min_steps": min_steps,
        "max_steps": max_steps,
        "chunk_steps": chunk,
        "sample_every": ns,
        "dt": scene.dt,
        "gdot": scene.shear_rate,
        "transient_steps": transient_steps,
        "target_rel_err": target_rel_err,
        "transient": transient,
        "progress": progress,
    }
    (workdir / CONFIG_FILE).write_text(json.dumps(cfg, indent=1))
    for stale in (TS_FILE, PROFILE_FILE, STATUS_FILE):
        (workdir / stale).unlink(missing_ok=True)
    for old in workdir.glob("fabric.*.dat"):
        old.unlink()
    if ranks == 1:
        status = drive(cfg)
    else:
        status = _drive_mpi(workdir, int(ranks), timeout, progress)
    wall = time.perf_counter() - t_start
    res = _collect(
        scene,
        workdir,
        status,
        strain=strain,
        average_strain=average_strain,
        transient_steps=transient_steps,
        wall=wall,
        transient=transient,
    )
    extra = dict(res.extra)
    extra.update(
        {
            "ranks": int(status.get("ranks", ranks)),
            "workdir": str(workdir),
            "deck": info["deck"],
            "preparation": preparation,
            "prep_wall": info["prep_wall"] + status.get("prep_wall", 0.0),
            "sample_every": ns,
            "skin": skin,
            "stopped_by": status.get("stopped_by", "strain"),
            "stop_checks": status.get("checks"),
        }
    )
    for k in ("table_rel_err", "table_points"):
        if k in info:
            extra[k] = info[k]
    try:
        extra.update(lammps_info())
    except Exception:  # pragma: no cover
        pass
    return dataclasses.replace(res, extra=extra)


def read_lammps_run(scene: Scene, workdir: str | Path, *, average_strain: float,
                    transient: str = "fixed") -> ShearResult:
    """:class:`ShearResult` of a deck that was run by hand (``lmp -in in.lammps``, ``srun ...``).

    Parameters
    ----------
    scene : Scene
        The scene the deck was written for (:func:`write_deck`).
    workdir : path
        The deck's directory, holding ``timeseries.dat`` and ``profiles.dat`` and ``log.lammps``.
    average_strain : float
        Strain at the end of the run over which to average (> 0).
    transient : {"fixed", "auto"}
        Window rule (:func:`cohesive_rheology.dem.stationarity.choose_window`).

    Notes
    -----
    Runs by hand write no contact fabric, so ``z_ext`` and ``z_com`` are nan; the wall time is
    LAMMPS's loop time from ``log.lammps`` (nan if there is none).
    """
    import re

    workdir = Path(workdir)
    if not average_strain > 0:
        raise ValueError(f"average_strain must be > 0, got {average_strain}")
    ts = read_timeseries(workdir / TS_FILE)
    if ts.size == 0:
        raise LammpsRunError(f"no samples in {workdir / TS_FILE}")
    steps = int(ts[-1, 0])
    loop, ranks = math.nan, 1
    log = workdir / "log.lammps"
    if log.exists():
        loops = re.findall(
            r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps", log.read_text()
        )
        if loops:
            loop = float(loops[-1][0])
            ranks = int(loops[-1][1])
    run_strain = steps * scene.dt * scene.shear_rate
    if average_strain > run_strain:
        raise ValueError(
            f"average_strain={average_strain} exceeds the strain run ({run_strain:.4g})"
        )
    transient_steps = int((run_strain - average_strain) * scene.steps_per_strain)
    status = {"steps": steps, "shear_wall": loop}
    res = _collect(
        scene,
        workdir,
        status,
        strain=run_strain,
        average_strain=average_strain,
        transient_steps=transient_steps,
        wall=loop,
        transient=transient,
    )
    extra = dict(
        res.extra,
        ranks=ranks,
        workdir=str(workdir),
        deck=str(workdir / DECK_FILE),
        read_from_files=True,
    )
    return dataclasses.replace(res, extra=extra)


def _drive_mpi(
    workdir: Path, ranks: int, timeout: float | None, progress: bool = False
) -> dict[str, Any]:
    """Run the driver under ``mpiexec -n ranks`` and return its status.

    With ``progress`` the ranks' stderr (rank 0's tqdm bar) goes to this process's stderr.
    """
    cmd = [
        str(mpiexec_path()),
        "-n",
        str(ranks),
        sys.executable,
        "-m",
        "cohesive_rheology.dem.lammps.driver",
        str(workdir / CONFIG_FILE),
    ]
    env = lammps_env()
    proc = subprocess.run(
        cmd,
        cwd=workdir,
        env=env,
        timeout=timeout,
        stdout=subprocess.PIPE,
        stderr=None if progress else subprocess.PIPE,
        text=True,
    )
    err = proc.stderr or ""
    (workdir / "mpiexec.out").write_text(proc.stdout + "\n--- stderr ---\n" + err)
    if proc.returncode != 0:
        tail = "\n".join((err or proc.stdout).strip().splitlines()[-8:])
        log = workdir / "log.lammps"
        if log.exists():
            errs = [ln for ln in log.read_text().splitlines() if "ERROR" in ln]
            if errs:
                tail += "\n" + errs[-1]
        raise LammpsRunError(
            f"mpiexec -n {ranks} LAMMPS run failed (exit {proc.returncode}):\n{tail}\n"
            f"(files in {workdir}; {INSTALL_HINT} if MPI is missing)"
        )
    status_path = workdir / STATUS_FILE
    if not status_path.exists():
        raise LammpsRunError(f"the MPI run wrote no {STATUS_FILE} in {workdir}")
    return json.loads(status_path.read_text())


def _collect(
    scene: Scene,
    workdir: Path,
    status: dict[str, Any],
    *,
    strain: float,
    average_strain: float,
    transient_steps: int,
    wall: float,
    transient: str = "fixed",
) -> ShearResult:
    """Read the LAMMPS output files and build the :class:`ShearResult`."""
    ts = read_timeseries(workdir / TS_FILE)
    if ts.size == 0:
        raise LammpsRunError(f"LAMMPS wrote no samples to {workdir / TS_FILE}")
    col = {name: 1 + i for i, name in enumerate(TS_COLUMNS)}
    n = scene.n_particles
    steps = ts[:, 0]
    strain_s = steps * scene.dt * scene.shear_rate
    stress = ts[:, [col[c] for c in ("pxx", "pyy", "pzz", "pxy", "pxz", "pyz")]]
    contacts2 = ts[:, col["contacts2"]]
    with np.errstate(invalid="ignore", divide="ignore"):
        z2 = np.where(ts[:, col["z2_n"]] > 0, ts[:, col["z2_sum"]] / ts[:, col["z2_n"]], 0.0)
        overlap = np.where(contacts2 > 0, (1.0 - ts[:, col["mean_dist"]]) / scene.diameter, 0.0)
    ke = ts[:, col["ke_xx"]] + ts[:, col["ke_yy"]] + ts[:, col["ke_zz"]]
    samples: dict[str, Any] = {
        "strain": strain_s,
        "stress": stress,
        "coordination": contacts2 / n,
        "z2": z2,
        "overlap": overlap,
        "temperature": ke / (3.0 * n * scene.mass),
    }
    prof_path = workdir / PROFILE_FILE
    if prof_path.exists():
        psteps, blocks = read_profiles(prof_path)
        if psteps.size:
            # columns: Coord1 Ncount v_vxp density/number
            idx = np.searchsorted(psteps, steps)
            ok = (idx < psteps.size) & (psteps[np.minimum(idx, psteps.size - 1)] == steps)
            if ok.all():
                blk = blocks[idx]
                g = scene.shear_rate * scene.box_length
                samples["velocity_profile"] = blk[:, :, 2] / g
                samples["phi_profile"] = blk[:, :, 3] * scene.mass / scene.density
    # the averaging window of result_from_samples: the last (run strain - transient)
    run_strain = float(strain_s[-1])
    avg = max(run_strain - transient_steps * scene.dt * scene.shear_rate, 1e-12)
    res = result_from_samples(
        scene,
        samples,
        average_strain=min(avg, run_strain) if run_strain > 0 else average_strain,
        steps=int(status["steps"]),
        wall_time=wall,
        shear_wall_time=float(status["shear_wall"]),
        engine="lammps",
        transient=transient,
    )
    # contact fabric by quadrant (Fig. 5), summed over ranks, averaged over the window
    fab = None
    for f in sorted(workdir.glob("fabric.*.dat")):
        a = np.loadtxt(f, ndmin=2)
        if a.size:
            fab = a if fab is None else _add_fabric(fab, a)
    z_ext = z_com = math.nan
    if fab is not None:
        # the window the result averaged over (later than transient_steps if "auto" moved it)
        sel = fab[:, 0] * scene.dt * scene.shear_rate >= res.transient_strain - 1e-12
        if sel.any():
            z_ext = float(2.0 * fab[sel, 1].mean() / n)
            z_com = float(2.0 * fab[sel, 2].mean() / n)
    return dataclasses.replace(res, z_ext=z_ext, z_com=z_com)


def _add_fabric(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    m = min(a.shape[0], b.shape[0])
    out = a[:m].copy()
    out[:, 1:] += b[:m, 1:]
    return out
