r"""The whole Appendix B procedure: :func:`calibrate` and its result, :class:`CalibrationResult`.

:func:`calibrate` filters the rows (:func:`~cohesive_rheology.calibration.good_points`), makes
their errors honest (:func:`~cohesive_rheology.calibration.replica_errors`), and walks
:data:`~cohesive_rheology.calibration.STEP_TABLE`: each step fits its constants with the
reference set of the steps before it, and with ``n_passes > 1`` the whole walk is repeated
from the fitted set.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..parameters import MODEL_CONSTANTS, ParameterSet, parameter_set
from ..provenance import code_version
from .dataset import good_points
from .errors import replica_errors
from .steps import STEP_TABLE, STEPS, STRESS_VARY, CalibrationError, StepFit, _jsonable

__all__ = ["CalibrationResult", "calibrate", "fitted_parameter_set"]


@dataclass
class CalibrationResult:
    """Outcome of :func:`calibrate`: the step fits, the skipped steps and the provenance."""

    dataset: str
    base_name: str
    base_mu: float
    steps: dict[str, StepFit]
    skipped: dict[str, str]
    excluded: dict[str, int]
    n_rows: int
    code_version: str
    created: str
    options: dict[str, Any] = field(default_factory=dict)

    # -- access ---------------------------------------------------------------------------
    @property
    def fitted(self) -> dict[str, tuple[float, float | None, str]]:
        """name -> (value, stderr, step) for every fitted constant (the last step wins)."""
        out: dict[str, tuple[float, float | None, str]] = {}
        for s in STEPS:
            if s in self.steps:
                st = self.steps[s]
                for n in st.varied:
                    out[n] = (st.values[n], st.stderr.get(n), s)
        return out

    def source(self, step: str) -> str:
        """Provenance string of a constant fitted in ``step``."""
        return f"fitted: {self.dataset}, {STEP_TABLE[step].label}"

    def parameter_set(self, base: ParameterSet | None = None) -> ParameterSet:
        """The base set with the fitted constants replaced (see :func:`fitted_parameter_set`)."""
        return fitted_parameter_set(self, base=base)

    def summary(self) -> str:
        lines = [f"calibration of {self.base_name} mu={self.base_mu:g} from {self.dataset} "
                 f"({self.n_rows} rows; excluded: {self.excluded or 'none'})"]
        for s in STEPS:
            if s in self.steps:
                lines.append("  " + self.steps[s].summary())
            elif s in self.skipped:
                lines.append(f"  {STEP_TABLE[s].label}: skipped: {self.skipped[s]}")
        return "\n".join(lines)

    # -- persistence ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return _jsonable({
            "dataset": self.dataset, "base_name": self.base_name, "base_mu": self.base_mu,
            "code_version": self.code_version, "created": self.created, "n_rows": self.n_rows,
            "excluded": self.excluded, "options": self.options, "skipped": self.skipped,
            "fitted": {n: {"value": v, "stderr": e, "step": s, "source": self.source(s)}
                       for n, (v, e, s) in self.fitted.items()},
            "steps": {k: v.to_dict() for k, v in self.steps.items()},
        })

    def save(self, path: str | Path) -> Path:
        """Write the fit as JSON (values, errors, correlations, selections, provenance)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n")
        return path

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "CalibrationResult":
        return cls(dataset=d["dataset"], base_name=d["base_name"], base_mu=float(d["base_mu"]),
                   steps={k: StepFit.from_dict(v) for k, v in d["steps"].items()},
                   skipped=dict(d.get("skipped", {})), excluded=dict(d.get("excluded", {})),
                   n_rows=int(d.get("n_rows", 0)), code_version=d.get("code_version", ""),
                   created=d.get("created", ""), options=dict(d.get("options", {})))

    @classmethod
    def load(cls, path: str | Path) -> "CalibrationResult":
        """Read a fit written by :meth:`save`."""
        return cls.from_dict(json.loads(Path(path).read_text()))


def calibrate(df, base: ParameterSet, *, dataset: str = "<in memory>",
              steps: Sequence[str] = STEPS, on_missing: str = "raise", min_share: float = 0.8,
              rel_floor: float = 0.02, phi_c_tol: float = 0.005, n_passes: int = 2,
              blend: bool = True, stress_vary: Sequence[str] = STRESS_VARY,
              fixed: Sequence[str] = (), n_particles: int | None = None,
              pool_seeds: bool = True, seed_error: Any = "measured",
              min_scatter_replicas: int = 8,
              seed_scale_with_n: bool = True) -> CalibrationResult:
    """Run the Appendix B procedure on a DEM dataset.

    Parameters
    ----------
    df : pandas.DataFrame
        Sweep rows (:func:`load_dataset`); filtered with :func:`good_points` for ``base.mu``,
        ``base.contact`` and ``base.cohesion`` (Bo* = 0 rows of any cohesion model are kept).
    base : ParameterSet
        Starting values and the constants not fitted (e.g. Table I).
    dataset : str
        Name recorded in the provenance (``data/dem/<file>``).
    steps : sequence of str
        Subset of :data:`STEPS` to run, in that order.
    on_missing : {"raise", "skip"}
        What a step with too few points or an unconstrained parameter does: raise
        :class:`CalibrationError`, or record the reason in ``result.skipped`` and keep the base
        values.  A fit that fails to converge is treated the same way.
    min_share : float
        Regime share a point needs to enter a regime fit
        (:func:`~cohesive_rheology.calibration.regime_shares`).
    rel_floor : float
        Floor of the relative pressure error in the weights.
    phi_c_tol : float
        Half-width in phi of the step-4 selection around the fitted phi_c.
    n_passes : int
        Passes of the whole procedure (1-3).  Each later pass starts from the fitted set of the
        one before: the selections use fitted shares and the held constants of the blended
        fits are the fitted ones.  Default 2.
    blend : bool
        True (default): steps 1-3 fit Eq. (10) with only the step's constants free, so the
        other terms' share (up to 1 - min_share) does not bias them.  False: the pure terms
        Eqs. (9), (7), (11) are fitted to the selected points, literally as in Appendix B.
    stress_vary : sequence of str
        Constants of Eqs. (14)-(15) fitted in step 5.
    fixed : sequence of str
        Pressure constants to hold at the base values in every step.
    n_particles : int, optional
        Use only runs of this system size (see :func:`good_points`).
    pool_seeds : bool
        Pool runs that differ only in the seed before fitting, with the replica-scatter error
        (:func:`pool_seed_replicas`; default True).
    seed_error : "measured", path, mapping or None
        Seed-to-seed relative error added in quadrature to single runs (:func:`seed_scatter`):
        "measured" (default) reads :data:`SEED_SCATTER_FILE`; None switches it off.
    min_scatter_replicas : int
        Fewer pooled replicas than this: the error is the larger of the scatter error and the
        model error (:func:`pool_seed_replicas`; default 8).
    seed_scale_with_n : bool
        Scale the table's seed-to-seed variance (measured at N = 500) to each run's number of
        particles as 1/N (:func:`seed_scatter`; default True).

    Returns
    -------
    CalibrationResult

    Examples
    --------
    Synthetic noncohesive data from Table I (alpha_inert taken as 0.05), fitted back:

    >>> import dataclasses, numpy as np, pandas as pd, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import calibrate
    >>> base = cr.parameter_set("hookean-vdw", 0.1).published()
    >>> true = dataclasses.replace(base, alpha_inert=0.05)
    >>> phi, g = np.meshgrid([0.50, 0.54, 0.58, 0.60, 0.62, 0.63, 0.64], np.logspace(-5, -2, 4))
    >>> df = pd.DataFrame({"phi": phi.ravel(), "gamma_hat": g.ravel(), "bond": 0.0,
    ...                    "mu": 0.1, "contact": "hookean", "cohesion": "none"})
    >>> df["pressure"] = cr.pressure(df["phi"], df["gamma_hat"], 0.0, true)
    >>> df["pressure_err"] = 0.01 * df["pressure"]
    >>> fit = calibrate(df, base, steps=("inertial", "quasistatic"), seed_error=None)
    >>> {n: round(v, 3) for n, (v, e, step) in fit.fitted.items()}
    {'phi_c': 0.614, 'chi': 2.08, 'alpha_inert': 0.05, 'eps': 1.0, 'alpha_qs': 0.36}
    >>> fit.parameter_set().alpha_inert == fit.fitted["alpha_inert"][0]
    True
    """
    bad = [s for s in steps if s not in STEPS]
    if bad:
        raise ValueError(f"steps: unknown {bad}; valid steps are {STEPS}")
    if on_missing not in ("raise", "skip"):
        raise ValueError(f"on_missing must be 'raise' or 'skip', got {on_missing!r}")
    if not 0.5 <= min_share < 1.0:
        raise ValueError(f"min_share must be in [0.5, 1), got {min_share}")
    if n_passes not in (1, 2, 3):
        raise ValueError(f"n_passes must be 1, 2 or 3, got {n_passes}")
    for n in ("phi_c", "chi", "eps", "alpha_qs", "alpha_int"):
        if getattr(base, n) is None:
            raise ValueError(f"base set {base.name!r} lacks {n}: a starting value is needed")
    good = good_points(df, mu=base.mu, contact=base.contact, cohesion=base.cohesion,
                       n_particles=n_particles)
    good = replica_errors(good, base, pool_seeds=pool_seeds, seed_error=seed_error,
                          min_scatter_replicas=min_scatter_replicas,
                          seed_scale_with_n=seed_scale_with_n)
    ref = base
    options = {"min_share": min_share, "rel_floor": rel_floor, "phi_c_tol": phi_c_tol,
               "blend": blend, "stress_vary": stress_vary, "fixed": fixed}
    result = None
    for _pass in range(n_passes):
        fits: dict[str, StepFit] = {}
        skipped: dict[str, str] = {}
        for s, step in STEP_TABLE.items():
            if s not in steps:
                continue
            try:
                st = step.fit(good, ref, **{kw: options[opt] for opt, kw in step.options.items()})
            except CalibrationError as exc:
                if on_missing == "raise":
                    raise
                skipped[s] = str(exc)
                continue
            fits[s] = st
            ref = dataclasses.replace(ref, **{n: st.values[n] for n in st.varied})
        result = CalibrationResult(
            dataset=str(dataset), base_name=base.name, base_mu=base.mu, steps=fits,
            skipped=skipped, excluded=dict(good.attrs.get("excluded", {})), n_rows=len(df),
            code_version=code_version(),
            created=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            options={"min_share": min_share, "rel_floor": rel_floor, "phi_c_tol": phi_c_tol,
                     "n_passes": n_passes, "blend": blend, "stress_vary": list(stress_vary),
                     "fixed": list(fixed), "steps": list(steps),
                     "n_particles": n_particles, "pool_seeds": pool_seeds,
                     "seed_error": (seed_error if seed_error is None or isinstance(
                         seed_error, Mapping) else str(seed_error)),
                     "min_scatter_replicas": min_scatter_replicas,
                     "seed_scale_with_n": seed_scale_with_n,
                     "pooled": good.attrs.get("pooled", []),
                     "seed_rel_by_regime": _seed_summary(good, min_scatter_replicas)})
    assert result is not None
    return result


def _seed_summary(good, min_scatter_replicas: int) -> dict[str, list[float]]:
    """regime -> [s_p, s_eta]: the largest used in each regime, i.e. over the single runs and
    the points pooled from fewer than ``min_scatter_replicas`` replicas (the scatter error of
    the others contains the seed part; one value per regime unless contact laws, cohesion
    models or error estimators are mixed)."""
    out: dict[str, list[float]] = {}
    if "seed_regime" not in good:
        return out
    n = good["n_replicas"].to_numpy(int)
    used = good[(n == 1) | (n < min_scatter_replicas)]
    for r, g in used.groupby("seed_regime"):
        out[str(r)] = [float(g["seed_rel_p"].max()), float(g["seed_rel_eta"].max())]
    return out


def _as_result(fit: CalibrationResult | str | Path) -> CalibrationResult:
    if isinstance(fit, CalibrationResult):
        return fit
    return CalibrationResult.load(fit)


def fitted_parameter_set(fit_file_or_result: CalibrationResult | str | Path,
                         base: ParameterSet | None = None, *,
                         name: str | None = None) -> ParameterSet:
    """A ParameterSet with the fitted constants of a saved fit (``dataclasses.replace``).

    Parameters
    ----------
    fit_file_or_result : CalibrationResult or path
        The result of :func:`calibrate` or the JSON written by :meth:`CalibrationResult.save`.
    base : ParameterSet, optional
        Set whose other constants are kept (default: ``parameter_set(fit.base_name,
        fit.base_mu)``).
    name : str, optional
        Name of the new set (default: the base name).

    Returns
    -------
    ParameterSet
        Fitted constants replaced, with their standard errors in ``uncertainties`` and
        ``"fitted: <dataset>, <step>"`` in ``sources``; they are removed from ``missing``.

    Examples
    --------
    Fit alpha_inert to synthetic inertial points with every other Table I constant held, save
    the fit, and read the completed set back from the file:

    >>> import dataclasses, tempfile, pathlib, numpy as np, pandas as pd, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import calibrate, fitted_parameter_set
    >>> base = cr.parameter_set("hookean-vdw", 0.1).published()
    >>> phi, g = np.meshgrid([0.50, 0.53, 0.56, 0.58], [1e-3, 3e-3, 1e-2])
    >>> df = pd.DataFrame({"phi": phi.ravel(), "gamma_hat": g.ravel(), "bond": 0.0, "mu": 0.1})
    >>> true = dataclasses.replace(base, alpha_inert=0.05)
    >>> p = cr.pressure(df["phi"], df["gamma_hat"], 0.0, true)
    >>> noise = np.random.default_rng(1).standard_normal(len(df))
    >>> df["pressure"], df["pressure_err"] = p * (1 + 0.01 * noise), 0.01 * p
    >>> fit = calibrate(df, base, steps=("inertial",), fixed=("phi_c", "chi"), seed_error=None,
    ...                 dataset="synthetic")
    >>> path = fit.save(pathlib.Path(tempfile.mkdtemp()) / "fit.json")
    >>> ps = fitted_parameter_set(path)
    >>> round(ps.alpha_inert, 3), ps.sources["alpha_inert"]
    (0.05, 'fitted: synthetic, Appendix B step 1, Eq. (9) inertial fit')
    """
    fit = _as_result(fit_file_or_result)
    if base is None:
        base = parameter_set(fit.base_name, fit.base_mu)
    values = {}
    unc = dict(base.uncertainties)
    src = dict(base.sources)
    missing = dict(base.missing)
    for n, (v, e, s) in fit.fitted.items():
        if n not in MODEL_CONSTANTS:
            continue
        values[n] = v
        if e is not None:
            unc[n] = e
        else:
            unc.pop(n, None)
        src[n] = fit.source(s)
        missing.pop(n, None)
    return dataclasses.replace(base, name=name or base.name, uncertainties=unc, sources=src,
                               missing=missing, **values)

