"""The built-in DEM engine: preparation, time loop, sampling, checkpoints, early stop.

The numba kernels (:mod:`cohesive_rheology.dem._kernels`) integrate many steps per call; this
module owns everything around them: the random packing compressed to the target volume
fraction, chunks of steps between samples, the tqdm progress bar, checkpoints (full state,
contact history and accumulated samples) and resume, blow-up detection with errors that say
what to change, and the stop on a target relative error.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _kernels as K
from . import observables as obs
from .result import (
    TRANSIENT_MODES,
    ShearResult,
    check_due,
    code_version,
    result_from_samples,
    stop_check,
)
from .scene import Scene

__all__ = [
    "DEMState",
    "DEMBlowUpError",
    "RunInterrupted",
    "prepare",
    "run_builtin",
    "advance",
    "make_state",
    "kernel_params",
    "DEFAULT_SKIN",
]

#: Verlet-list skin (units of d) added to the interaction range.
DEFAULT_SKIN = 0.08
#: Blow-up bound on the overlap (units of d).
OVERLAP_LIMIT = 0.25
#: Blow-up bound on a particle's peculiar speed (units of sqrt(k/rho_s d^2) ... i.e. d/t).
SPEED_LIMIT_MIN = 2.0
#: Largest volume fraction of the random sequential addition before compression.
PHI_RSA = 0.30
#: Checkpoint layout written.  Format 3: the pairs in two lists, near (``nl_start``,
#: ``nl_j``, ``hist``) and far (``fl_start``, ``fl_j``, ``far_capacity``; see
#: :func:`cohesive_rheology.dem._kernels.build_neighbor_list`).  Format 2: ``sf`` holds the 6
#: entries of :data:`cohesive_rheology.dem._kernels.N_SF`, one pair list.  Format 1 files were
#: written both with the 5-entry ``sf`` (before the step counter that phases the stress
#: sub-sampling was added) and with the 6-entry one.  Formats 1 and 2 are read: a 5-entry
#: ``sf`` gets its step counter (the number of shear steps done) appended; without vdW their
#: single pair list is the near list as it is (the far list is empty: such resumes stay
#: bit-identical), with vdW it is rebuilt into near and far lists at load (springs carried
#: over, as at any list build), so the resumed run continues with a list build at that point:
#: the same physics, a trajectory that differs from an uninterrupted one in round-off.
#: Every array of a checkpoint is checked against the scene before the kernels see it: a
#: mismatched array would be indexed out of bounds by the kernels, which are compiled without
#: bounds checks (heap corruption, ``double free``).
CHECKPOINT_FORMAT = 3
READABLE_CHECKPOINT_FORMATS = (1, 2, 3)


class DEMBlowUpError(RuntimeError):
    """The integration became unstable (overlap or speed beyond a sane bound)."""


class RunInterrupted(RuntimeError):
    """Raised by the test hook ``_interrupt_at_strain`` after writing a checkpoint."""


def kernel_params(scene: Scene, *, preparation: bool = False) -> np.ndarray:
    """Parameter vector of the kernels for ``scene`` (or for the frictionless, cohesionless,
    strongly damped Hookean preparation dynamics)."""
    inertia = scene.mass * scene.diameter**2 / 10.0  # solid sphere, 2/5 m R^2
    if preparation:
        prep = scene.replace(restitution=0.2)
        return K.make_params(
            scene.diameter, scene.k_n, scene.k_t, prep.gamma_n, scene.m_eff, 0.0, False,
            K.COH_NONE, 0.0, scene.s_min, scene.s_max, 0.0, scene.mass, inertia, drag=0.5,
        )
    coh = {"none": K.COH_NONE, "vdw": K.COH_VDW, "rognon": K.COH_ROGNON}[scene.cohesion]
    if scene.bond == 0.0:
        coh = K.COH_NONE
    return K.make_params(
        scene.diameter, scene.k_n, scene.k_t, scene.gamma_n, scene.m_eff, scene.mu,
        scene.contact == "hertz", coh, scene.hamaker, scene.s_min, scene.s_max, scene.n_a,
        scene.mass, inertia, drag=0.0,
    )


@dataclass
class DEMState:
    """Complete dynamical state of a run (arrays of shape (N, 3) unless noted).

    Attributes
    ----------
    scene : Scene
    pos, vel, omega, force, torque : ndarray
        Positions in [0, L)^3, peculiar velocities (lab velocity minus ``gdot (z - L/2) e_x``),
        angular velocities, forces and torques.
    disp : ndarray
        Non-affine displacement since the last neighbour-list build.
    nl_start : ndarray, shape (N + 1,)
        CSR row starts of the near half Verlet list (pairs closer than :attr:`r_near` at the
        last build).
    nl_j : ndarray, shape (capacity,)
        Partner indices.
    hist : ndarray, shape (capacity, 3)
        Tangential spring (contact history) of each near pair.
    fl_start : ndarray, shape (N + 1,)
        CSR row starts of the far list (pairs between :attr:`r_near` and ``r_list`` at the last
        build: they cannot touch before the next build and feel only the vdW force; empty
        without vdW).
    fl_j : ndarray, shape (far capacity,)
        Partner indices of the far pairs.
    sf : ndarray, shape (6,)
        ``[time, LE offset, time of last build, max speed, max displacement since build,
        step counter]`` (:data:`cohesive_rheology.dem._kernels.N_SF` entries).
    L, gdot, r_list, skin, ncell : float/int
        Box edge, shear rate, list range, skin, cells per edge.
    steps : int
        Shear steps done.
    rebuilds : int
        Neighbour-list builds during shear.
    """

    scene: Scene
    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    disp: np.ndarray
    nl_start: np.ndarray
    nl_j: np.ndarray
    hist: np.ndarray
    fl_start: np.ndarray
    fl_j: np.ndarray
    sf: np.ndarray
    L: float
    gdot: float
    r_list: float
    skin: float
    ncell: int
    steps: int = 0
    rebuilds: int = 0
    strain0: float = 0.0
    scratch: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def diam(self) -> float:
        return self.scene.diameter

    @property
    def volume(self) -> float:
        return self.L**3

    @property
    def n(self) -> int:
        return self.pos.shape[0]

    @property
    def strain(self) -> float:
        """Shear strain since the start of shear, ``gdot t``."""
        return self.gdot * self.sf[0]

    @property
    def n_near(self) -> int:
        """Pairs in the near list."""
        return int(self.nl_start[-1])

    @property
    def n_far(self) -> int:
        """Pairs in the far list."""
        return int(self.fl_start[-1])

    @property
    def n_pairs(self) -> int:
        """Listed pairs, near and far."""
        return self.n_near + self.n_far

    @property
    def r_near(self) -> float:
        """Range of the near list, ``min(d + skin, r_list)`` (:func:`._kernels.near_range`)."""
        return K.near_range(self.diam, self.skin, self.r_list)

    # --------------------------------------------------------------- list management
    def _ensure_scratch(self) -> None:
        cap = self.nl_j.shape[0]
        capf = self.fl_j.shape[0]
        s = self.scratch
        nc3 = self.ncell**3
        if (s.get("nb_j") is None or s["nb_j"].shape[0] != cap or s["nb_hist"].shape[0] != cap
                or s["nb_start"].shape[0] != self.n + 1):
            s["nb_start"] = np.zeros(self.n + 1, np.int64)
            s["nb_j"] = np.zeros(cap, np.int64)
            s["nb_hist"] = np.zeros((cap, 3))
        if (s.get("nbf_j") is None or s["nbf_j"].shape[0] != capf
                or s["nbf_start"].shape[0] != self.n + 1):
            s["nbf_start"] = np.zeros(self.n + 1, np.int64)
            s["nbf_j"] = np.zeros(capf, np.int64)
        if s.get("head") is None or s["head"].shape[0] != nc3:
            s["head"] = np.zeros(nc3, np.int64)
            s["stamp"] = np.zeros(nc3, np.int64)
        if s.get("nxt") is None or s["nxt"].shape[0] != self.n:
            s["nxt"] = np.zeros(self.n, np.int64)

    def grow(self, needed: int, far: bool = False) -> None:
        """Enlarge the near pair arrays (or with ``far`` the far ones) to hold at least
        ``needed`` pairs (pairs and history kept)."""
        if far:
            capf = max(int(needed * 1.3) + 64, self.fl_j.shape[0] * 2)
            mf = self.n_far
            fj = np.zeros(capf, np.int64)
            fj[:mf] = self.fl_j[:mf]
            self.fl_j = fj
            self._ensure_scratch()
            return
        cap = max(int(needed * 1.3) + 64, self.nl_j.shape[0] * 2)
        m = self.n_near
        nj = np.zeros(cap, np.int64)
        nh = np.zeros((cap, 3))
        nj[:m] = self.nl_j[:m]
        nh[:m] = self.hist[:m]
        self.nl_j, self.hist = nj, nh
        self._ensure_scratch()

    def rebuild(self) -> None:
        """Build the near and far Verlet lists now (history carried over)."""
        self._ensure_scratch()
        s = self.scratch
        while True:
            m, mf = K.build_neighbor_list(
                self.pos, self.L, self.sf[1], self.r_list, self.r_near, self.ncell, s["head"],
                s["nxt"], s["stamp"], self.nl_start, self.nl_j, self.hist, s["nb_start"],
                s["nb_j"], s["nb_hist"], s["nbf_start"], s["nbf_j"],
            )
            if m < 0:
                i = -1 - m
                raise DEMBlowUpError(
                    f"particle {i} is at {self.pos[i].tolist()}, not finite or outside the box "
                    f"[0, {self.L:.6g}]^3, at a neighbour-list build (time {self.sf[0]:.4g}): "
                    "the integration broke down; reduce dt_fraction or the shear rate"
                )
            if m > min(self.nl_j.shape[0], self.hist.shape[0]):
                self.grow(m)
            elif mf > self.fl_j.shape[0]:
                self.grow(mf, far=True)
            else:
                break
            s = self.scratch
        self.nl_start[:] = s["nb_start"]
        self.nl_j[:m] = s["nb_j"][:m]
        self.hist[:m] = s["nb_hist"][:m]
        self.fl_start[:] = s["nbf_start"]
        self.fl_j[:mf] = s["nbf_j"][:mf]
        self.disp[:] = 0.0
        self.sf[2] = self.sf[0]
        self.sf[4] = 0.0

    # --------------------------------------------------------------- checkpoint
    def arrays(self) -> dict[str, Any]:
        m = self.n_near
        mf = self.n_far
        return {
            "pos": self.pos, "vel": self.vel, "omega": self.omega, "force": self.force,
            "torque": self.torque, "disp": self.disp, "nl_start": self.nl_start,
            "nl_j": self.nl_j[:m], "hist": self.hist[:m], "fl_start": self.fl_start,
            "fl_j": self.fl_j[:mf], "sf": self.sf,
            "scalars": np.array([self.L, self.gdot, self.r_list, self.skin, self.ncell,
                                 self.steps, self.rebuilds, self.strain0], dtype=float),
            "capacity": np.array([self.nl_j.shape[0]]),
            "far_capacity": np.array([self.fl_j.shape[0]]),
        }

    @classmethod
    def from_arrays(cls, scene: Scene, a: Any, source: str = "checkpoint", *,
                    far_list_required: bool = False) -> "DEMState":
        """State from the arrays of :meth:`arrays` (a checkpoint), every one checked first.

        A 5-entry ``sf`` (format-1 checkpoints written before the stress sub-sampling step
        counter existed) gets the counter appended (set to the number of shear steps done).
        Without a far list (``fl_start``, ``fl_j``: checkpoints of formats 1 and 2, which held
        all pairs in one list) the lists are rebuilt from the positions (springs carried
        over, as at any list build) where the scene has far pairs (vdW); without vdW the one
        list is the near list as it is (resumes stay bit-identical).  With
        ``far_list_required`` (format 3) a missing far list is an error.

        Raises
        ------
        ValueError
            If an array is missing or has a shape, value or index range that does not fit
            ``scene`` (the kernels, compiled without bounds checks, would otherwise read or
            write out of bounds).  The message names the array and the fix.
        """
        n = scene.n_particles

        def bad(what: str) -> ValueError:
            return ValueError(f"{source}: {what}; it does not belong to this code version or "
                              "scene: delete it or pass resume=False")

        def arr(name: str, dtype: Any = float) -> np.ndarray:
            if name not in a:
                raise bad(f"array {name!r} is missing")
            return np.array(a[name], dtype=dtype)

        sc = arr("scalars")
        if sc.shape != (8,) or not np.all(np.isfinite(sc)):
            raise bad(f"'scalars' must hold 8 finite numbers, got shape {sc.shape}")
        L, gdot, r_list, skin, ncell = float(sc[0]), float(sc[1]), float(sc[2]), float(sc[3]), int(sc[4])
        if not (L > 0 and r_list > 0 and skin > 0) or not 1 <= ncell <= max(1, int(L / r_list)):
            raise bad(f"box L={L}, r_list={r_list}, skin={skin}, ncell={ncell} are inconsistent "
                      "(need ncell = int(L / r_list) or fewer, at least 1)")
        per_particle = {}
        for name in ("pos", "vel", "omega", "force", "torque", "disp"):
            x = np.ascontiguousarray(arr(name))
            if x.shape != (n, 3) or not np.all(np.isfinite(x)):
                raise bad(f"{name!r} must be a finite ({n}, 3) array, got shape {x.shape}")
            per_particle[name] = x
        pos = per_particle["pos"]
        if pos.min() < 0.0 or pos.max() > L:
            raise bad(f"positions lie outside the box [0, {L:.6g}]^3")
        nl_start = arr("nl_start", np.int64)
        nl_j_m = arr("nl_j", np.int64)
        hist_m = arr("hist")
        m = nl_j_m.shape[0]
        if nl_j_m.ndim != 1 or hist_m.shape != (m, 3):
            raise bad(f"'nl_j' ({nl_j_m.shape}) and 'hist' ({hist_m.shape}) must hold the same pairs")
        if (nl_start.shape != (n + 1,) or nl_start[0] != 0 or np.any(np.diff(nl_start) < 0)
                or nl_start[-1] != m):
            raise bad(f"'nl_start' must be {n + 1} non-decreasing row starts from 0 to len(nl_j) = {m}")
        if m and (nl_j_m.min() < 0 or nl_j_m.max() >= n):
            raise bad(f"pair partners 'nl_j' must lie in [0, {n})")
        cap = int(arr("capacity", np.int64).reshape(-1)[0])
        cap = max(cap, m)
        nl_j = np.zeros(cap, np.int64)
        hist = np.zeros((cap, 3))
        nl_j[:m] = nl_j_m
        hist[:m] = hist_m
        has_far = "fl_start" in a
        if has_far or far_list_required:
            fl_start = arr("fl_start", np.int64)
            fl_j_m = arr("fl_j", np.int64)
            mf = fl_j_m.shape[0]
            if fl_j_m.ndim != 1:
                raise bad(f"'fl_j' must be one-dimensional, got shape {fl_j_m.shape}")
            if (fl_start.shape != (n + 1,) or fl_start[0] != 0 or np.any(np.diff(fl_start) < 0)
                    or fl_start[-1] != mf):
                raise bad(f"'fl_start' must be {n + 1} non-decreasing row starts from 0 to "
                          f"len(fl_j) = {mf}")
            if mf and (fl_j_m.min() < 0 or fl_j_m.max() >= n):
                raise bad(f"far pair partners 'fl_j' must lie in [0, {n})")
            capf = max(int(arr("far_capacity", np.int64).reshape(-1)[0]), mf, 1)
        else:  # formats 1 and 2: one list, rebuilt below
            fl_start = np.zeros(n + 1, np.int64)
            fl_j_m = np.zeros(0, np.int64)
            mf = 0
            capf = _far_capacity(n, L, K.near_range(scene.diameter, skin, r_list), r_list)
        fl_j = np.zeros(capf, np.int64)
        fl_j[:mf] = fl_j_m
        sf = arr("sf").reshape(-1)
        steps = int(sc[5])
        if sf.shape[0] == K.N_SF - 1:  # format-1 layout before the step counter
            sf = np.append(sf, float(steps))
        if sf.shape != (K.N_SF,) or not np.all(np.isfinite(sf)):
            raise bad(f"'sf' must hold {K.N_SF} finite numbers, got shape {sf.shape}")
        st = cls(
            scene=scene, nl_start=nl_start, nl_j=nl_j, hist=hist, fl_start=fl_start, fl_j=fl_j,
            sf=sf, L=L, gdot=gdot, r_list=r_list, skin=skin, ncell=ncell, steps=steps,
            rebuilds=int(sc[6]), strain0=float(sc[7]), **per_particle,
        )
        if not has_far and st.r_near < st.r_list:
            # the single list of formats 1-2 split into near and far pairs (without vdW,
            # r_near = r_list: that list is the near list as it is, the far list is empty)
            st.rebuild()
        return st


def _pairs_within(n: int, L: float, r: float) -> float:
    """Capacity estimate: pairs per particle within ``r`` (half list) at the density of a
    dense packing (at least phi = 0.66), with 30 % margin."""
    dens = max(n / L**3, 0.66 / (math.pi / 6.0))
    return 1.3 * 0.5 * dens * 4.0 / 3.0 * math.pi * r**3


def _far_capacity(n: int, L: float, r_near: float, r_list: float) -> int:
    """Initial capacity of the far list (pairs between ``r_near`` and ``r_list``)."""
    if r_near >= r_list:
        return 64
    return int(n * (_pairs_within(n, L, r_list) - _pairs_within(n, L, r_near) + 4)) + 64


def _new_state(scene: Scene, pos: np.ndarray, L: float, gdot: float, skin: float,
               r_cut: float) -> DEMState:
    n = pos.shape[0]
    r_list = r_cut + skin
    r_near = K.near_range(scene.diameter, skin, r_list)
    ncell = max(1, int(L / r_list))
    cap = int(n * (_pairs_within(n, L, r_near) + 4)) + 64
    capf = _far_capacity(n, L, r_near, r_list)
    st = DEMState(
        scene=scene, pos=pos, vel=np.zeros((n, 3)), omega=np.zeros((n, 3)),
        force=np.zeros((n, 3)), torque=np.zeros((n, 3)), disp=np.zeros((n, 3)),
        nl_start=np.zeros(n + 1, np.int64), nl_j=np.zeros(cap, np.int64),
        hist=np.zeros((cap, 3)), fl_start=np.zeros(n + 1, np.int64),
        fl_j=np.zeros(capf, np.int64), sf=np.zeros(6), L=L, gdot=gdot, r_list=r_list,
        skin=skin, ncell=ncell,
    )
    st.rebuild()
    return st


def make_state(
    scene: Scene,
    pos: np.ndarray,
    vel: np.ndarray | None = None,
    omega: np.ndarray | None = None,
    *,
    box_length: float | None = None,
    gdot: float | None = None,
    skin: float = DEFAULT_SKIN,
) -> DEMState:
    """A state from given positions and peculiar velocities (for tests and custom set-ups).

    Forces are computed once (without advancing the contact history).  ``box_length`` and
    ``gdot`` default to the scene's; any number of particles is accepted here.
    """
    L = scene.box_length if box_length is None else float(box_length)
    g = scene.shear_rate if gdot is None else float(gdot)
    pos = np.array(pos, dtype=float, order="C")
    K.wrap_positions(pos, L, 0.0)
    st = _new_state(scene, pos, L, g, skin, scene.r_cut)
    if vel is not None:
        st.vel[:] = vel
    if omega is not None:
        st.omega[:] = omega
    acc = np.zeros(K.N_ACC)
    K.compute_forces(st.pos, st.vel, st.omega, st.nl_start, st.nl_j, st.hist, st.fl_start,
                     st.fl_j, st.L, st.sf[1], st.gdot, kernel_params(scene), scene.dt, False,
                     st.force, st.torque, acc, False)
    return st


def advance(state: DEMState, prm: np.ndarray, dt: float, n_steps: int, acc: np.ndarray,
            acc_every: int = 1) -> float:
    """Integrate ``n_steps`` steps, growing the pair arrays when needed; returns the largest
    overlap seen.  Stresses are accumulated into ``acc`` every ``acc_every``-th step.
    Raises :class:`DEMBlowUpError` on instability."""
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
        if status == K.OK:
            break
        if status == K.NEED_CAPACITY or status == K.NEED_FAR_CAPACITY:
            state.grow(needed, far=status == K.NEED_FAR_CAPACITY)
            s = state.scratch
            continue
        sc = state.scene
        where = f"at strain {state.strain:.4g} (time {state.sf[0]:.4g}, step {state.steps + done})"
        if status == K.BAD_POSITION:
            raise DEMBlowUpError(
                f"particle {needed} is at {state.pos[needed].tolist()}, not finite or outside the "
                f"box [0, {state.L:.6g}]^3, {where}: the integration broke down. Reduce dt_fraction "
                f"(now {sc.dt_fraction:.3g}) or the shear rate"
            )
        if status == K.OVERLAP_BLOWUP:
            raise DEMBlowUpError(
                f"overlap {md:.3g} d exceeded the bound {OVERLAP_LIMIT} d {where}: the contacts are "
                f"too soft or the time step too large for this state point (dt_fraction="
                f"{sc.dt_fraction:.3g} of t_c, gamma_hat={sc.gamma_hat:.3g}, phi={sc.phi}). Reduce "
                "dt_fraction, the shear rate or the Bond number"
                + (", or lower hertz_overlap_ref (stiffer Hertz time step)" if sc.contact == "hertz" else "")
            )
        what = (f"a particle speed exceeded {vel_limit:.3g} (d per unit time)" if math.isfinite(state.sf[3])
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
    z, y, x; stable within a cell), for memory locality of the pair loop."""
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
    st = _new_state(scene, pos, L0, 0.0, skin, scene.diameter)
    acc = np.zeros(K.N_ACC)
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
    st.fl_j = np.zeros(_far_capacity(st.n, st.L, st.r_near, st.r_list), np.int64)
    st.rebuild()
    prm_run = kernel_params(scene)
    K.compute_forces(st.pos, st.vel, st.omega, st.nl_start, st.nl_j, st.hist, st.fl_start,
                     st.fl_j, st.L, st.sf[1], st.gdot, prm_run, scene.dt, False, st.force,
                     st.torque, acc, False)
    return st


# ------------------------------------------------------------------------------ checkpoints
def _save_checkpoint(path: Path, state: DEMState, rows: list[dict[str, Any]], meta: dict[str, Any]) -> None:
    arrays = state.arrays()
    ser: dict[str, Any] = {}
    if rows:
        for key in rows[0]:
            ser["sample_" + key] = np.array([r[key] for r in rows])
    meta = dict(meta)
    meta["scene"] = state.scene.to_dict()
    meta["format"] = CHECKPOINT_FORMAT
    meta["code_version"] = code_version()
    meta["rng"] = "no random numbers are drawn after the seeded preparation (seed in scene)"
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays, **ser)
    os.replace(tmp, path)


def _load_checkpoint(path: Path, scene: Scene) -> tuple[DEMState, list[dict[str, Any]], dict[str, Any]] | None:
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        if meta.get("format") not in READABLE_CHECKPOINT_FORMATS:
            raise ValueError(f"checkpoint {path} has format {meta.get('format')}, expected one of "
                             f"{READABLE_CHECKPOINT_FORMATS}; delete it or pass resume=False")
        if Scene.from_dict(meta["scene"]) != scene:
            raise ValueError(
                f"checkpoint {path} belongs to another scene ({meta['scene']}); delete it or pass resume=False"
            )
        state = DEMState.from_arrays(scene, z, source=f"checkpoint {path}",
                                     far_list_required=meta["format"] >= 3)
        keys = [k for k in z.files if k.startswith("sample_")]
        rows: list[dict[str, Any]] = []
        if keys:
            nrow = z[keys[0]].shape[0]
            data = {k[7:]: z[k] for k in keys}
            rows = [{k: (v[i] if v.ndim > 1 else float(v[i])) for k, v in data.items()} for i in range(nrow)]
    return state, rows, meta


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
        :func:`.result.choose_window` is stationary (and ``target_rel_err`` is met).
    _interrupt_at_strain : float, optional
        Test hook: write a checkpoint and raise :class:`RunInterrupted` once this strain is passed.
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
    if ckpt is not None and resume and ckpt.exists():
        loaded = _load_checkpoint(ckpt, scene)
        if loaded is not None:
            state, rows, meta = loaded
            prep_time = float(meta.get("prep_time", 0.0))
            wall_before = float(meta.get("wall_time", 0.0))
            sample_every = int(meta.get("sample_every", sample_every))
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
    acc = np.zeros(K.N_ACC)
    max_delta = 0.0
    stop_reason = "strain"
    try:
        while state.strain < limit - 1e-12:
            remaining = int(math.ceil((limit - state.strain) * scene.steps_per_strain - 1e-9))
            nstep = max(1, min(sample_every, remaining))
            acc[:] = 0.0
            s_before = state.strain
            max_delta = max(max_delta, advance(state, prm, dt, nstep, acc, acc_every))
            if acc[18] > 0:  # a short last chunk may hold no accumulated step
                rows.append(obs.sample(state, acc, nbins))
            if bar is not None:
                bar.update(max(0.0, min(state.strain - s_before, bar.total - bar.n)))
                if rows and len(rows) % 20 == 0:
                    st = rows[-1]["stress"]
                    p = np.trace(st) / 3.0
                    bar.set_postfix_str(f"p={p:.3g} eta={-st[0, 2] / p if p else float('nan'):.3f}")
            now = time.perf_counter()
            if ckpt is not None and now - last_ckpt >= checkpoint_every:
                _save_checkpoint(ckpt, state, rows, _meta(prep_time, wall_before + now - t_wall0,
                                                          sample_every))
                last_ckpt = now
            if _interrupt_at_strain is not None and state.strain >= _interrupt_at_strain:
                if ckpt is None:
                    raise ValueError("_interrupt_at_strain needs a checkpoint path")
                _save_checkpoint(ckpt, state, rows, _meta(prep_time, wall_before + now - t_wall0,
                                                          sample_every))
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
        _save_checkpoint(ckpt, state, rows, _meta(prep_time, wall, sample_every))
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


def _meta(prep_time: float, wall: float, sample_every: int) -> dict[str, Any]:
    return {"prep_time": prep_time, "wall_time": wall, "sample_every": sample_every}
