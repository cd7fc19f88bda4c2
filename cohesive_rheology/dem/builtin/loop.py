"""The built-in engine's run: preparation, time loop, sampling, checkpoints, early stop.

The numba kernels (:mod:`.kernels`) integrate many steps per call; this module owns everything
around them: the random packing compressed to the target volume fraction, chunks of steps
between samples, the tqdm progress bar, periodic checkpoints (:mod:`.checkpoint`) and resume,
blow-up detection with errors that say what to change, and the stop on a target relative
error or a stationary window.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..result import ShearResult, result_from_samples
from ..scene import Scene
from ..stationarity import TRANSIENT_MODES, check_due, stop_check
from . import kernels as K
from . import observables as obs
from .checkpoint import load_checkpoint, save_checkpoint
from .layout import (ACC_COUNT, BAD_POSITION, N_ACC, NEED_CAPACITY, NEED_FAR_CAPACITY, OK,
                     OVERLAP_BLOWUP, SF_OFFSET, SF_TIME, SF_VMAX)
from .state import DEFAULT_SKIN, DEMBlowUpError, DEMState, far_capacity, kernel_params, new_state

__all__ = [
    "OVERLAP_LIMIT",
    "PHI_RSA",
    "SPEED_LIMIT_MIN",
    "RunInterrupted",
    "advance",
    "prepare",
    "run_builtin",
    "spatial_order",
]

#: Blow-up bound on the overlap (units of d).
OVERLAP_LIMIT = 0.25
#: Blow-up bound on a particle's peculiar speed (units of sqrt(k/rho_s d^2) ... i.e. d/t).
SPEED_LIMIT_MIN = 2.0
#: Largest volume fraction of the random sequential addition before compression.
PHI_RSA = 0.30


class RunInterrupted(RuntimeError):
    """Raised by the test hook ``_interrupt_at_strain`` after writing a checkpoint."""

def advance(state: DEMState, prm: np.ndarray, dt: float, n_steps: int, acc: np.ndarray,
            acc_every: int = 1) -> float:
    """Integrate ``n_steps`` steps, growing the pair arrays when needed; returns the largest
    overlap seen.  Stresses are accumulated into ``acc`` every ``acc_every``-th step.
    Raises :class:`DEMBlowUpError` on instability.

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.dem import Scene
    >>> from cohesive_rheology.dem.builtin import advance, kernel_params, prepare
    >>> from cohesive_rheology.dem.builtin.layout import ACC_COUNT, N_ACC
    >>> sc = Scene(phi=0.55, gamma_hat=1e-2, n_particles=100, seed=1)
    >>> st = prepare(sc)
    >>> acc = np.zeros(N_ACC)
    >>> overlap = advance(st, kernel_params(sc), sc.dt, 100, acc, acc_every=4)
    >>> st.steps, float(acc[ACC_COUNT])     # 100 steps, the stress accumulated every 4th
    (100, 25.0)
    """
    state._ensure_scratch()
    s = state.scratch
    done = 0
    max_delta = 0.0
    vel_limit = max(SPEED_LIMIT_MIN, 20.0 * state.gdot * state.L)
    while done < n_steps:
        status, k, nreb, needed, md = K.run_steps(
            state.pos, state.vel, state.omega, state.force, state.torque, state.disp,
            state.nl_start, state.nl_j, state.hist, state.fl_start, state.fl_j,
            s["nb_start"], s["nb_j"], s["nb_hist"], s["nbf_start"], s["nbf_j"],
            s["head"], s["nxt"], s["stamp"], state.L, state.ncell, state.r_list, state.r_near,
            state.skin, state.gdot, prm, dt, n_steps - done, state.sf, acc, OVERLAP_LIMIT,
            vel_limit, acc_every,
        )
        done += k
        state.rebuilds += nreb
        max_delta = max(max_delta, md)
        if status == OK:
            break
        if status == NEED_CAPACITY or status == NEED_FAR_CAPACITY:
            state.grow(needed, far=status == NEED_FAR_CAPACITY)
            s = state.scratch
            continue
        sc = state.scene
        where = (f"at strain {state.strain:.4g} (time {state.sf[SF_TIME]:.4g}, "
                 f"step {state.steps + done})")
        if status == BAD_POSITION:
            raise DEMBlowUpError(
                f"particle {needed} is at {state.pos[needed].tolist()}, not finite or outside the "
                f"box [0, {state.L:.6g}]^3, {where}: the integration broke down. Reduce dt_fraction "
                f"(now {sc.dt_fraction:.3g}) or the shear rate"
            )
        if status == OVERLAP_BLOWUP:
            raise DEMBlowUpError(
                f"overlap {md:.3g} d exceeded the bound {OVERLAP_LIMIT} d {where}: the contacts are "
                f"too soft or the time step too large for this state point (dt_fraction="
                f"{sc.dt_fraction:.3g} of t_c, gamma_hat={sc.gamma_hat:.3g}, phi={sc.phi}). Reduce "
                "dt_fraction, the shear rate or the Bond number"
                + (", or lower hertz_overlap_ref (stiffer Hertz time step)" if sc.contact == "hertz" else "")
            )
        what = (f"a particle speed exceeded {vel_limit:.3g} (d per unit time)"
                if math.isfinite(state.sf[SF_VMAX])
                else "a particle velocity became infinite or NaN")
        raise DEMBlowUpError(
            f"{what} {where}: the integration is "
            f"unstable (energy runaway). Reduce dt_fraction (now {sc.dt_fraction:.3g}; t_c/50 = 0.02 "
            "is safe for Hookean contact)"
            + (" or hertz_overlap_ref" if sc.contact == "hertz" else "")
        )
    state.steps += done
    return max_delta


def spatial_order(pos: np.ndarray, L: float, ncell: int) -> np.ndarray:
    """Permutation that numbers particles cell by cell (cells of edge ``L / ncell``, ordered
    z, y, x; stable within a cell), for memory locality of the pair loop.

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.dem.builtin import spatial_order
    >>> pos = np.array([[1.5, 0.5, 0.5], [0.5, 0.5, 0.5], [0.5, 1.5, 0.5]])
    >>> spatial_order(pos, 2.0, 2).tolist()
    [1, 0, 2]
    """
    c = np.minimum((np.asarray(pos) / (L / ncell)).astype(np.int64), ncell - 1)
    key = (c[:, 2] * ncell + c[:, 1]) * ncell + c[:, 0]
    return np.argsort(key, kind="stable")


def prepare(scene: Scene, *, skin: float = DEFAULT_SKIN, quiet: bool = True) -> DEMState:
    """Random packing at the target volume fraction, at rest in the sheared frame.

    Random sequential addition of hard spheres at ``min(phi, 0.30)``, then isotropic
    compression in steps of 1.5 % in phi with frictionless, cohesionless, damped dynamics until
    overlaps relax (below 1 % of d while phi < 0.62), then relaxation at the target phi.  The
    peculiar velocities are then set to zero, i.e. shear starts from the linear velocity profile.
    Seeded by ``scene.seed``; the same scene gives the same packing.  The particles are then
    numbered cell by cell (:func:`spatial_order`) for memory locality of the pair loop.

    Examples
    --------
    >>> from cohesive_rheology.dem import Scene
    >>> from cohesive_rheology.dem.builtin import prepare
    >>> st = prepare(Scene(phi=0.55, gamma_hat=1e-2, n_particles=100, seed=1))
    >>> st.n, st.steps, float(abs(st.vel).max())
    (100, 0, 0.0)
    """
    n = scene.n_particles
    L_target = scene.box_length
    phi0 = min(scene.phi, PHI_RSA)
    L0 = L_target * (scene.phi / phi0) ** (1.0 / 3.0)
    pos, placed = K.random_sequential_packing(n, L0, scene.diameter, scene.seed, 200 * n + 10000)
    if placed < n:  # pragma: no cover - phi0 = 0.30 is far below the RSA limit
        raise RuntimeError(f"random sequential addition placed only {placed} of {n} spheres")
    prm = kernel_params(scene, preparation=True)
    dt = 0.04
    phi = phi0
    st = new_state(scene, pos, L0, 0.0, skin, scene.diameter)
    acc = np.zeros(N_ACC)
    while True:
        if phi < scene.phi:
            phi_new = min(scene.phi, phi * 1.015)
            fac = (phi / phi_new) ** (1.0 / 3.0)
            phi = phi_new
            L = L_target * (scene.phi / phi) ** (1.0 / 3.0)
            if phi == scene.phi:
                L = L_target
            fac = L / st.L
            st.pos *= fac
            st.L = L
            st.ncell = max(1, int(L / st.r_list))
            K.wrap_positions(st.pos, st.L, 0.0)
            st.rebuild()
            K.compute_forces(st.pos, st.vel, st.omega, st.nl_start, st.nl_j, st.hist,
                             st.fl_start, st.fl_j, st.L, 0.0, 0.0, prm, dt, False, st.force,
                             st.torque, acc, False)
            tol = 0.01 if phi < 0.62 else 0.5
            for _ in range(10):
                md = advance(st, prm, dt, 40, acc)
                if md < tol:
                    break
        else:
            advance(st, prm, dt, 400, acc)
            break
    # rest in the sheared frame, clean history, zero clock
    st.vel[:] = 0.0
    st.omega[:] = 0.0
    st.hist[:] = 0.0
    st.sf[:] = 0.0
    st.steps = 0
    st.rebuilds = 0
    st.gdot = scene.shear_rate
    st.r_list = scene.r_cut + skin
    st.ncell = max(1, int(st.L / st.r_list))
    # number the particles cell by cell (z, y, x) so that neighbours sit close in memory:
    # the force loop then reads its partners from nearby cache lines (a few % faster)
    st.pos[:] = st.pos[spatial_order(st.pos, st.L, st.ncell)]
    st.scratch = {}
    st.nl_start[:] = 0  # the old list refers to the old numbering (no history to carry)
    st.fl_start[:] = 0
    st.fl_j = np.zeros(far_capacity(st.n, st.L, st.r_near, st.r_list), np.int64)
    st.rebuild()
    prm_run = kernel_params(scene)
    K.compute_forces(st.pos, st.vel, st.omega, st.nl_start, st.nl_j, st.hist, st.fl_start,
                     st.fl_j, st.L, st.sf[SF_OFFSET], st.gdot, prm_run, scene.dt, False, st.force,
                     st.torque, acc, False)
    return st


# ------------------------------------------------------------------------------ run
def _series(rows: list[dict[str, Any]], keys: tuple[str, ...] | None = None
            ) -> dict[str, np.ndarray]:
    """Sample rows as arrays per key (all keys of the rows, or only ``keys``)."""
    if not rows:
        return {}
    return {k: np.array([r[k] for r in rows]) for k in (rows[0] if keys is None else keys)}


def run_builtin(
    scene: Scene,
    strain: float,
    average_strain: float,
    *,
    target_rel_err: float | None = None,
    max_strain: float | None = None,
    progress: bool = True,
    checkpoint: str | Path | None = None,
    checkpoint_every: float = 300.0,
    resume: bool = True,
    skin: float = DEFAULT_SKIN,
    sample_every: int | None = None,
    n_samples_target: int = 1000,
    acc_every: int = 4,
    transient: str = "fixed",
    _interrupt_at_strain: float | None = None,
) -> ShearResult:
    """Run ``scene`` with the built-in engine (see :func:`cohesive_rheology.dem.run`).

    Extra parameters
    ----------------
    skin : float
        Verlet-list skin in d (default :data:`DEFAULT_SKIN`).
    sample_every : int, optional
        Steps between samples (default: the run split into about ``n_samples_target`` samples,
        between 50 and 2000 steps each).
    acc_every : int
        Stresses of Eq. (5) are averaged over every ``acc_every``-th step of each sampling
        interval (default 4: the stress is correlated over a collision time, ~50 steps).
    transient : {"fixed", "auto"}
        Window rule (see :func:`cohesive_rheology.dem.run`): with ``"auto"`` the run goes on
        past ``strain``, up to ``max_strain``, until the window chosen by
        :func:`..stationarity.choose_window` is stationary (and ``target_rel_err`` is met).
    _interrupt_at_strain : float, optional
        Test hook: write a checkpoint and raise :class:`RunInterrupted` once this strain is passed.

    Examples
    --------
    >>> from cohesive_rheology.dem import Scene
    >>> from cohesive_rheology.dem.builtin import run_builtin
    >>> res = run_builtin(Scene(phi=0.55, gamma_hat=1e-2, n_particles=100, seed=1), strain=0.1,
    ...                   average_strain=0.05, progress=False, sample_every=25)
    >>> res.steps, res.n_samples, res.extra["sample_every"]
    (310, 7, 25)
    """
    t_wall0 = time.perf_counter()
    if not skin > 0:
        raise ValueError(f"skin must be > 0, got {skin}")
    if scene.box_length < 2.0 * (scene.r_cut + skin):
        raise ValueError(f"box {scene.box_length:.3f} d too small for interaction range plus skin "
                         f"{scene.r_cut + skin:.3f} d; use more particles or a smaller skin")
    if transient not in TRANSIENT_MODES:
        raise ValueError(f"transient must be one of {TRANSIENT_MODES}, got {transient!r}")
    open_ended = target_rel_err is not None or transient == "auto"
    limit = (max_strain if max_strain is not None else 4.0 * strain) if open_ended else strain
    t_min = strain - average_strain  # minimum transient
    dt = scene.dt
    steps_total = int(math.ceil(limit * scene.steps_per_strain))
    if sample_every is None:
        sample_every = int(min(2000, max(50, steps_total // n_samples_target)))
    if sample_every < 1:
        raise ValueError(f"sample_every must be >= 1, got {sample_every}")
    if acc_every < 1:
        raise ValueError(f"acc_every must be >= 1, got {acc_every}")
    acc_every = min(acc_every, sample_every)
    nbins = obs.n_profile_bins(scene.box_length)
    prm = kernel_params(scene)

    ckpt = Path(checkpoint) if checkpoint is not None else None
    state: DEMState | None = None
    rows: list[dict[str, Any]] = []
    prep_time = 0.0
    wall_before = 0.0
    settings = {"engine": "builtin", "strain": strain, "average_strain": average_strain,
                "target_rel_err": target_rel_err, "max_strain": max_strain,
                "transient": transient}
    max_delta = 0.0
    if ckpt is not None:
        check_writable(ckpt)
    if ckpt is not None and resume and ckpt.exists():
        state, rows, meta = load_checkpoint(ckpt, scene, settings)
        prep_time = float(meta.get("prep_time", 0.0))
        wall_before = float(meta.get("wall_time", 0.0))
        sample_every = int(meta.get("sample_every", sample_every))
        max_delta = float(meta.get("max_overlap", 0.0))
    if state is None:
        t0 = time.perf_counter()
        state = prepare(scene, skin=skin)
        prep_time = time.perf_counter() - t0

    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=round(limit, 6), unit="strain", desc=f"DEM phi={scene.phi:g} "
                   f"gamma_hat={scene.gamma_hat:.2g}", bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} "
                   "[{elapsed}<{remaining}{postfix}]")
        bar.update(min(round(state.strain, 6), bar.total))
    t_shear0 = time.perf_counter()
    steps_at_start = state.steps
    last_ckpt = time.perf_counter()
    acc = np.zeros(N_ACC)
    stop_reason = "strain"
    try:
        while state.strain < limit - 1e-12:
            remaining = int(math.ceil((limit - state.strain) * scene.steps_per_strain - 1e-9))
            nstep = max(1, min(sample_every, remaining))
            acc[:] = 0.0
            s_before = state.strain
            max_delta = max(max_delta, advance(state, prm, dt, nstep, acc, acc_every))
            if acc[ACC_COUNT] > 0:  # a short last chunk may hold no accumulated step
                rows.append(obs.sample(state, acc, nbins))
            if bar is not None:
                bar.update(max(0.0, min(state.strain - s_before, bar.total - bar.n)))
                if rows and len(rows) % 20 == 0:
                    st = rows[-1]["stress"]
                    p = np.trace(st) / 3.0
                    bar.set_postfix_str(f"p={p:.3g} eta={-st[0, 2] / p if p else float('nan'):.3f}")
            now = time.perf_counter()
            if ckpt is not None and now - last_ckpt >= checkpoint_every:
                save_checkpoint(ckpt, state, rows, _meta(prep_time, wall_before + now - t_wall0,
                                                          sample_every, settings, max_delta))
                last_ckpt = now
            if _interrupt_at_strain is not None and state.strain >= _interrupt_at_strain:
                if ckpt is None:
                    raise ValueError("_interrupt_at_strain needs a checkpoint path")
                save_checkpoint(ckpt, state, rows, _meta(prep_time, wall_before + now - t_wall0,
                                                          sample_every, settings, max_delta))
                raise RunInterrupted(f"interrupted at strain {state.strain:.4g}")
            if open_ended and rows and state.strain >= strain - 1e-12:
                # first at the sample that reaches `strain`, then on the shared schedule (both
                # functions of the rows alone: a resumed run stops where an uninterrupted one does)
                first = len(rows) < 2 or rows[-2]["strain"] < strain - 1e-12
                if first or check_due(len(rows)):  # schedule shared with the LAMMPS driver
                    ser = _series(rows, ("strain", "stress"))  # profiles are not needed here
                    stop, why, _ = stop_check(
                        ser["strain"], np.trace(ser["stress"], axis1=1, axis2=2) / 3.0,
                        -ser["stress"][:, 0, 2], transient_strain=t_min,
                        target_rel_err=target_rel_err, transient=transient)
                    if stop:
                        stop_reason = why
                        break
    finally:
        if bar is not None:
            bar.close()
    shear_wall = time.perf_counter() - t_shear0
    wall = wall_before + time.perf_counter() - t_wall0
    if ckpt is not None:
        save_checkpoint(ckpt, state, rows, _meta(prep_time, wall, sample_every, settings,
                                                 max_delta))
    if stop_reason == "strain" and open_ended and state.strain > strain + 1e-9:
        stop_reason = "max_strain"
    avg = state.strain - t_min
    extra = {
        "prep_time": prep_time,
        "rebuilds": state.rebuilds,
        "n_pairs": state.n_pairs,
        "skin": state.skin,
        "sample_every": sample_every,
        "acc_every": acc_every,
        "dt": dt,
        "max_overlap": max_delta,
        "stop_reason": stop_reason,
        "target_rel_err": target_rel_err,
        "shear_wall_time": shear_wall,
    }
    steps_this = state.steps - steps_at_start
    res = result_from_samples(
        scene, _series(rows), average_strain=avg, steps=state.steps, wall_time=wall,
        shear_wall_time=shear_wall if steps_this > 0 else None, engine="builtin", extra=extra,
        transient=transient,
    )
    if steps_this > 0:
        res.particle_steps_per_s = scene.n_particles * steps_this / shear_wall
    return res


def _meta(prep_time: float, wall: float, sample_every: int, settings: dict[str, Any],
          max_overlap: float) -> dict[str, Any]:
    return {"prep_time": prep_time, "wall_time": wall, "sample_every": sample_every,
            "settings": settings, "max_overlap": max_overlap}


def check_writable(path: Path) -> None:
    """Create the folder of the output file ``path`` and check that a file can be written
    there, before any work (a result that cannot be saved is found out at the start, not
    after the run).

    Raises
    ------
    OSError
        The folder cannot be created or written; the message names ``path``.
    """
    import tempfile

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{path.name}.", suffix=".probe"):
            pass
    except OSError as exc:
        raise OSError(f"cannot write the checkpoint {path}: {exc.strerror or exc}") from exc
