"""Results of a shear run: :class:`ShearResult`, the Appendix A homogeneity verdict and the
assembly of both from sampled time series (:func:`result_from_samples`), which the built-in
engine and the LAMMPS backend both call, so the two report identical statistics.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..provenance import code_version
from .scene import Scene
from .stationarity import TRANSIENT_MODES, choose_window
from .statistics import BlockAverage, block_average, ratio_average

__all__ = [
    "HOMOGENEITY_PHI_TOL",
    "HOMOGENEITY_VELOCITY_TOL",
    "SAMPLE_KEYS",
    "ShearResult",
    "homogeneity",
    "result_from_samples",
]

#: of the binned mean streaming velocity from the imposed linear profile exceeds this fraction of
#: ``gdot L_z`` (a fully localised band gives about 0.29).
HOMOGENEITY_VELOCITY_TOL = 0.08
#: ... or when the rms deviation of the binned volume fraction from its mean exceeds this
#: fraction of phi (agglomerates, density bands).
HOMOGENEITY_PHI_TOL = 0.08

#: Keys of the sample dict accepted by :func:`result_from_samples` (all arrays over samples).
SAMPLE_KEYS = (
    "strain",  # (n,) accumulated shear strain gdot t at each sample
    "stress",  # (n, 3, 3) stress (pressure) tensor of Eq. (5), compression positive, scaled units
    "coordination",  # (n,) Z = 2 * contacts / N (contacts with overlap)
    "z2",  # (n,) Z_2: mean coordination of particles with >= 2 contacts
    "z_ext",  # (n,) contacts in the extension quadrants (n_x n_z > 0), per particle, x2
    "z_com",  # (n,) contacts in the compression quadrants (n_x n_z < 0), per particle, x2
    "overlap",  # (n,) mean overlap delta/d over contacts
    "temperature",  # (n,) granular temperature <|v'|^2>/3 (scaled)
    "velocity_profile",  # (n, nbins) mean x-velocity minus the linear profile / (gdot L_z)
    "phi_profile",  # (n, nbins) volume fraction in z bins
)


# ---------------------------------------------------------------------------- homogeneity
def homogeneity(
    velocity_profile: np.ndarray,
    phi_profile: np.ndarray,
    phi: float,
    n_windows: int = 4,
) -> tuple[bool, float, float]:
    """Appendix A verdict: linear mean velocity and uniform volume fraction across z.

    The averaging part of the run is cut into ``n_windows`` windows (a band that wanders is
    still seen), the profiles are time-averaged in each window, and the largest rms
    deviations are compared with :data:`HOMOGENEITY_VELOCITY_TOL` and
    :data:`HOMOGENEITY_PHI_TOL`.

    Parameters
    ----------
    velocity_profile : ndarray, shape (n, nbins)
        Binned mean x-velocity minus the imposed linear profile, in units of ``gdot L_z``.
    phi_profile : ndarray, shape (n, nbins)
        Binned volume fraction.
    phi : float
        Mean volume fraction of the box.
    n_windows : int
        Number of time windows.

    Returns
    -------
    homogeneous : bool
    velocity_measure : float
        Largest windowed rms deviation of the velocity profile (units of ``gdot L_z``).
    phi_measure : float
        Largest windowed rms relative deviation of the volume-fraction profile.

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.dem.result import homogeneity
    >>> phi = np.full((8, 5), 0.6)
    >>> homogeneity(np.zeros((8, 5)), phi, 0.6)
    (True, 0.0, 0.0)
    >>> band = np.tile([-0.2, -0.1, 0.0, 0.1, 0.2], (8, 1))   # steeper than the linear profile
    >>> ok, v, _ = homogeneity(band, phi, 0.6)
    >>> ok, round(v, 3)
    (False, 0.141)
    """
    vp = np.asarray(velocity_profile, dtype=float)
    pp = np.asarray(phi_profile, dtype=float)
    n = vp.shape[0]
    n_windows = max(1, min(n_windows, n))
    vmax = 0.0
    pmax = 0.0
    for w in np.array_split(np.arange(n), n_windows):
        if w.size == 0:
            continue
        v = vp[w].mean(axis=0)
        v = v - v.mean()  # a uniform drift of the whole box is not a band
        vmax = max(vmax, float(np.sqrt(np.mean(v**2))))
        p = pp[w].mean(axis=0)
        pmax = max(pmax, float(np.sqrt(np.mean((p - p.mean()) ** 2)) / phi))
    ok = vmax <= HOMOGENEITY_VELOCITY_TOL and pmax <= HOMOGENEITY_PHI_TOL
    return bool(ok), vmax, pmax


# ---------------------------------------------------------------------------- result
@dataclass
class ShearResult:
    """Averages of one homogeneous-shear run (scaled units: stress in k/d Hookean, k Hertz).

    Attributes
    ----------
    scene : Scene
        The inputs.
    pressure, pressure_err : float
        p = tr(sigma)/3 of Eq. (5) and its standard error (blocking).
    shear_stress, shear_stress_err : float
        tau and its standard error.  The tensor is kept compression-positive (the pressure
        tensor, as LAMMPS's ``compute pressure``), so for shear ``u_x = gdot z``
        ``tau = -stress[0, 2] > 0``: the paper's tau = sigma_xz with tension-positive sign.
    stress_ratio, stress_ratio_err : float
        eta = tau / p (ratio of means) and its standard error.
    stress, stress_err : ndarray, shape (3, 3)
        Full mean stress tensor of Eq. (5), compression positive (x flow, y vorticity,
        z gradient), and its errors; ``pressure = trace / 3``.
    coordination, coordination_err : float
        Z, contacts with overlap per particle.
    z2, z_ext, z_com : float
        Z_2 (particles with 0 or 1 contact excluded); Z split by extension (n_x n_z > 0) and
        compression (n_x n_z < 0) quadrants, ``z_ext + z_com = Z`` (Fig. 5).
    mean_overlap : float
        Mean overlap delta/d over contacts.
    granular_temperature : float
        ``<|v'|^2>/3`` with the streaming profile removed.
    inertial_number : float
        ``gamma_hat / sqrt(p)`` (scaled), I = gdot d / sqrt(p / rho_s).
    homogeneous : bool or None
        Appendix A verdict (None when the engine gave no profiles).
    homogeneity_velocity, homogeneity_phi : float
        The measures behind the verdict (see :func:`homogeneity`).
    profiles : dict
        ``z`` (bin centres / L_z), ``velocity`` (mean x-velocity / (gdot L_z), linear part
        included), ``phi`` (volume fraction), time-averaged over the averaging window.
    steps : int
        Time steps integrated (shear part, preparation excluded).
    strain : float
        Total shear strain run.
    average_strain : float
        Strain over which the averages were taken (the end of the run).
    n_samples : int
        Samples in the averages.
    wall_time : float
        Wall-clock seconds of the whole run (preparation included).
    particle_steps_per_s : float
        ``n_particles * steps / shear_wall_time``.
    engine : str
        "builtin" or "lammps".
    code_version : str
        Package version and git describe.
    converged : bool
        Whether the error of p is model-free (blocking plateau, series > 50 integrated
        times).  False: it comes from the correlation model fitted to the blocking curve --
        right on average (``validation/studies/dem_error_bars.py``) but itself uncertain by about
        ``1/sqrt(n_eff)``; z-scores of such runs have heavier tails than a Gaussian.
    stationary : bool or None
        Whether the averaging window passed the stationarity test (:func:`drift_test`,
        Geweke's first-10 % against last-50 % comparison at the 3-sigma level) for both
        p and tau; None when the window could not be tested (too short, or not finite).
        False means the averages still drift: a longer transient (``transient="auto"``) or a
        longer run is needed.
    drift_pressure, drift_pressure_z : float
        Relative change of p from the first 10 % to the last 50 % of the window,
        ``(p_last - p_first) / p``, and its z-score in units of its standard error.
    drift_shear_stress, drift_shear_stress_z : float
        The same for tau.
    transient : str
        Window rule of the run: ``"fixed"`` (the last ``average_strain``, or with
        ``target_rel_err`` all after ``strain - average_strain``) or ``"auto"`` (the start
        moved by the MSER rule when the window drifts; see :func:`choose_window`).
    transient_strain : float
        Strain discarded before the averaging window.
    extra : dict
        Engine-specific details (rebuild counts, preparation time, LAMMPS version, ...).
    """

    scene: Scene
    pressure: float
    pressure_err: float
    shear_stress: float
    shear_stress_err: float
    stress_ratio: float
    stress_ratio_err: float
    stress: np.ndarray
    stress_err: np.ndarray
    coordination: float
    coordination_err: float
    z2: float
    z_ext: float
    z_com: float
    mean_overlap: float
    granular_temperature: float
    inertial_number: float
    homogeneous: bool | None
    homogeneity_velocity: float
    homogeneity_phi: float
    profiles: dict[str, np.ndarray]
    steps: int
    strain: float
    average_strain: float
    n_samples: int
    wall_time: float
    particle_steps_per_s: float
    engine: str
    code_version: str
    converged: bool = True
    stationary: bool | None = None
    drift_pressure: float = math.nan
    drift_pressure_z: float = math.nan
    drift_shear_stress: float = math.nan
    drift_shear_stress_z: float = math.nan
    transient: str = "fixed"
    transient_strain: float = math.nan
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def eta(self) -> float:
        """Alias of :attr:`stress_ratio` (tau / p)."""
        return self.stress_ratio

    @property
    def rel_err(self) -> float:
        """Larger of the relative errors of p and tau."""
        return max(abs(self.pressure_err / self.pressure) if self.pressure else math.inf,
                   abs(self.shear_stress_err / self.shear_stress) if self.shear_stress else math.inf)

    def to_dict(self) -> dict[str, Any]:
        """All fields as plain Python types (arrays to lists, scene to a dict)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "scene":
                v = v.to_dict()
            elif isinstance(v, np.ndarray):
                v = v.tolist()
            elif f.name == "profiles":
                v = {k: np.asarray(a).tolist() for k, a in v.items()}
            elif isinstance(v, np.generic):
                v = v.item()
            out[f.name] = v
        return out

    def to_row(self) -> dict[str, Any]:
        """One flat row of scalars (scene inputs first) for ``pandas.DataFrame([...])``."""
        row: dict[str, Any] = dict(self.scene.to_dict())
        for f in dataclasses.fields(self):
            if f.name in ("scene", "profiles", "extra", "stress", "stress_err"):
                continue
            v = getattr(self, f.name)
            row[f.name] = v.item() if isinstance(v, np.generic) else v
        for a, i in (("x", 0), ("y", 1), ("z", 2)):
            for b, j in (("x", 0), ("y", 1), ("z", 2)):
                if j < i:
                    continue
                row[f"sigma_{a}{b}"] = float(self.stress[i, j])
                row[f"sigma_{a}{b}_err"] = float(self.stress_err[i, j])
        for k, v in self.extra.items():
            if isinstance(v, (int, float, str, bool)) or v is None:
                row[f"extra_{k}"] = v
        return row

    def summary(self) -> str:
        """A one-line human summary."""
        s = self.scene
        return (
            f"phi={s.phi:.3f} gamma_hat={s.gamma_hat:.3g} Bo*={s.bond:.3g} mu={s.mu:g} "
            f"{s.contact}/{s.cohesion}: p={self.pressure:.4g}±{self.pressure_err:.2g} "
            f"tau={self.shear_stress:.4g}±{self.shear_stress_err:.2g} "
            f"eta={self.stress_ratio:.3f}±{self.stress_ratio_err:.3f} Z={self.coordination:.2f} "
            f"homogeneous={self.homogeneous} stationary={self.stationary} [{self.engine}, {self.steps} steps, "
            f"{self.wall_time:.1f} s, {self.particle_steps_per_s:.3g} particle-steps/s]"
        )


def _avg(samples: Mapping[str, np.ndarray], key: str, sel: np.ndarray) -> BlockAverage:
    if key not in samples or samples[key] is None:
        return BlockAverage(math.nan, math.nan, 0, 0, 0.0, False, "naive")
    return block_average(np.asarray(samples[key], dtype=float)[sel])


def _mean(samples: Mapping[str, np.ndarray], key: str, sel: np.ndarray) -> float:
    """Mean of a sampled series after the transient (nan if missing or empty): the value of
    ``_avg(...).mean`` without the error analysis, for quantities reported without an error."""
    if key not in samples or samples[key] is None:
        return math.nan
    x = np.asarray(samples[key], dtype=float)[sel].ravel()
    return float(x.mean()) if x.size else math.nan


def result_from_samples(
    scene: Scene,
    samples: Mapping[str, np.ndarray],
    *,
    average_strain: float,
    steps: int,
    wall_time: float,
    shear_wall_time: float | None = None,
    engine: str = "builtin",
    extra: dict[str, Any] | None = None,
    transient: str = "fixed",
) -> ShearResult:
    """Build a :class:`ShearResult` from sampled time series (shared by both engines).

    Parameters
    ----------
    scene : Scene
        The inputs.
    samples : mapping
        Arrays over equally spaced samples, keys from :data:`SAMPLE_KEYS`.  ``strain`` and
        ``stress`` (shape (n, 3, 3), or (n, 6) as xx, yy, zz, xy, xz, yz; compression positive,
        i.e. the pressure tensor ``(sum m v'v' + sum r_ij F_ij) / V`` that LAMMPS's
        ``compute pressure`` returns, so ``tau = -stress_xz``) are required; the
        others may be missing (reported as nan; ``homogeneous`` None without profiles).
    average_strain : float
        Averages use the samples with ``strain >= strain[-1] - average_strain`` (with
        ``transient="auto"`` possibly fewer: see :func:`choose_window`).
    steps : int
        Time steps of the shear part.
    wall_time : float
        Wall-clock seconds of the whole run.
    shear_wall_time : float, optional
        Seconds of the shear part alone, for ``particle_steps_per_s`` (default ``wall_time``).
    engine : str
        Engine name.
    extra : dict, optional
        Engine details carried into :attr:`ShearResult.extra`.
    transient : {"fixed", "auto"}
        Window rule (:func:`choose_window`); the window is tested for stationarity in both
        cases (:attr:`ShearResult.stationary`).

    Examples
    --------
    A series of samples with p = 1 and tau = 0.4 (the tensor compression-positive, so
    ``stress[:, 0, 2] = -tau``):

    >>> import numpy as np
    >>> from cohesive_rheology.dem import Scene, result_from_samples
    >>> n = 400
    >>> stress = np.zeros((n, 3, 3))
    >>> p = 1.0 + 0.01 * np.random.default_rng(8).normal(size=n)
    >>> for i in range(3):
    ...     stress[:, i, i] = p
    >>> stress[:, 0, 2] = stress[:, 2, 0] = -0.4 * p
    >>> res = result_from_samples(Scene(phi=0.6, gamma_hat=1e-3),
    ...                           {"strain": np.linspace(0.01, 4.0, n), "stress": stress},
    ...                           average_strain=2.0, steps=4000, wall_time=1.0)
    >>> round(res.pressure, 2), round(res.stress_ratio, 3), res.n_samples, res.homogeneous
    (1.0, 0.4, 201, None)
    """
    if transient not in TRANSIENT_MODES:
        raise ValueError(f"transient must be one of {TRANSIENT_MODES}, got {transient!r}")
    strain = np.asarray(samples["strain"], dtype=float)
    stress = np.asarray(samples["stress"], dtype=float)
    if stress.ndim == 2 and stress.shape[1] == 6:
        full = np.empty((stress.shape[0], 3, 3))
        for (i, j), c in zip(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)), range(6)):
            full[:, i, j] = stress[:, c]
            full[:, j, i] = stress[:, c]
        stress = full
    if stress.ndim != 3 or stress.shape[1:] != (3, 3) or stress.shape[0] != strain.size:
        raise ValueError(f"stress must have shape (n, 3, 3) with n = len(strain), got {stress.shape}")
    if strain.size == 0:
        raise ValueError("no samples: the run was shorter than one sampling interval")
    if average_strain <= 0:
        raise ValueError(f"average_strain must be > 0, got {average_strain}")
    p_all = np.trace(stress, axis1=1, axis2=2) / 3.0
    tau_all = -stress[:, 0, 2]  # compression-positive tensor: tau = -sigma_xz > 0 for u_x = gdot z
    win = choose_window(strain, p_all, tau_all, transient_strain=strain[-1] - average_strain,
                        transient=transient)
    sel = np.zeros(strain.size, dtype=bool)
    sel[win.start:] = True
    pt = p_all[sel]
    tau = tau_all[sel]
    p_avg = win.pressure
    t_avg = win.shear_stress
    eta = ratio_average(tau, pt)
    mean_t = stress[sel].mean(axis=0)
    err_t = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            err_t[i, j] = block_average(stress[sel, i, j]).sem
    z = _avg(samples, "coordination", sel)
    prof: dict[str, np.ndarray] = {}
    homog: bool | None = None
    hv = hp = math.nan
    vp = samples.get("velocity_profile")
    pp = samples.get("phi_profile")
    if vp is not None and pp is not None and np.size(vp) and np.size(pp):
        vp = np.asarray(vp, dtype=float)[sel]
        pp = np.asarray(pp, dtype=float)[sel]
        nb = vp.shape[1]
        zc = (np.arange(nb) + 0.5) / nb
        prof = {"z": zc, "velocity": vp.mean(axis=0) + (zc - 0.5), "phi": pp.mean(axis=0)}
        homog, hv, hp = homogeneity(vp, pp, scene.phi)
    sw = wall_time if shear_wall_time is None else shear_wall_time
    p = p_avg.mean
    return ShearResult(
        scene=scene,
        pressure=p,
        pressure_err=p_avg.sem,
        shear_stress=t_avg.mean,
        shear_stress_err=t_avg.sem,
        stress_ratio=eta.mean,
        stress_ratio_err=eta.sem,
        stress=mean_t,
        stress_err=err_t,
        coordination=z.mean,
        coordination_err=z.sem,
        z2=_mean(samples, "z2", sel),
        z_ext=_mean(samples, "z_ext", sel),
        z_com=_mean(samples, "z_com", sel),
        mean_overlap=_mean(samples, "overlap", sel),
        granular_temperature=_mean(samples, "temperature", sel),
        inertial_number=scene.gamma_hat / math.sqrt(p) if p > 0 else math.inf,
        homogeneous=homog,
        homogeneity_velocity=hv,
        homogeneity_phi=hp,
        profiles=prof,
        steps=int(steps),
        strain=float(strain[-1]),
        average_strain=float(strain[-1] - strain[sel][0]) if sel.any() else 0.0,
        n_samples=int(sel.sum()),
        wall_time=float(wall_time),
        particle_steps_per_s=scene.n_particles * steps / sw if sw > 0 else math.nan,
        engine=engine,
        code_version=code_version(),
        converged=p_avg.converged,
        stationary=win.stationary,
        drift_pressure=win.drift_pressure.rel,
        drift_pressure_z=win.drift_pressure.z,
        drift_shear_stress=win.drift_shear_stress.rel,
        drift_shear_stress_z=win.drift_shear_stress.z,
        transient=transient,
        transient_strain=win.transient_strain,
        extra=dict(extra or {}),
    )
