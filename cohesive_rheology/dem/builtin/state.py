"""State of the built-in engine: the arrays the kernels advance, their pair lists, and the
parameter vector of a scene.

:class:`DEMState` holds positions, velocities, forces, the near and far Verlet lists with the
contact history, and the float state ``sf`` (layout :mod:`.layout`); it grows its pair arrays,
rebuilds the lists and converts itself to and from the arrays of a checkpoint
(:meth:`DEMState.arrays`, :meth:`DEMState.from_arrays`; file I/O in :mod:`.checkpoint`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..scene import Scene
from . import kernels as K
from .layout import (COH_NONE, COH_ROGNON, COH_VDW, N_ACC, N_SF, SF_LAST_BUILD, SF_MAX_DISP,
                     SF_OFFSET, SF_STEP, SF_TIME, make_params)

__all__ = [
    "DEFAULT_SKIN",
    "SCALARS",
    "DEMBlowUpError",
    "DEMState",
    "kernel_params",
    "make_state",
]

#: Verlet-list skin (units of d) added to the interaction range.
DEFAULT_SKIN = 0.08
#: Layout of the ``scalars`` array of :meth:`DEMState.arrays` (a checkpoint): the attributes
#: of :class:`DEMState` in this order, as floats.
SCALARS = ("L", "gdot", "r_list", "skin", "ncell", "steps", "rebuilds", "strain0")


class DEMBlowUpError(RuntimeError):
    """The integration became unstable (overlap or speed beyond a sane bound)."""


def kernel_params(scene: Scene, *, preparation: bool = False) -> np.ndarray:
    """Parameter vector of the kernels for ``scene`` (or for the frictionless, cohesionless,
    strongly damped Hookean preparation dynamics).

    Examples
    --------
    >>> from cohesive_rheology.dem import Scene
    >>> from cohesive_rheology.dem.builtin import kernel_params
    >>> from cohesive_rheology.dem.builtin.layout import COH_VDW, P_COH, P_MU
    >>> prm = kernel_params(Scene(phi=0.6, gamma_hat=1e-3, mu=0.3, cohesion="vdw", bond=1e-3))
    >>> float(prm[P_MU]), int(prm[P_COH]) == COH_VDW
    (0.3, True)
    """
    inertia = scene.mass * scene.diameter**2 / 10.0  # solid sphere, 2/5 m R^2
    if preparation:
        prep = scene.replace(restitution=0.2)
        return make_params(
            scene.diameter, scene.k_n, scene.k_t, prep.gamma_n, scene.m_eff, 0.0, False,
            COH_NONE, 0.0, scene.s_min, scene.s_max, 0.0, scene.mass, inertia, drag=0.5,
        )
    coh = {"none": COH_NONE, "vdw": COH_VDW, "rognon": COH_ROGNON}[scene.cohesion]
    if scene.bond == 0.0:
        coh = COH_NONE
    return make_params(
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
        step counter]`` (:data:`.layout.N_SF` entries, named in :mod:`.layout`).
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
        return self.gdot * self.sf[SF_TIME]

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
        """Range of the near list, ``min(d + skin, r_list)`` (:func:`.kernels.near_range`)."""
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
                self.pos, self.L, self.sf[SF_OFFSET], self.r_list, self.r_near, self.ncell,
                s["head"],
                s["nxt"], s["stamp"], self.nl_start, self.nl_j, self.hist, s["nb_start"],
                s["nb_j"], s["nb_hist"], s["nbf_start"], s["nbf_j"],
            )
            if m < 0:
                i = -1 - m
                raise DEMBlowUpError(
                    f"particle {i} is at {self.pos[i].tolist()}, not finite or outside the box "
                    f"[0, {self.L:.6g}]^3, at a neighbour-list build "
                    f"(time {self.sf[SF_TIME]:.4g}): "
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
        self.sf[SF_LAST_BUILD] = self.sf[SF_TIME]
        self.sf[SF_MAX_DISP] = 0.0

    # --------------------------------------------------------------- checkpoint
    def arrays(self) -> dict[str, Any]:
        """The arrays of a checkpoint: the per-particle arrays, the used part of the pair
        lists, ``sf``, the scalars (layout :data:`SCALARS`) and the pair capacities."""
        m = self.n_near
        mf = self.n_far
        return {
            "pos": self.pos, "vel": self.vel, "omega": self.omega, "force": self.force,
            "torque": self.torque, "disp": self.disp, "nl_start": self.nl_start,
            "nl_j": self.nl_j[:m], "hist": self.hist[:m], "fl_start": self.fl_start,
            "fl_j": self.fl_j[:mf], "sf": self.sf,
            "scalars": np.array([getattr(self, k) for k in SCALARS], dtype=float),
            "capacity": np.array([self.nl_j.shape[0]]),
            "far_capacity": np.array([self.fl_j.shape[0]]),
        }

    @classmethod
    def from_arrays(cls, scene: Scene, a: Any, source: str = "checkpoint", *,
                    far_list_required: bool = False) -> "DEMState":
        """State from the arrays of :meth:`arrays` (a checkpoint), every one checked first.

        A 5-entry ``sf`` (format-1 checkpoints without the stress sub-sampling step counter
        ``SF_STEP``) gets the counter appended (set to the number of shear steps done).
        Without a far list (``fl_start``, ``fl_j``: checkpoints of formats 1 and 2, which hold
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
        if sc.shape != (len(SCALARS),) or not np.all(np.isfinite(sc)):
            raise bad(f"'scalars' must hold {len(SCALARS)} finite numbers {SCALARS}, got shape "
                      f"{sc.shape}")
        scal = dict(zip(SCALARS, sc.tolist()))
        L, gdot, r_list, skin = scal["L"], scal["gdot"], scal["r_list"], scal["skin"]
        ncell = int(scal["ncell"])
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
            capf = far_capacity(n, L, K.near_range(scene.diameter, skin, r_list), r_list)
        fl_j = np.zeros(capf, np.int64)
        fl_j[:mf] = fl_j_m
        sf = arr("sf").reshape(-1)
        steps = int(scal["steps"])
        if sf.shape[0] == N_SF - 1:  # format-1 layout before the step counter
            sf = np.append(sf, float(steps))
        if sf.shape != (N_SF,) or not np.all(np.isfinite(sf)):
            raise bad(f"'sf' must hold {N_SF} finite numbers, got shape {sf.shape}")
        st = cls(
            scene=scene, nl_start=nl_start, nl_j=nl_j, hist=hist, fl_start=fl_start, fl_j=fl_j,
            sf=sf, L=L, gdot=gdot, r_list=r_list, skin=skin, ncell=ncell, steps=steps,
            rebuilds=int(scal["rebuilds"]), strain0=scal["strain0"], **per_particle,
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


def far_capacity(n: int, L: float, r_near: float, r_list: float) -> int:
    """Initial capacity of the far list (pairs between ``r_near`` and ``r_list``)."""
    if r_near >= r_list:
        return 64
    return int(n * (_pairs_within(n, L, r_list) - _pairs_within(n, L, r_near) + 4)) + 64


def new_state(scene: Scene, pos: np.ndarray, L: float, gdot: float, skin: float,
               r_cut: float) -> DEMState:
    n = pos.shape[0]
    r_list = r_cut + skin
    r_near = K.near_range(scene.diameter, skin, r_list)
    ncell = max(1, int(L / r_list))
    cap = int(n * (_pairs_within(n, L, r_near) + 4)) + 64
    capf = far_capacity(n, L, r_near, r_list)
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

    Examples
    --------
    Two touching spheres, approaching each other:

    >>> from cohesive_rheology.dem import Scene
    >>> from cohesive_rheology.dem.builtin import make_state
    >>> sc = Scene(phi=0.3, gamma_hat=1e-3, n_particles=100)
    >>> st = make_state(sc, [[2.0, 2.0, 2.0], [2.99, 2.0, 2.0]], [[0.01, 0, 0], [-0.01, 0, 0]],
    ...                 gdot=0.0)
    >>> st.n, st.n_near, bool(st.force[0, 0] < 0)      # repelled along -x
    (2, 1, True)
    """
    L = scene.box_length if box_length is None else float(box_length)
    g = scene.shear_rate if gdot is None else float(gdot)
    pos = np.array(pos, dtype=float, order="C")
    K.wrap_positions(pos, L, 0.0)
    st = new_state(scene, pos, L, g, skin, scene.r_cut)
    if vel is not None:
        st.vel[:] = vel
    if omega is not None:
        st.omega[:] = omega
    acc = np.zeros(N_ACC)
    K.compute_forces(st.pos, st.vel, st.omega, st.nl_start, st.nl_j, st.hist, st.fl_start,
                     st.fl_j, st.L, st.sf[SF_OFFSET], st.gdot, kernel_params(scene), scene.dt,
                     False, st.force, st.torque, acc, False)
    return st

