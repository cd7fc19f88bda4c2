r"""The steps of the Appendix B procedure: one function per step and the table that runs them.

Each step selects its points from the good rows by the regime shares of Eq. (10)
(:func:`~cohesive_rheology.calibration.regime_shares`) under the current reference set, fits its
constants with an lmfit model of :mod:`cohesive_rheology.calibration.models`, and returns a
:class:`StepFit`.  A step with too few points or too few distinct phi, a fit that does not
converge, no covariance, or a standard error larger than the value ends in a
:class:`CalibrationError` that names the constants and the DEM data that would constrain them.
:data:`STEP_TABLE` lists the steps in the order of Appendix B with the options of
:func:`~cohesive_rheology.calibration.calibrate` each one takes.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping, NamedTuple, Sequence

import numpy as np

from .. import closures as cl
from ..parameters import ParameterSet
from .dataset import log_pressure_sigma, reference_set, regime_shares
from .models import (BlendedPressureModel, CohesiveModel, EtaCohesiveModel, EtaStarModel,
                     InertialModel, QuasistaticModel, inertial_prefactor)

__all__ = ["CalibrationError", "StepFit", "Step", "STEP_TABLE", "STEPS", "STRESS_VARY",
           "fit_inertial", "fit_quasistatic", "fit_cohesive", "fit_critical",
           "fit_stress_ratio", "fit_stress_ratio_cohesive"]


class CalibrationError(ValueError):
    """The data cannot constrain a constant, or a fit did not converge.

    The message names the constants, the step, and the DEM data that would constrain them.
    """


@dataclass
class StepFit:
    """Result of one calibration step.

    Attributes
    ----------
    step : str
        One of :data:`STEPS`.
    label : str
        Human description with the equation numbers.
    values, stderr : dict
        Best-fit value and standard error of every parameter of the step's model (fixed ones
        have stderr None).
    varied : tuple of str
        Parameters that were fitted.
    correl : dict
        Correlations between varied parameters, ``correl[a][b]``.
    n_points : int
        Points in the fit; ``points`` their row labels in the dataset.
    selection : str
        The rule that chose the points, in words.
    chisqr, redchi : float
        Weighted chi-square and its reduced value.
    success : bool
        lmfit's convergence flag.
    message : str
        lmfit's message.
    checks : dict
        Consistency checks (e.g. phi_c fitted free in the quasistatic step).
    model_result : lmfit.model.ModelResult or None
        The full lmfit result (not saved to JSON).
    """

    step: str
    label: str
    values: dict[str, float]
    stderr: dict[str, float | None]
    varied: tuple[str, ...]
    correl: dict[str, dict[str, float]]
    n_points: int
    points: list
    selection: str
    chisqr: float
    redchi: float
    success: bool
    message: str
    checks: dict[str, Any] = field(default_factory=dict)
    model_result: Any = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(dataclasses.replace(self, model_result=None))
        d.pop("model_result")
        d["varied"] = list(self.varied)
        d["points"] = [_jsonable(p) for p in self.points]
        return _jsonable(d)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "StepFit":
        d = dict(d)
        d["varied"] = tuple(d["varied"])
        return cls(**d)

    def summary(self) -> str:
        parts = []
        for n in self.varied:
            e = self.stderr.get(n)
            parts.append(f"{n} = {self.values[n]:.5g} ± {e:.2g}" if e is not None else
                         f"{n} = {self.values[n]:.5g}")
        return f"{self.label}: " + ", ".join(parts) + f" ({self.n_points} points, " \
            f"reduced chi^2 {self.redchi:.3g})"


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _step_from_lmfit(step: str, res, varied: Sequence[str], data_index, selection: str,
                     checks: dict | None = None) -> StepFit:
    values = {n: float(p.value) for n, p in res.params.items()}
    stderr = {n: (float(p.stderr) if (p.stderr is not None and n in varied) else None)
              for n, p in res.params.items()}
    correl = {}
    for n in varied:
        c = res.params[n].correl or {}
        correl[n] = {m: float(v) for m, v in c.items() if m in varied}
    return StepFit(step=step, label=STEP_TABLE[step].label, values=values, stderr=stderr,
                   varied=tuple(varied), correl=correl, n_points=int(res.ndata),
                   points=list(data_index), selection=selection, chisqr=float(res.chisqr),
                   redchi=float(res.redchi), success=bool(res.success),
                   message=str(res.message), checks=dict(checks or {}), model_result=res)


def _require_points(step: str, names: Sequence[str], n: int, n_min: int, n_phi: int | None,
                    n_phi_min: int, needs: str) -> None:
    if n < n_min or (n_phi is not None and n_phi < n_phi_min):
        have = f"{n} point{'s' if n != 1 else ''}"
        if n_phi is not None:
            have += f" at {n_phi} distinct phi"
        want = f"at least {n_min} points" + (f" at {n_phi_min} or more distinct phi"
                                              if n_phi is not None else "")
        raise CalibrationError(
            f"{', '.join(names)} ({STEP_TABLE[step].label}): the data have {have} in this regime, "
            f"{want} are needed. Needed data: {needs}.")


def _check_fit(step: str, res, varied: Sequence[str], needs: str) -> None:
    bad_conv = not res.success
    if bad_conv:
        raise CalibrationError(
            f"{', '.join(varied)} ({STEP_TABLE[step].label}): the Levenberg-Marquardt fit did not "
            f"converge ({res.message}). Check the starting values or add data: {needs}.")
    if not res.errorbars:
        raise CalibrationError(
            f"{', '.join(varied)} ({STEP_TABLE[step].label}): no covariance could be estimated "
            f"(the data do not constrain every parameter; a parameter may sit at a bound). "
            f"Needed data: {needs}.")
    loose = [n for n in varied
             if res.params[n].stderr is None or not np.isfinite(res.params[n].stderr)
             or res.params[n].stderr > abs(res.params[n].value)]
    if loose:
        raise CalibrationError(
            f"{', '.join(loose)} ({STEP_TABLE[step].label}): the data cannot constrain "
            + ", ".join(f"{n} (fit {res.params[n].value:.3g} ± {res.params[n].stderr})"
                        for n in loose)
            + f": standard error larger than the value. Needed data: {needs}. "
            "Or fix the parameter (fixed=...).")


def _params(model, guessed, vary: Iterable[str], bounds_from=None, names: Sequence[str] = ()):
    """The guessed parameters with ``vary`` free and the rest held; every value must exist.

    ``bounds_from`` (parameters of a pure-term model's guess) gives the starting values and
    bounds of ``names``, the step's own constants, when the blended model fits them.
    """
    vary = set(vary)
    for n in names:
        q = bounds_from[n]
        guessed[n].set(min=q.min, max=q.max)
        guessed[n].set(value=q.value)
    for n, par in guessed.items():
        if par.value is None or not np.isfinite(par.value):
            if n in vary:
                raise CalibrationError(f"no starting value for {n}")
            raise CalibrationError(f"{n} is needed as a fixed value but is missing")
        par.set(vary=n in vary)
    return guessed


def _n_phi(sel) -> int:
    return int(np.unique(np.round(sel["phi"].to_numpy(float), 6)).size)


def _sel_text(rule: str, min_share: float) -> str:
    return rule.replace("{min_share}", f"{min_share:g}")


def _blend_note(blend: bool) -> str:
    return ("; fitted through the blend of Eq. (10), other constants held" if blend
            else "; pure term fitted (Appendix B)")


def _fit_log_p(step: str, sel, ref: ParameterSet, vary: Sequence[str], pure_model, pure_params,
               blend: bool, pure_vars: Mapping[str, np.ndarray], rel_floor: float, needs: str):
    """Fit log p of the selected points, with the pure term or the blended Eq. (10).

    The step's constants (those of the pure model but phi_c where the step holds it) start
    and are bounded as the pure model's guess ``pure_params`` says; in the blend the other
    constants are held at ``ref``.
    """
    y = np.log(sel["pressure"].to_numpy(float))
    w = 1.0 / log_pressure_sigma(sel, rel_floor)
    if blend:
        model = BlendedPressureModel()
        own = [n for n in pure_model.param_names if n in pure_params]
        params = _params(model, model.guess(y, params=ref), vary, pure_params, own)
        res = model.fit(y, params, phi=sel["phi"].to_numpy(float),
                        gamma_hat=sel["gamma_hat"].to_numpy(float),
                        bond=sel["bond"].to_numpy(float), weights=w, scale_covar=True)
    else:
        model = pure_model
        res = model.fit(y, _params(model, pure_params, vary), weights=w, scale_covar=True,
                        **pure_vars)
    _check_fit(step, res, vary, needs)
    return res, y, w


def fit_inertial(df, ref: ParameterSet, *, min_share: float = 0.8, rel_floor: float = 0.02,
                 inertial_max_rate: float = 1e-2, max_iter: int = 6, blend: bool = True,
                 fixed: Sequence[str] = ()) -> StepFit:
    """Step 1: phi_c, chi, alpha_inert from noncohesive inertial points, Eq. (9).

    The points are the noncohesive ones below phi_c whose inertial share is at least
    ``min_share``; the selection is repeated with the shares of the fitted values until it no
    longer changes (at most ``max_iter`` times).  A reference without alpha_inert starts from
    the paper's threshold rule instead (phi <= phi_c - 0.005, gamma_hat <=
    ``inertial_max_rate``).

    Parameters
    ----------
    df : pandas.DataFrame
        Good points (:func:`~cohesive_rheology.calibration.good_points`).
    ref : ParameterSet
        Reference set: starting values of phi_c and chi, and the constants of the other terms
        used in the shares.  A missing alpha_inert starts the threshold selection.
    min_share : float
        Minimum inertial share of a point (:func:`~cohesive_rheology.calibration.regime_shares`).
    rel_floor : float
        Floor of the relative error of p.
    inertial_max_rate : float
        gamma_hat limit of the first (threshold) selection when ref lacks alpha_inert.
    max_iter : int
        Most selection-and-fit rounds.
    blend : bool
        True: fit Eq. (10) with only these constants free (the intermediate term of ``ref``
        held), so the share of the other terms does not bias them.  False: fit the pure term
        Eq. (9) to the selected points, literally as Appendix B.
    fixed : sequence of str
        Names among phi_c, chi, alpha_inert to hold at the ref value.

    Returns
    -------
    StepFit

    Examples
    --------
    >>> import dataclasses, numpy as np, pandas as pd, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import fit_inertial
    >>> true = dataclasses.replace(cr.parameter_set("hookean-vdw", 0.1), alpha_inert=0.05)
    >>> phi, g = np.meshgrid([0.50, 0.53, 0.56, 0.58], [1e-3, 3e-3, 1e-2])
    >>> df = pd.DataFrame({"phi": phi.ravel(), "gamma_hat": g.ravel(), "bond": 0.0})
    >>> df["pressure"] = cr.pressure(df["phi"], df["gamma_hat"], 0.0, true)
    >>> st = fit_inertial(df, dataclasses.replace(true, alpha_inert=None))
    >>> round(st.values["alpha_inert"], 4), round(st.values["phi_c"], 4)
    (0.05, 0.614)
    """
    names = ("phi_c", "chi", "alpha_inert")
    needs = ("noncohesive (Bo* = 0) homogeneous DEM runs below phi_c (e.g. phi = 0.55-0.60) at "
             "gamma_hat 1e-4..1e-2, where Bagnold scaling p ~ gamma_hat^2 holds")
    nc = df[df["bond"].astype(float) == 0.0]
    phi_all = nc["phi"].to_numpy(float)
    g_all = nc["gamma_hat"].to_numpy(float)
    phi_c, chi, a_inert = ref.phi_c, ref.chi, ref.alpha_inert
    if a_inert is None:
        mask = (phi_all <= phi_c - 0.005) & (g_all <= inertial_max_rate)
        rule = (f"first pass by threshold (reference lacks alpha_inert): Bo* = 0, phi <= phi_c "
                f"- 0.005, gamma_hat <= {inertial_max_rate:g}; then")
    else:
        mask = None
        rule = ""
    rule += " Bo* = 0, phi < phi_c and inertial share >= {min_share} under the current parameters"
    vary = [n for n in names if n not in fixed]
    prev = None
    res = sel = None
    for _ in range(max_iter):
        if mask is None or prev is not None:
            cur = dataclasses.replace(ref, phi_c=phi_c, chi=chi, alpha_inert=a_inert)
            below = phi_all < phi_c
            sh = np.zeros(phi_all.size)
            if below.any():
                sh[below] = regime_shares(phi_all[below], g_all[below], 0.0,
                                          reference_set(cur))["inertial"]
            mask = below & (sh >= min_share)
        key = tuple(np.flatnonzero(mask))
        if key == prev:
            break
        prev = key
        sel = nc[mask]
        _require_points("inertial", vary, len(sel), len(vary) + 2, _n_phi(sel), 3, needs)
        phi = sel["phi"].to_numpy(float)
        g = sel["gamma_hat"].to_numpy(float)
        p = sel["pressure"].to_numpy(float)
        a0 = a_inert if a_inert is not None else inertial_prefactor(p, phi, g, phi_c, chi)
        model = InertialModel()
        start = model.guess(np.log(p), phi=phi, gamma_hat=g, phi_c=phi_c, chi=chi,
                            alpha_inert=a0)
        res, *_ = _fit_log_p("inertial", sel, ref, vary, model, start, blend,
                             {"phi": phi, "gamma_hat": g}, rel_floor, needs)
        phi_c, chi, a_inert = (float(res.params[n].value) for n in names)
    assert res is not None and sel is not None
    return _step_from_lmfit("inertial", res, vary, list(sel.index),
                            _sel_text(rule, min_share) + _blend_note(blend))


def _phi_c_free_check(model, values: Mapping[str, float], bounds: Mapping[str, tuple],
                      y, w, **indep) -> dict[str, Any]:
    """The pure-term fit with phi_c free (Appendix B's consistency check) as a JSON-able dict.

    Every constant starts at ``values``; those in ``bounds`` are bounded so, the others not.
    A failing check records its error instead: a check must not end the calibration.
    """
    params = model.make_params(**values)
    for n in params:
        params[n].set(min=bounds.get(n, (-np.inf, np.inf))[0],
                      max=bounds.get(n, (-np.inf, np.inf))[1])
    try:
        r2 = model.fit(y, params, weights=w, scale_covar=True, **indep)
    except Exception as exc:
        return {"error": str(exc)}
    return {"phi_c": float(r2.params["phi_c"].value),
            "stderr": _jsonable(r2.params["phi_c"].stderr), "success": bool(r2.success)}


def _shares_of(sub, ref: ParameterSet, side, term: str) -> np.ndarray:
    """Share of ``term`` at the rows ``side`` of ``sub`` (0 elsewhere)."""
    sh = np.zeros(len(sub))
    if side.any():
        sh[side] = regime_shares(sub["phi"].to_numpy(float)[side],
                                 sub["gamma_hat"].to_numpy(float)[side],
                                 sub["bond"].to_numpy(float)[side], reference_set(ref))[term]
    return sh


def fit_quasistatic(df, ref: ParameterSet, *, min_share: float = 0.8, rel_floor: float = 0.02,
                    blend: bool = True, fixed: Sequence[str] = ()) -> StepFit:
    """Step 2: eps and alpha_QS from noncohesive quasistatic points, Eq. (7), phi_c fixed.

    The points are the noncohesive ones above phi_c whose quasistatic share is at least
    ``min_share``.  The pure-term fit with phi_c free is stored in ``checks["phi_c_free"]``
    (Appendix B: "close to the ones previously determined in the inertial regime").
    Parameters as in :func:`fit_inertial`.

    Examples
    --------
    >>> import numpy as np, pandas as pd, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import fit_quasistatic
    >>> ps = cr.parameter_set("hookean-vdw", 0.1)
    >>> df = pd.DataFrame({"phi": [0.62, 0.625, 0.63, 0.635, 0.64], "gamma_hat": 1e-6,
    ...                    "bond": 0.0})
    >>> df["pressure"] = cr.pressure(df["phi"], df["gamma_hat"], 0.0, ps) * [1, 1.01, 1, 0.99, 1]
    >>> st = fit_quasistatic(df, ps)
    >>> bool(abs(st.values["eps"] - ps.eps) < 0.05), st.n_points
    (True, 5)
    """
    needs = ("noncohesive homogeneous DEM runs above phi_c (e.g. phi = 0.62-0.64) at low "
             "gamma_hat (1e-5..1e-4) where p is rate independent")
    names = ("eps", "alpha_qs")
    vary = [n for n in names if n not in fixed]
    nc = df[df["bond"].astype(float) == 0.0]
    above = nc["phi"].to_numpy(float) > ref.phi_c
    sel = nc[above & (_shares_of(nc, ref, above, "quasistatic") >= min_share)]
    n_phi = _n_phi(sel)
    _require_points("quasistatic", vary, len(sel), len(vary) + 1, n_phi, 2, needs)
    phi = sel["phi"].to_numpy(float)
    model = QuasistaticModel()
    start = model.guess(None, phi=phi, phi_c=ref.phi_c, eps=ref.eps, alpha_qs=ref.alpha_qs)
    res, y, w = _fit_log_p("quasistatic", sel, ref, vary, model, start, blend, {"phi": phi},
                           rel_floor, needs)
    checks: dict[str, Any] = {}
    if n_phi >= 3 and len(sel) >= 4:
        checks["phi_c_free"] = _phi_c_free_check(
            model, {"phi_c": ref.phi_c, "eps": float(res.params["eps"].value),
                    "alpha_qs": float(res.params["alpha_qs"].value)},
            {"phi_c": (0.4, phi.min() - 1e-4)}, y, w, phi=phi)
    return _step_from_lmfit(
        "quasistatic", res, vary, list(sel.index),
        _sel_text("Bo* = 0, phi > phi_c and quasistatic share >= {min_share}", min_share)
        + _blend_note(blend), checks)


def fit_cohesive(df, ref: ParameterSet, *, min_share: float = 0.8, rel_floor: float = 0.02,
                 blend: bool = True, fixed: Sequence[str] = ()) -> StepFit:
    """Step 3: phi_a and alpha_coh,1 from cohesive-regime points, Eq. (11), phi_c fixed.

    The points are the cohesive ones below phi_c whose Eq. (11) share is at least
    ``min_share``.  The pure-term fit with phi_c free is stored in ``checks["phi_c_free"]``.
    Parameters as in :func:`fit_inertial`.

    Examples
    --------
    >>> import numpy as np, pandas as pd, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import fit_cohesive
    >>> ps = cr.parameter_set("hookean-vdw", 0.1)
    >>> phi, bo = np.meshgrid([0.50, 0.52, 0.54, 0.56], [1e-4, 1e-3])
    >>> df = pd.DataFrame({"phi": phi.ravel(), "gamma_hat": 1e-6, "bond": bo.ravel()})
    >>> df["pressure"] = cr.pressure(df["phi"], df["gamma_hat"], df["bond"], ps)
    >>> st = fit_cohesive(df, ps)
    >>> round(st.values["phi_a"], 3), round(st.values["alpha_coh1"], 3)
    (0.45, 0.15)
    """
    needs = ("cohesive (Bo* > 0) homogeneous DEM runs below phi_c at several phi (e.g. "
             "0.50-0.60) and gamma_hat well below alpha_4 sqrt(Bo*), the rate-independent "
             "cohesive regime (Fig. 9)")
    names = ("phi_a", "alpha_coh1")
    vary = [n for n in names if n not in fixed]
    co = df[df["bond"].astype(float) > 0.0]
    below = co["phi"].to_numpy(float) < ref.phi_c
    sel = co[below & (_shares_of(co, ref, below, "cohesive_1") >= min_share)]
    n_phi = _n_phi(sel)
    _require_points("cohesive", vary, len(sel), len(vary) + 1, n_phi, 3, needs)
    phi = sel["phi"].to_numpy(float)
    bo = sel["bond"].to_numpy(float)
    model = CohesiveModel()
    start = model.guess(None, phi=phi, bond=bo, phi_c=ref.phi_c, phi_a=ref.phi_a,
                        alpha_coh1=ref.alpha_coh1)
    res, y, w = _fit_log_p("cohesive", sel, ref, vary, model, start, blend,
                           {"phi": phi, "bond": bo}, rel_floor, needs)
    checks: dict[str, Any] = {}
    if n_phi >= 4:
        checks["phi_c_free"] = _phi_c_free_check(
            model, {"phi_c": ref.phi_c, "phi_a": float(res.params["phi_a"].value),
                    "alpha_coh1": float(res.params["alpha_coh1"].value)},
            {"phi_c": (phi.max() + 1e-4, cl.PHI_MAX), "phi_a": (0.0, phi.min() - 1e-3)},
            y, w, phi=phi, bond=bo)
    return _step_from_lmfit(
        "cohesive", res, vary, list(sel.index),
        _sel_text("Bo* > 0, phi < phi_c and cohesive (Eq. 11) share >= {min_share}", min_share)
        + _blend_note(blend), checks)


def fit_critical(df, ref: ParameterSet, *, phi_c_tol: float = 0.005, rel_floor: float = 0.02,
                 fixed: Sequence[str] = ()) -> StepFit:
    """Step 4: alpha_int and alpha_coh,2 from points at phi ~ phi_c (Fig. 10), Eqs. (8), (12).

    The blended pressure of Eq. (10) is fitted (log p) with all other constants fixed at ``ref``;
    at phi = phi_c it is p_int + p_coh,2, and the blend takes care of a small offset of the
    simulated phi from the fitted phi_c.  alpha_coh,2 is fitted when the selection holds at least
    two cohesive points on the rate-independent plateau gamma_hat <= alpha_4 sqrt(Bo*).

    Examples
    --------
    >>> import numpy as np, pandas as pd, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import fit_critical
    >>> ps = cr.parameter_set("hookean-vdw", 0.1)
    >>> g, bo = np.meshgrid(np.logspace(-5, -1, 5), [0.0, 1e-3, 1e-2])
    >>> df = pd.DataFrame({"phi": ps.phi_c, "gamma_hat": g.ravel(), "bond": bo.ravel()})
    >>> df["pressure"] = cr.pressure(df["phi"], df["gamma_hat"], df["bond"], ps)
    >>> st = fit_critical(df, ps)
    >>> bool(abs(st.values["alpha_coh2"] / ps.alpha_coh2 - 1) < 1e-4)
    True
    """
    needs_int = ("DEM runs at phi = phi_c (within phi_c_tol) over gamma_hat 1e-4..1e-1, "
                 "noncohesive or above the cohesive plateau (gamma_hat >> alpha_4 sqrt(Bo*))")
    needs_coh = ("cohesive DEM runs at phi = phi_c with gamma_hat <= alpha_4 sqrt(Bo*) (the "
                 "rate-independent plateau of Fig. 10) at two or more Bo*")
    a4 = ref.alpha_4 if ref.alpha_4 is not None else 0.1
    near = df[np.abs(df["phi"].to_numpy(float) - ref.phi_c) <= phi_c_tol]
    bo = near["bond"].to_numpy(float)
    g = near["gamma_hat"].to_numpy(float)
    plateau = (bo > 0) & (g <= a4 * np.sqrt(bo))
    int_pts = (bo == 0) | (g >= a4 * np.sqrt(np.maximum(bo, 0.0)))
    vary = []
    if "alpha_int" not in fixed:
        vary.append("alpha_int")
        _require_points("critical", ["alpha_int"], int(int_pts.sum()), 3, None, 0, needs_int)
    fit_coh2 = "alpha_coh2" not in fixed and bool((bo > 0).any())
    if fit_coh2:
        _require_points("critical", ["alpha_coh2"], int(plateau.sum()), 2, None, 0, needs_coh)
        vary.append("alpha_coh2")
    if not vary:
        raise CalibrationError("critical step: nothing to fit (alpha_int and alpha_coh2 fixed)")
    if ref.alpha_inert is None:
        raise CalibrationError("alpha_int, alpha_coh2 (critical step): alpha_inert is needed "
                               "as a fixed value; run the inertial step first")
    start: dict[str, float] = {}
    if ref.alpha_coh2 is None and plateau.any():
        # start from the plateau: p ~ alpha_coh2 Bo^(eps/(eps+chi))
        m = cl.cohesive_exponent(ref.eps, ref.chi)
        start["alpha_coh2"] = float(np.median(near["pressure"].to_numpy(float)[plateau]
                                              / bo[plateau] ** m))
    model = BlendedPressureModel()
    y = np.log(near["pressure"].to_numpy(float))
    params = _params(model, model.guess(y, params=ref, **start), vary)
    res = model.fit(y, params, phi=near["phi"].to_numpy(float), gamma_hat=g, bond=bo,
                    weights=1.0 / log_pressure_sigma(near, rel_floor), scale_covar=True)
    _check_fit("critical", res, vary, needs_coh if fit_coh2 else needs_int)
    return _step_from_lmfit(
        "critical", res, vary, list(near.index),
        f"|phi - phi_c| <= {phi_c_tol:g} (all Bo*); alpha_coh2 needs >= 2 cohesive points with "
        f"gamma_hat <= alpha_4 sqrt(Bo*), alpha_int >= 3 points with Bo* = 0 or gamma_hat >= "
        f"alpha_4 sqrt(Bo*); fitted through the blend of Eq. (10), other constants held")


def _eta_sigma(df, abs_floor: float) -> np.ndarray:
    e = df["stress_ratio_err"].to_numpy(float) if "stress_ratio_err" in df else \
        np.zeros(len(df))
    e = np.where(np.isfinite(e), e, 0.0)
    return np.sqrt(e ** 2 + abs_floor ** 2)


def _inertial_number(df) -> np.ndarray:
    if "inertial_number" in df:
        i = df["inertial_number"].to_numpy(float)
        if np.all(np.isfinite(i)):
            return i
    return df["gamma_hat"].to_numpy(float) / np.sqrt(df["pressure"].to_numpy(float))


#: Default varied stress-ratio constants (Eqs. 14-15); the rest are held at the base values.
STRESS_VARY = ("eta_s", "alpha_1", "I_0", "alpha_2")


def fit_stress_ratio(df, ref: ParameterSet, *, vary: Sequence[str] = STRESS_VARY,
                     abs_floor: float = 0.005) -> StepFit:
    """Step 5: constants of eta* = eta_hard(I) - eta_soft(gamma_hat), Eqs. (13)-(15).

    Fitted to the measured stress ratio of noncohesive points against the measured inertial
    number I = gamma_hat / sqrt(p) (Fig. 12).  ``vary`` chooses the fitted constants; the others
    are held at ``ref``.  Weights: 1/sigma_eta floored at ``abs_floor``.

    Examples
    --------
    >>> import numpy as np, pandas as pd, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import fit_stress_ratio
    >>> ps = cr.parameter_set("hookean-vdw", 0.1)
    >>> phi, g = np.meshgrid([0.55, 0.58, 0.60, 0.62], np.logspace(-5, -1, 5))
    >>> df = pd.DataFrame({"phi": phi.ravel(), "gamma_hat": g.ravel(), "bond": 0.0})
    >>> df["pressure"] = cr.pressure(df["phi"], df["gamma_hat"], 0.0, ps)
    >>> df["stress_ratio"] = cr.stress_ratio(df["phi"], df["gamma_hat"], 0.0, ps)
    >>> st = fit_stress_ratio(df, ps)
    >>> bool(abs(st.values["eta_s"] - ps.eta_s) < 1e-4)
    True
    """
    needs = ("noncohesive homogeneous DEM runs across the three regimes: I from ~1e-3 to ~0.3 "
             "(low and high gamma_hat below phi_c) and gamma_hat up to ~0.1 (softness, Eq. 15)")
    vary = list(vary)
    nc = df[(df["bond"].astype(float) == 0.0)]
    if "stress_ratio" not in nc:
        raise ValueError("dataset has no stress_ratio column")
    nc = nc[np.isfinite(nc["stress_ratio"].to_numpy(float))]
    _require_points("stress", vary, len(nc), len(vary) + 2, None, 0, needs)
    model = EtaStarModel()
    y = nc["stress_ratio"].to_numpy(float)
    params = _params(model, model.guess(y, params=ref), vary)
    res = model.fit(y, params, inertial=_inertial_number(nc),
                    gamma_hat=nc["gamma_hat"].to_numpy(float),
                    weights=1.0 / _eta_sigma(nc, abs_floor), scale_covar=True)
    _check_fit("stress", res, vary, needs)
    return _step_from_lmfit("stress", res, vary, list(nc.index),
                            "all good noncohesive points (Bo* = 0), all regimes (Fig. 12)")


def fit_stress_ratio_cohesive(df, ref: ParameterSet, *, vary: Sequence[str] = ("alpha_3",
                                                                                "alpha_4"),
                              abs_floor: float = 0.005) -> StepFit:
    """Step 6: alpha_3 and alpha_4 of the cohesive stress ratio, Eq. (19).

    eta* is evaluated with ``ref`` (the result of step 5) at the measured I and gamma_hat;
    p is the measured pressure.  alpha_4 needs cohesive points on both sides of
    gamma_hat ~ alpha_4 sqrt(Bo*).

    Examples
    --------
    >>> import numpy as np, pandas as pd, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import fit_stress_ratio_cohesive
    >>> ps = cr.parameter_set("hookean-vdw", 0.1)
    >>> phi, g = np.meshgrid([0.55, 0.58, 0.60], np.logspace(-5, -1, 6))
    >>> df = pd.DataFrame({"phi": phi.ravel(), "gamma_hat": g.ravel(), "bond": 1e-3})
    >>> df["pressure"] = cr.pressure(df["phi"], df["gamma_hat"], df["bond"], ps)
    >>> df["stress_ratio"] = cr.stress_ratio(df["phi"], df["gamma_hat"], df["bond"], ps)
    >>> st = fit_stress_ratio_cohesive(df, ps)
    >>> round(st.values["alpha_3"], 3), round(st.values["alpha_4"], 3)
    (0.23, 0.1)
    """
    needs = ("cohesive homogeneous DEM runs in the cohesive and quasistatic regimes (gamma_hat "
             "<< alpha_4 sqrt(Bo*)) for alpha_3, and across gamma_hat ~ alpha_4 sqrt(Bo*) for "
             "alpha_4")
    vary = list(vary)
    co = df[(df["bond"].astype(float) > 0.0)]
    co = co[np.isfinite(co["stress_ratio"].to_numpy(float))] if "stress_ratio" in co else co
    _require_points("stress_cohesive", vary, len(co), len(vary) + 2, None, 0, needs)
    if "alpha_4" in vary:
        a4 = ref.alpha_4 if ref.alpha_4 is not None else 0.1
        x = co["gamma_hat"].to_numpy(float) / (a4 * np.sqrt(co["bond"].to_numpy(float)))
        n_tr = int(((x >= 0.1) & (x <= 10.0)).sum())
        _require_points("stress_cohesive", ["alpha_4"], n_tr, 3, None, 0,
                        "cohesive runs in the transition 0.1 <= gamma_hat / (alpha_4 sqrt(Bo*)) "
                        f"<= 10 (alpha_4 = {a4:g} of the reference)")
    inert = _inertial_number(co)
    g = co["gamma_hat"].to_numpy(float)
    eta_s, a1, i0, b1, a2, g0, b2 = ref.require("eta_s", "alpha_1", "I_0", "beta_1", "alpha_2",
                                                "gamma_hat_0", "beta_2")
    eta_star = cl.eta_hard(inert, eta_s, a1, i0, b1) - cl.eta_soft(g, a2, g0, b2)
    model = EtaCohesiveModel()
    y = co["stress_ratio"].to_numpy(float)
    params = _params(model, model.guess(y, params=ref), vary)
    res = model.fit(y, params, eta_star=eta_star, phi=co["phi"].to_numpy(float), gamma_hat=g,
                    bond=co["bond"].to_numpy(float), p=co["pressure"].to_numpy(float),
                    weights=1.0 / _eta_sigma(co, abs_floor), scale_covar=True)
    _check_fit("stress_cohesive", res, vary, needs)
    return _step_from_lmfit("stress_cohesive", res, vary, list(co.index),
                            "all good cohesive points (Bo* > 0), all regimes")


class Step(NamedTuple):
    """One entry of :data:`STEP_TABLE`: what the step fits (``label``, with its equations), its
    fit function, and the options of :func:`~cohesive_rheology.calibration.calibrate` it takes
    (calibrate's name -> the function's keyword)."""

    label: str
    fit: Callable[..., StepFit]
    options: Mapping[str, str]


_PRESSURE_OPTIONS = {"min_share": "min_share", "rel_floor": "rel_floor", "blend": "blend",
                     "fixed": "fixed"}

#: The steps of :func:`~cohesive_rheology.calibration.calibrate`, in the order of Appendix B.
STEP_TABLE: dict[str, Step] = {
    "inertial": Step("Appendix B step 1, Eq. (9) inertial fit", fit_inertial,
                     _PRESSURE_OPTIONS),
    "quasistatic": Step("Appendix B step 2, Eq. (7) quasistatic fit", fit_quasistatic,
                        _PRESSURE_OPTIONS),
    "cohesive": Step("Appendix B step 3, Eq. (11) cohesive fit", fit_cohesive,
                     _PRESSURE_OPTIONS),
    "critical": Step("step 4, Eqs. (8)+(12) at phi_c (Fig. 10)", fit_critical,
                     {"phi_c_tol": "phi_c_tol", "rel_floor": "rel_floor", "fixed": "fixed"}),
    "stress": Step("step 5, Eqs. (13)-(15) stress-ratio fit", fit_stress_ratio,
                   {"stress_vary": "vary"}),
    "stress_cohesive": Step("step 6, Eq. (19) cohesive stress-ratio fit",
                            fit_stress_ratio_cohesive, {}),
}

#: The step names, in the order of Appendix B.
STEPS: tuple[str, ...] = tuple(STEP_TABLE)
