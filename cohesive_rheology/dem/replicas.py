"""Pooling independent replicas (packings) of one DEM state point.

The blocking error of one run (:func:`cohesive_rheology.dem.statistics.block_average`) measures
the time fluctuations that run sees.  It cannot see how much its *packing* differs from other
packings of the same state: at N = 500 in the quasistatic state (phi = 0.64, gamma_hat = 1e-3,
Hookean, mu = 0.1) two different seeds differ by an extra ~1 % (p) and ~1.7 % (tau) that no
single run shows, so long runs (10 strains averaged) understate the error of the mean by
1.3-1.5x (``docs/validation/dem.md``, "Standard errors: are they honest?"); at cohesive states
(vdW and Rognon, Bo* = 1e-3..1e-2, campaign-length runs) the seed-to-seed part is 2.7-5.4 % of p,
1.6-2.1x one run's own error at three of the four states, 0.8x on the vdW rate-independent
plateau (``data/dem_replica_pooling.json``).  The remedy is several independent replicas of the
same scene, differing only in ``Scene.seed``, and the error from their scatter;
:func:`pool_replicas` does this.

For M replicas with values ``x_i`` and reported (within-run) errors ``e_i`` of a quantity:

* ``mean = (1/M) sum x_i``;
* ``scatter = std(x_i, ddof=1)``: the total single-run deviation, time noise plus packing;
* ``sem = scatter / sqrt(M)``: standard error of the pooled mean, from the replicas alone;
* ``ci95 = t_{0.975, M-1} sem``: Student-t 95 % half-width (12.7 sem for M = 2, 3.18 for
  M = 4, 2.26 for M = 10), the honest interval for few replicas;
* ``within_err = sqrt(mean(e_i^2))``: the rms error the runs report themselves, and
  ``within_sem = within_err / sqrt(M)``, the error one would claim from them;
* ``excess_var_raw = scatter^2 - within_err^2`` (unbiased, may be negative),
  ``excess = sqrt(max(excess_var_raw, 0))`` and ``excess_rel = excess / |mean|``: the
  seed-to-seed (packing) part of one run's deviation, uncertain by about
  ``scatter^2 sqrt(2 / (M - 1))`` in variance (``excess_var_err``);
* ``ratio = scatter / within_err`` (1 when the runs' own errors are complete), uncertain by
  ``ratio / sqrt(2 (M - 1))``.

The estimates assume the replicas are independent and equally long on average; runs of
different length (e.g. stopped by ``target_rel_err``) pool correctly for ``mean`` and
``sem`` (the sample variance estimates the mean single-run variance), but then
``within_err`` is an rms over unequal errors.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .result import ShearResult
from .scene import Scene

__all__ = ["POOLED_QUANTITIES", "PooledQuantity", "PooledResult", "pool_replicas", "pool_values"]

#: Quantities pooled: name -> (attribute of ShearResult, attribute of its error), or for the
#: stress diagonal the tensor index.  Units: stress in k/d (Hookean) or k (Hertz), scaled;
#: eta and Z dimensionless.
POOLED_QUANTITIES: dict[str, tuple[str, str] | tuple[int, int]] = {
    "pressure": ("pressure", "pressure_err"),
    "shear_stress": ("shear_stress", "shear_stress_err"),
    "stress_ratio": ("stress_ratio", "stress_ratio_err"),
    "coordination": ("coordination", "coordination_err"),
    "sigma_xx": (0, 0),
    "sigma_yy": (1, 1),
    "sigma_zz": (2, 2),
}

_REQUIRED_ATTRS = ("scene", "pressure", "pressure_err", "shear_stress", "shear_stress_err",
                   "stress_ratio", "stress_ratio_err")


@dataclass(frozen=True)
class PooledQuantity:
    """Pooled statistics of one quantity over M replicas (units of the quantity).

    Attributes
    ----------
    name : str
        Quantity name (a key of :data:`POOLED_QUANTITIES`).
    mean : float
        Mean over the replicas, ``(1/M) sum x_i``.
    sem : float
        Standard error of ``mean`` from the scatter between replicas, ``scatter / sqrt(M)``.
    ci95 : float
        Student-t 95 % half-width, ``t_{0.975, M-1} * sem``.
    scatter : float
        ``std(x_i, ddof=1)``: total deviation of one run from the state's mean.
    within_err : float
        rms of the replicas' own reported errors, ``sqrt(mean(e_i^2))`` (nan if not reported).
    within_sem : float
        ``within_err / sqrt(M)``: the error of the mean the runs' own errors would claim.
    excess_var_raw : float
        ``scatter^2 - within_err^2``: unbiased estimate of the seed-to-seed variance of one
        run (may be negative by chance).
    excess_var_err : float
        Its approximate standard deviation, ``scatter^2 sqrt(2 / (M - 1))`` (Gaussian values).
    excess : float
        ``sqrt(max(excess_var_raw, 0))``: seed-to-seed standard deviation of one run.
    excess_rel : float
        ``excess / |mean|``.
    ratio : float
        ``scatter / within_err``: 1 when the runs' own errors are complete.
    ratio_err : float
        ``ratio / sqrt(2 (M - 1))``.
    n_replicas : int
        M, replicas with a finite value.
    """

    name: str
    mean: float
    sem: float
    ci95: float
    scatter: float
    within_err: float
    within_sem: float
    excess_var_raw: float
    excess_var_err: float
    excess: float
    excess_rel: float
    ratio: float
    ratio_err: float
    n_replicas: int

    @property
    def rel_err(self) -> float:
        """``sem / |mean|`` (inf for a zero mean)."""
        return self.sem / abs(self.mean) if self.mean != 0 else math.inf

    def to_dict(self) -> dict[str, Any]:
        """Fields as plain Python floats and ints."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def pool_values(name: str, values: Sequence[float], errors: Sequence[float] | None = None
                ) -> PooledQuantity:
    """Pool one quantity over replicas (formulas in the module docstring).

    Parameters
    ----------
    name : str
        Quantity name, for the record.
    values : sequence of float, length M
        Replica means ``x_i``; non-finite entries are dropped (all-nan gives nan results).
    errors : sequence of float, length M, optional
        Reported within-run standard errors ``e_i`` (same units); None or non-finite: the
        within-run and excess parts are nan.

    Returns
    -------
    PooledQuantity

    Examples
    --------
    >>> from cohesive_rheology.dem.replicas import pool_values
    >>> q = pool_values("pressure", [1.00, 1.02, 0.98, 1.01], [0.01, 0.01, 0.01, 0.01])
    >>> round(q.mean, 4), q.n_replicas
    (1.0025, 4)
    """
    from scipy.stats import t as student_t

    x = np.asarray(values, dtype=float).ravel()
    e = (np.full(x.shape, np.nan) if errors is None
         else np.asarray(errors, dtype=float).ravel())
    if e.shape != x.shape:
        raise ValueError(f"errors of {name} must match values in length, got {e.size} and {x.size}")
    ok = np.isfinite(x)
    x, e = x[ok], e[ok]
    m = int(x.size)
    nan = math.nan
    if m < 2:
        mean = float(x[0]) if m == 1 else nan
        return PooledQuantity(name, mean, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, m)
    mean = float(x.mean())
    scatter = float(x.std(ddof=1))
    sem = scatter / math.sqrt(m)
    ci95 = float(student_t.ppf(0.975, m - 1)) * sem
    if np.all(np.isfinite(e)) and np.all(e >= 0):
        within = float(np.sqrt(np.mean(e**2)))
    else:
        within = nan
    within_sem = within / math.sqrt(m)
    ex_raw = scatter**2 - within**2
    ex_err = scatter**2 * math.sqrt(2.0 / (m - 1))
    excess = math.sqrt(max(ex_raw, 0.0)) if math.isfinite(ex_raw) else nan
    excess_rel = excess / abs(mean) if mean != 0 else nan
    ratio = scatter / within if within > 0 else (nan if not math.isfinite(within) else math.inf)
    ratio_err = ratio / math.sqrt(2.0 * (m - 1))
    return PooledQuantity(name, mean, sem, ci95, scatter, within, within_sem, ex_raw, ex_err,
                          excess, excess_rel, ratio, ratio_err, m)


@dataclass(frozen=True)
class PooledResult:
    """Pooled averages of M independent replicas of one scene (seeds differ, nothing else).

    Attributes
    ----------
    scene : Scene
        The common scene, with the seed of the first replica kept (the other inputs are
        equal in all replicas by construction).
    seeds : tuple of int
        Seeds of the pooled replicas, in input order.
    n_replicas : int
        M.
    quantities : dict of str to PooledQuantity
        ``pressure``, ``shear_stress`` (tau = -sigma_xz of the compression-positive tensor),
        ``stress_ratio`` (eta: mean of the replicas' tau/p), ``coordination`` (Z) and the
        stress diagonal ``sigma_xx``, ``sigma_yy``, ``sigma_zz``; stresses in k/d (Hookean)
        or k (Hertz), scaled; eta and Z dimensionless.
    stress, stress_err : ndarray, shape (3, 3)
        Mean stress tensor over replicas (compression positive) and its standard error
        from their scatter, ``std(ddof=1) / sqrt(M)`` element-wise.
    engine : str
        Engine of the replicas.
    code_versions : tuple of str
        Distinct code versions that produced the replicas.
    excluded : tuple of (int, str)
        ``(seed, reason)`` of results kept out with ``on_bad="exclude"``.
    """

    scene: Scene
    seeds: tuple[int, ...]
    n_replicas: int
    quantities: dict[str, PooledQuantity]
    stress: np.ndarray
    stress_err: np.ndarray
    engine: str
    code_versions: tuple[str, ...]
    excluded: tuple[tuple[int, str], ...] = field(default_factory=tuple)

    def __getitem__(self, name: str) -> PooledQuantity:
        try:
            return self.quantities[name]
        except KeyError:
            raise KeyError(f"no pooled quantity {name!r}; valid: {sorted(self.quantities)}") from None

    @property
    def pressure(self) -> PooledQuantity:
        """Pooled p (scaled stress units)."""
        return self.quantities["pressure"]

    @property
    def shear_stress(self) -> PooledQuantity:
        """Pooled tau (scaled stress units)."""
        return self.quantities["shear_stress"]

    @property
    def stress_ratio(self) -> PooledQuantity:
        """Pooled eta = tau / p (dimensionless)."""
        return self.quantities["stress_ratio"]

    eta = stress_ratio

    @property
    def coordination(self) -> PooledQuantity:
        """Pooled Z (contacts per particle)."""
        return self.quantities["coordination"]

    def to_dict(self) -> dict[str, Any]:
        """Plain Python types: scene as a dict, quantities as dicts, arrays as lists."""
        return {
            "scene": self.scene.to_dict(),
            "seeds": list(self.seeds),
            "n_replicas": self.n_replicas,
            "quantities": {k: q.to_dict() for k, q in self.quantities.items()},
            "stress": np.asarray(self.stress).tolist(),
            "stress_err": np.asarray(self.stress_err).tolist(),
            "engine": self.engine,
            "code_versions": list(self.code_versions),
            "excluded": [list(x) for x in self.excluded],
        }

    def to_row(self) -> dict[str, Any]:
        """One flat row of scalars for ``pandas.DataFrame([...])``: the scene inputs (seed
        left out), ``n_replicas``, ``seeds`` (as "1,2,3"), and per quantity ``<q>``,
        ``<q>_err`` (sem), ``<q>_ci95``, ``<q>_scatter``, ``<q>_err_within``,
        ``<q>_excess``, ``<q>_excess_rel``, ``<q>_ratio``."""
        row: dict[str, Any] = {k: v for k, v in self.scene.to_dict().items() if k != "seed"}
        row["n_replicas"] = self.n_replicas
        row["seeds"] = ",".join(str(s) for s in self.seeds)
        row["engine"] = self.engine
        for k, q in self.quantities.items():
            row[k] = q.mean
            row[f"{k}_err"] = q.sem
            row[f"{k}_ci95"] = q.ci95
            row[f"{k}_scatter"] = q.scatter
            row[f"{k}_err_within"] = q.within_err
            row[f"{k}_excess"] = q.excess
            row[f"{k}_excess_rel"] = q.excess_rel
            row[f"{k}_ratio"] = q.ratio
        row["n_excluded"] = len(self.excluded)
        return row

    def summary(self) -> str:
        """A one-line human summary."""
        p, t, e = self.pressure, self.shear_stress, self.stress_ratio
        return (f"M={self.n_replicas} seeds: p={p.mean:.4g}±{p.sem:.2g} (t95 ±{p.ci95:.2g}, "
                f"within {p.within_sem:.2g}, excess {100 * p.excess_rel:.2g} %) "
                f"tau={t.mean:.4g}±{t.sem:.2g} (excess {100 * t.excess_rel:.2g} %) "
                f"eta={e.mean:.4f}±{e.sem:.2g}")


def _scene_difference(a: Scene, b: Scene) -> list[str]:
    da, db = a.to_dict(), b.to_dict()
    return [f"{k}: {da[k]!r} != {db.get(k)!r}" for k in da if k != "seed" and da[k] != db.get(k)]


def _badness(r: Any) -> str | None:
    """Why a result cannot be pooled (failed or inhomogeneous), or None."""
    for a in ("pressure", "pressure_err", "shear_stress", "shear_stress_err"):
        v = getattr(r, a)
        if v is None or not math.isfinite(float(v)):
            return f"{a} is {v!r} (failed run)"
    if getattr(r, "homogeneous", None) is False:
        return "inhomogeneous (Appendix A verdict homogeneous=False)"
    return None


def pool_replicas(results: Sequence[ShearResult], *, on_bad: str = "raise") -> PooledResult:
    """Pool M >= 2 independent replicas of one scene, differing only in the seed.

    The error of the pooled mean comes from the scatter between replicas, which includes
    the packing-to-packing (seed-to-seed) variation that one run's blocking error cannot see
    (formulas in the module docstring).  Beside it the runs' own errors and the excess
    seed-to-seed part are reported.

    Parameters
    ----------
    results : sequence of ShearResult
        Runs of the same :class:`~cohesive_rheology.dem.Scene` apart from ``seed`` (distinct
        seeds), by the same engine.  Anything with the attributes of a ShearResult works.
    on_bad : {"raise", "exclude"}
        What to do with a failed run (non-finite p, tau or their errors) or an
        inhomogeneous one (``homogeneous is False``): raise a ValueError, or keep it out,
        record it in :attr:`PooledResult.excluded` and warn.  Mismatched scenes always raise.

    Returns
    -------
    PooledResult

    Raises
    ------
    ValueError
        Fewer than 2 results (after exclusion), scenes differing in anything but the seed
        (the message names the field and both values), repeated seeds, mixed engines, or a
        failed / inhomogeneous result with ``on_bad="raise"``.

    Examples
    --------
    Four replicas of a tiny scene (in production: ``strain=12, average_strain=10`` of a few
    hundred particles or more):

    >>> from cohesive_rheology.dem import Scene, pool_replicas, run
    >>> base = Scene(phi=0.55, gamma_hat=1e-2, n_particles=100)
    >>> runs = [run(base.replace(seed=s), strain=0.1, average_strain=0.05, progress=False)
    ...         for s in range(1, 5)]
    >>> pooled = pool_replicas(runs)
    >>> pooled.seeds, pooled.n_replicas, pooled.pressure.n_replicas
    ((1, 2, 3, 4), 4, 4)
    """
    if on_bad not in ("raise", "exclude"):
        raise ValueError(f"on_bad must be 'raise' or 'exclude', got {on_bad!r}")
    results = list(results)
    if len(results) < 2:
        raise ValueError(f"pool_replicas needs at least 2 results (independent seeds), got {len(results)}")
    for i, r in enumerate(results):
        missing = [a for a in _REQUIRED_ATTRS if not hasattr(r, a)]
        if missing:
            raise ValueError(f"results[{i}] is not a ShearResult: missing {missing}")
        if not isinstance(r.scene, Scene):
            raise ValueError(  # noqa: TRY004 -- the project reports bad inputs as ValueError
                f"results[{i}].scene must be a Scene, got {type(r.scene).__name__}")
    ref = results[0]
    for i, r in enumerate(results[1:], start=1):
        diff = _scene_difference(ref.scene, r.scene)
        if diff:
            raise ValueError(
                f"results[{i}] has a different scene from results[0] in "
                f"{', '.join(diff)}; replicas may differ only in the seed")
        e0, e1 = getattr(ref, "engine", None), getattr(r, "engine", None)
        if e0 != e1:
            raise ValueError(f"results[{i}] has a different engine from results[0]: "
                             f"engine: {e1!r} != {e0!r}; pool runs of one engine")
    seen: dict[int, int] = {}
    for i, r in enumerate(results):
        s = r.scene.seed
        if s in seen:
            raise ValueError(f"results[{i}] and results[{seen[s]}] have the same seed {s}: "
                             "the same packing, not an independent replica")
        seen[s] = i
    keep, excluded = [], []
    for i, r in enumerate(results):
        why = _badness(r)
        if why is None:
            keep.append(r)
        elif on_bad == "raise":
            raise ValueError(f"results[{i}] (seed {r.scene.seed}) cannot be pooled: {why}; "
                             "pass on_bad='exclude' to keep it out")
        else:
            excluded.append((int(r.scene.seed), why))
    if excluded:
        warnings.warn(f"pool_replicas: kept out {len(excluded)} result(s): "
                      + "; ".join(f"seed {s}: {w}" for s, w in excluded), stacklevel=2)
    if len(keep) < 2:
        raise ValueError(f"pool_replicas needs at least 2 usable results, got {len(keep)} "
                         f"after keeping out {len(excluded)}")
    m = len(keep)
    quantities: dict[str, PooledQuantity] = {}
    stresses = [np.asarray(getattr(r, "stress", np.full((3, 3), np.nan)), dtype=float)
                for r in keep]
    stress_errs = [np.asarray(getattr(r, "stress_err", np.full((3, 3), np.nan)), dtype=float)
                   for r in keep]
    for name, spec in POOLED_QUANTITIES.items():
        if isinstance(spec[0], int):
            i, j = spec
            vals = [s[i, j] if s.shape == (3, 3) else math.nan for s in stresses]
            errs = [s[i, j] if s.shape == (3, 3) else math.nan for s in stress_errs]
        else:
            a, b = spec
            vals = [float(getattr(r, a, math.nan)) for r in keep]
            errs = [float(getattr(r, b, math.nan)) for r in keep]
        quantities[name] = pool_values(name, vals, errs)
    st = np.array([s if s.shape == (3, 3) else np.full((3, 3), np.nan) for s in stresses])
    stress = st.mean(axis=0)
    stress_err = st.std(axis=0, ddof=1) / math.sqrt(m)
    first = keep[0]  # results[0] may have been kept out: the record names a pooled seed
    return PooledResult(
        scene=first.scene,
        seeds=tuple(int(r.scene.seed) for r in keep),
        n_replicas=m,
        quantities=quantities,
        stress=stress,
        stress_err=stress_err,
        engine=str(getattr(first, "engine", "")),
        code_versions=tuple(sorted({str(getattr(r, "code_version", "")) for r in keep})),
        excluded=tuple(excluded),
    )
