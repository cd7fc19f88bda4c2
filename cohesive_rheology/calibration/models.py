r"""lmfit models of the pressure and stress-ratio equations, wrapping the closure functions.

Each model is an :class:`lmfit.Model` subclass in the style of lmfit's built-in models
(:class:`lmfit.models.GaussianModel`): the function it wraps is a closure of
:mod:`cohesive_rheology.closures` (state variables first, constants after, so lmfit reads the
parameter names from the signature), the admissible range of every constant is a parameter
hint (:meth:`lmfit.Model.set_param_hint`), and :meth:`guess` makes starting values from the
data.  Pressures are modelled as log p: the data span decades, and the log weights them evenly.

The bounds a calibration step derives from its selected points (phi_c above the largest phi of
the inertial points, phi_a below the smallest phi of the cohesive points) are set by
:meth:`guess`; the static ranges are the hints.
"""

from __future__ import annotations

import functools
from typing import Callable

import numpy as np

from .. import closures as cl
from ..parameters import ParameterSet

try:
    import lmfit
except ImportError as exc:  # pragma: no cover - environment
    raise ImportError("calibration needs lmfit: pip install 'cohesive-rheology[calibration]'"
                      ) from exc

__all__ = [
    "PRESSURE_CONSTANTS",
    "inertial_prefactor",
    "InertialModel",
    "QuasistaticModel",
    "CohesiveModel",
    "BlendedPressureModel",
    "EtaStarModel",
    "EtaCohesiveModel",
    "inertial_model",
    "quasistatic_model",
    "cohesive_model",
    "blended_model",
    "eta_star_model",
    "eta_cohesive_model",
    "blended_log_pressure",
]

#: The nine constants of the blended pressure, Eq. (10), in the order of its arguments.
PRESSURE_CONSTANTS = ("phi_c", "chi", "eps", "alpha_qs", "alpha_int", "alpha_inert", "phi_a",
                      "alpha_coh1", "alpha_coh2")

#: log p where p is zero, negative or not finite: keeps Levenberg-Marquardt away from the
#: invalid region instead of failing on NaN.
_LOG_FLOOR = -700.0

#: Admissible range of each constant (the parameter hints; a prefactor is kept off zero where
#: its log would diverge, alpha_coh2 may be 0: the term is then off).
_RANGE = {
    "phi_c": (-np.inf, cl.PHI_MAX), "chi": (0.1, 10.0), "eps": (0.05, 5.0),
    "alpha_qs": (1e-12, 1e6), "alpha_int": (1e-12, 1e6), "alpha_inert": (1e-12, 1e6),
    "phi_a": (0.0, np.inf), "alpha_coh1": (1e-12, 1e6), "alpha_coh2": (0.0, 1e6),
    "eta_s": (0.0, 2.0), "alpha_1": (0.0, 5.0), "I_0": (1e-4, 10.0), "beta_1": (0.1, 5.0),
    "alpha_2": (0.0, 2.0), "gamma_hat_0": (1e-5, 10.0), "beta_2": (0.1, 5.0),
    "alpha_3": (0.0, 100.0), "alpha_4": (1e-4, 1e3),
}


def _log_of(func: Callable) -> Callable:
    """log(func(...)) with func's signature (lmfit reads parameter names through __wrapped__)."""

    @functools.wraps(func)
    def logf(*args, **kwargs):
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            out = np.log(func(*args, **kwargs))
        return np.where(np.isfinite(out), out, _LOG_FLOOR)

    logf.__name__ = "log_" + func.__name__
    return logf


def _hint_ranges(model: lmfit.Model, skip: tuple[str, ...] = ()) -> None:
    for name in model.param_names:
        if name in _RANGE and name not in skip:
            lo, hi = _RANGE[name]
            model.set_param_hint(name, min=lo, max=hi)


def _update(params: lmfit.Parameters, **values) -> lmfit.Parameters:
    """Set the given starting values, as lmfit's ``update_param_vals``; a value given as None
    (a constant the parameter set lacks) becomes NaN, so that a fit refuses it."""
    for name, v in values.items():
        params[name].set(value=np.nan if v is None else float(v))
    return params


def inertial_prefactor(p, phi, gamma_hat, phi_c: float, chi: float) -> float:
    r"""Median of p |phi_c - phi|^chi / gamma_hat^2: alpha_inert of Eq. (9) from data points.

    Examples
    --------
    >>> from cohesive_rheology.calibration.models import inertial_prefactor
    >>> from cohesive_rheology.closures import p_inertial
    >>> round(inertial_prefactor(p_inertial(0.58, 1e-3, 0.614, 2.08, 0.05), 0.58, 1e-3,
    ...                          0.614, 2.08), 12)
    0.05
    """
    phi = np.asarray(phi, dtype=float)
    g = np.asarray(gamma_hat, dtype=float)
    return float(np.median(np.asarray(p, dtype=float) * np.abs(phi_c - phi) ** chi / g ** 2))


class InertialModel(lmfit.Model):
    r"""log p_inert, Eq. (9), wrapping :func:`~cohesive_rheology.closures.p_inertial`.

    Independent variables ``phi``, ``gamma_hat``; parameters ``phi_c``, ``chi``,
    ``alpha_inert``.  Appendix B fits p_inert / gamma_hat^2 against phi; the log of p at known
    gamma_hat is the same fit with the decades weighted evenly.

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.calibration import InertialModel
    >>> from cohesive_rheology.closures import p_inertial
    >>> phi = np.array([0.55, 0.57, 0.59, 0.60]); g = np.full(4, 1e-3)
    >>> y = np.log(p_inertial(phi, g, 0.614, 2.08, 0.05))
    >>> m = InertialModel()
    >>> fit = m.fit(y, m.guess(y, phi=phi, gamma_hat=g, phi_c=0.62, chi=2.0), phi=phi,
    ...             gamma_hat=g)
    >>> round(fit.params["phi_c"].value, 3), round(fit.params["alpha_inert"].value, 3)
    (0.614, 0.05)
    """

    def __init__(self, **kwargs):
        kwargs.setdefault("independent_vars", ["phi", "gamma_hat"])
        super().__init__(_log_of(cl.p_inertial), **kwargs)
        _hint_ranges(self)

    def guess(self, data, phi, gamma_hat, *, phi_c: float, chi: float,
              alpha_inert: float | None = None, **kwargs) -> lmfit.Parameters:
        """Starting values from log p ``data`` at ``phi``, ``gamma_hat`` (all below phi_c).

        phi_c starts at least 0.002 above the largest phi and is bounded below just above it
        (Eq. 9 diverges at phi_c); a missing ``alpha_inert`` starts at the median of
        p |phi_c - phi|^chi / gamma_hat^2.
        """
        phi = np.asarray(phi, dtype=float)
        g = np.asarray(gamma_hat, dtype=float)
        if alpha_inert is None:
            alpha_inert = inertial_prefactor(np.exp(np.asarray(data, dtype=float)), phi, g,
                                             phi_c, chi)
        params = self.make_params()
        params["phi_c"].set(min=float(phi.max()) + 1e-4)
        return _update(params, phi_c=max(phi_c, float(phi.max()) + 2e-3), chi=chi,
                       alpha_inert=alpha_inert, **kwargs)


class QuasistaticModel(lmfit.Model):
    r"""log p_QS, Eq. (7), wrapping :func:`~cohesive_rheology.closures.p_quasistatic`.

    Independent variable ``phi``; parameters ``phi_c``, ``eps``, ``alpha_qs``.

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.calibration import QuasistaticModel
    >>> phi = np.array([0.62, 0.63, 0.64])
    >>> y = np.log(0.36 * (phi - 0.614))
    >>> m = QuasistaticModel()
    >>> p = m.guess(y, phi=phi, phi_c=0.614); p["phi_c"].vary = False
    >>> fit = m.fit(y, p, phi=phi)
    >>> round(fit.params["eps"].value, 4), round(fit.params["alpha_qs"].value, 4)
    (1.0, 0.36)
    """

    def __init__(self, **kwargs):
        kwargs.setdefault("independent_vars", ["phi"])
        super().__init__(_log_of(cl.p_quasistatic), **kwargs)
        _hint_ranges(self)

    def guess(self, data, phi, *, phi_c: float, eps: float | None = None,
              **kwargs) -> lmfit.Parameters:
        """Starting values: a given eps (default from the log-log slope of p against
        phi - phi_c), alpha_QS from the mean of log p - eps log(phi - phi_c)."""
        alpha_qs = kwargs.pop("alpha_qs", None)
        if eps is None or alpha_qs is None:
            x = np.log(np.asarray(phi, dtype=float) - phi_c)
            y = np.asarray(data, dtype=float)
            if eps is None:
                eps = float(np.polyfit(x, y, 1)[0]) if np.unique(x).size > 1 else 1.0
            if alpha_qs is None:
                alpha_qs = float(np.exp(np.mean(y - eps * x)))
        return _update(self.make_params(), phi_c=phi_c, eps=eps, alpha_qs=alpha_qs, **kwargs)


class CohesiveModel(lmfit.Model):
    r"""log p_coh,1, Eq. (11), wrapping :func:`~cohesive_rheology.closures.p_cohesive_1`.

    Independent variables ``phi``, ``bond``; parameters ``phi_c``, ``phi_a``, ``alpha_coh1``.

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.calibration import CohesiveModel
    >>> from cohesive_rheology.closures import p_cohesive_1
    >>> phi = np.array([0.50, 0.53, 0.56, 0.59]); bo = np.full(4, 1e-3)
    >>> y = np.log(p_cohesive_1(phi, bo, 0.614, 0.45, 0.15))
    >>> m = CohesiveModel()
    >>> p = m.guess(y, phi=phi, bond=bo, phi_c=0.614); p["phi_c"].vary = False
    >>> fit = m.fit(y, p, phi=phi, bond=bo)
    >>> round(fit.params["phi_a"].value, 3), round(fit.params["alpha_coh1"].value, 3)
    (0.45, 0.15)
    """

    def __init__(self, **kwargs):
        kwargs.setdefault("independent_vars", ["phi", "bond"])
        super().__init__(_log_of(cl.p_cohesive_1), **kwargs)
        _hint_ranges(self)

    def guess(self, data, phi, bond, *, phi_c: float, phi_a: float | None = None,
              alpha_coh1: float | None = None, **kwargs) -> lmfit.Parameters:
        """Starting values: phi_a a given value below the smallest phi, else 0.05 below it
        (bounded above 0.001 below it: Eq. 11 vanishes at phi_a); alpha_coh1 a given value,
        else 0.1."""
        phi_min = float(np.min(phi))
        if phi_a is None or not phi_a < phi_min - 1e-3:
            phi_a = phi_min - 0.05
        params = self.make_params()
        params["phi_a"].set(max=phi_min - 1e-3)
        return _update(params, phi_c=phi_c, phi_a=phi_a,
                       alpha_coh1=alpha_coh1 if alpha_coh1 else 0.1, **kwargs)


def blended_log_pressure(phi, gamma_hat, bond, phi_c, chi, eps, alpha_qs, alpha_int, alpha_inert,
                         phi_a, alpha_coh1, alpha_coh2):
    """log of the blended pressure, Eq. (10), with every constant an explicit argument.

    Evaluates :func:`cohesive_rheology.closures.pressure`; where p is not positive and finite
    it returns -700 (keeps the fit away from the invalid region).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import blended_log_pressure
    >>> ps = cr.parameter_set("hookean-vdw", 0.1)
    >>> c = {n: getattr(ps, n) for n in ("phi_c", "chi", "eps", "alpha_qs", "alpha_int",
    ...                                  "alpha_inert", "phi_a", "alpha_coh1", "alpha_coh2")}
    >>> bool(abs(blended_log_pressure(0.58, 1e-3, 1e-4, **c)
    ...          - np.log(cr.pressure(0.58, 1e-3, 1e-4, ps))) < 1e-12)
    True
    """
    ps = ParameterSet(name="fit", mu=0.0, phi_c=phi_c, chi=chi, eps=eps, alpha_qs=alpha_qs,
                      alpha_int=alpha_int, alpha_inert=alpha_inert, phi_a=phi_a,
                      alpha_coh1=alpha_coh1, alpha_coh2=alpha_coh2)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = np.log(cl.pressure(phi, gamma_hat, bond, ps, check=False))
    return np.where(np.isfinite(out), out, _LOG_FLOOR)


class BlendedPressureModel(lmfit.Model):
    r"""log p of the blend, Eq. (10), wrapping :func:`~cohesive_rheology.closures.pressure`.

    Independent variables ``phi``, ``gamma_hat``, ``bond``; the nine pressure constants
    (:data:`PRESSURE_CONSTANTS`) are parameters, and a calibration step fixes all but its own.
    At phi = phi_c Eq. (10) is p_int + p_coh,2 = Eq. (8) + Eq. (12).  The hint of alpha_coh1
    allows 0 (the term switched off while it is not known yet).

    Examples
    --------
    >>> import numpy as np, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import BlendedPressureModel
    >>> ps = cr.parameter_set("hookean-vdw", 0.1)
    >>> g = np.logspace(-4, -1, 6); phi = np.full(6, ps.phi_c); bo = np.zeros(6)
    >>> y = np.log(cr.pressure(phi, g, bo, ps))
    >>> m = BlendedPressureModel()
    >>> p = m.guess(y, phi=phi, gamma_hat=g, bond=bo, params=ps)
    >>> for n in p: p[n].vary = (n == "alpha_int")
    >>> p["alpha_int"].value = 1.0
    >>> fit = m.fit(y, p, phi=phi, gamma_hat=g, bond=bo)
    >>> bool(abs(fit.params["alpha_int"].value / ps.alpha_int - 1) < 1e-6)
    True
    """

    def __init__(self, **kwargs):
        kwargs.setdefault("independent_vars", ["phi", "gamma_hat", "bond"])
        super().__init__(blended_log_pressure, **kwargs)
        _hint_ranges(self, skip=("alpha_coh1",))
        self.set_param_hint("alpha_coh1", min=0.0, max=_RANGE["alpha_coh1"][1])

    def guess(self, data, phi=None, gamma_hat=None, bond=None, *, params: ParameterSet,
              **kwargs) -> lmfit.Parameters:
        """Starting values: the constants of ``params``, then ``kwargs``.

        Constants ``params`` lacks are filled with values that switch their term off or keep
        it harmless (alpha_coh2 = alpha_coh1 = 0, phi_a = 0.45, alpha_inert = 1): they do not
        enter Bo* = 0 points, and a later calibration pass replaces them by fitted values.
        """
        v = {n: getattr(params, n) for n in PRESSURE_CONSTANTS}
        v.update({k: val for k, val in kwargs.items() if val is not None})
        for n, f in (("alpha_coh2", 0.0), ("alpha_coh1", 0.0), ("phi_a", 0.45),
                     ("alpha_inert", 1.0)):
            if v.get(n) is None:
                v[n] = f
        return _update(self.make_params(), **v)


class EtaStarModel(lmfit.CompositeModel):
    r"""eta* = eta_hard(I) - eta_soft(gamma_hat), Eqs. (13)-(15).

    The difference of two Models wrapping :func:`~cohesive_rheology.closures.eta_hard` and
    :func:`~cohesive_rheology.closures.eta_soft`; independent variables ``inertial`` and
    ``gamma_hat``; parameters ``eta_s``, ``alpha_1``, ``I_0``, ``beta_1``, ``alpha_2``,
    ``gamma_hat_0``, ``beta_2``.

    Examples
    --------
    >>> import numpy as np, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import EtaStarModel
    >>> ps = cr.parameter_set("hookean-vdw", 0.1)
    >>> m = EtaStarModel()
    >>> p = m.guess(None, params=ps)
    >>> i, g = np.array([1e-3, 1e-2, 0.1]), np.array([1e-4, 1e-3, 1e-2])
    >>> bool(np.allclose(m.eval(p, inertial=i, gamma_hat=g),
    ...                  cr.eta_noncohesive(i, g, ps)))
    True
    """

    def __init__(self, **kwargs):
        left = lmfit.Model(cl.eta_hard, independent_vars=["inertial"])
        right = lmfit.Model(cl.eta_soft, independent_vars=["gamma_hat"])
        _hint_ranges(left)
        _hint_ranges(right)
        import operator

        super().__init__(left, right, operator.sub, **kwargs)

    def guess(self, data, inertial=None, gamma_hat=None, *, params: ParameterSet,
              **kwargs) -> lmfit.Parameters:
        """Starting values: the constants of ``params`` (e.g. Table I), then ``kwargs``."""
        v = {n: getattr(params, n) for n in self.param_names}
        v.update(kwargs)
        return _update(self.make_params(), **v)


class EtaCohesiveModel(lmfit.Model):
    r"""Cohesive stress ratio, Eq. (19), wrapping :func:`~cohesive_rheology.closures.eta_cohesive`.

    Independent variables ``eta_star``, ``phi``, ``gamma_hat``, ``bond``, ``p``; parameters
    ``alpha_3``, ``alpha_4``.

    Examples
    --------
    >>> import numpy as np, cohesive_rheology as cr
    >>> from cohesive_rheology.calibration import EtaCohesiveModel
    >>> m = EtaCohesiveModel()
    >>> sorted(m.param_names)
    ['alpha_3', 'alpha_4']
    >>> p = m.guess(None, params=cr.parameter_set("hookean-vdw", 0.1))
    >>> float(p["alpha_4"].value), float(p["alpha_4"].min)
    (0.1, 0.0001)
    """

    def __init__(self, **kwargs):
        kwargs.setdefault("independent_vars", ["eta_star", "phi", "gamma_hat", "bond", "p"])
        super().__init__(cl.eta_cohesive, **kwargs)
        _hint_ranges(self)

    def guess(self, data, *, params: ParameterSet, **kwargs) -> lmfit.Parameters:
        """Starting values: alpha_3, alpha_4 of ``params``, then ``kwargs``."""
        v = {"alpha_3": params.alpha_3, "alpha_4": params.alpha_4}
        v.update(kwargs)
        return _update(self.make_params(), **v)


def inertial_model() -> InertialModel:
    """A fresh :class:`InertialModel` (Eq. 9).

    Examples
    --------
    >>> from cohesive_rheology.calibration import inertial_model
    >>> sorted(inertial_model().param_names)
    ['alpha_inert', 'chi', 'phi_c']
    """
    return InertialModel()


def quasistatic_model() -> QuasistaticModel:
    """A fresh :class:`QuasistaticModel` (Eq. 7).

    Examples
    --------
    >>> from cohesive_rheology.calibration import quasistatic_model
    >>> sorted(quasistatic_model().param_names)
    ['alpha_qs', 'eps', 'phi_c']
    """
    return QuasistaticModel()


def cohesive_model() -> CohesiveModel:
    """A fresh :class:`CohesiveModel` (Eq. 11).

    Examples
    --------
    >>> from cohesive_rheology.calibration import cohesive_model
    >>> sorted(cohesive_model().param_names)
    ['alpha_coh1', 'phi_a', 'phi_c']
    """
    return CohesiveModel()


def blended_model() -> BlendedPressureModel:
    """A fresh :class:`BlendedPressureModel` (Eq. 10).

    Examples
    --------
    >>> from cohesive_rheology.calibration import blended_model
    >>> len(blended_model().param_names)
    9
    """
    return BlendedPressureModel()


def eta_star_model() -> EtaStarModel:
    """A fresh :class:`EtaStarModel` (Eqs. 13-15).

    Examples
    --------
    >>> from cohesive_rheology.calibration import eta_star_model
    >>> sorted(str(v) for v in eta_star_model().independent_vars)
    ['gamma_hat', 'inertial']
    """
    return EtaStarModel()


def eta_cohesive_model() -> EtaCohesiveModel:
    """A fresh :class:`EtaCohesiveModel` (Eq. 19).

    Examples
    --------
    >>> from cohesive_rheology.calibration import eta_cohesive_model
    >>> eta_cohesive_model().independent_vars
    ['eta_star', 'phi', 'gamma_hat', 'bond', 'p']
    """
    return EtaCohesiveModel()
