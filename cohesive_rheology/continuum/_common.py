"""Scales, errors and small helpers shared by the continuum solvers."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..parameters import ParameterSet
from ..provenance import code_version

__all__ = ["ConvergenceError", "NoSteadyStateError", "Scales", "scales", "code_version"]


class ConvergenceError(RuntimeError):
    """A continuum solve did not converge (nonlinear sweeps, time step collapse, or no steady
    state within the allowed time). Never returned as a result: raised with what was reached."""


class NoSteadyStateError(ValueError):
    """No steady chute flow exists at this inclination.

    Attributes
    ----------
    reason : {"accelerating", "no_flow"}
        ``"accelerating"``: tan(theta) exceeds the largest stress ratio the closure reaches at some
        depth (within the model's domain), so the layer accelerates without bound there.
        ``"no_flow"``: tan(theta) is below the yield stress ratio eta(p, gamma_hat -> 0) at every
        depth, so the layer stays at rest (the steady state is u = 0, no flow).
    theta_deg : float
        The inclination asked for.
    depth_scaled : float or None
        Where (depth from the free surface / d) the criterion failed first, if known.
    """

    def __init__(self, reason: str, theta_deg: float, message: str,
                 depth_scaled: float | None = None):
        super().__init__(message)
        self.reason = reason
        self.theta_deg = theta_deg
        self.depth_scaled = depth_scaled


@dataclass(frozen=True)
class Scales:
    """SI units of the scaled variables: length d, stress S, rate R, velocity d R."""

    length: float   #: d [m]
    stress: float   #: k (Hertz, Pa) or k/d (Hookean, N/m / m) [Pa]
    rate: float     #: sqrt(k/rho_s)/d (Hertz) or sqrt(k/(rho_s d))/d (Hookean) [1/s]
    density: float  #: rho_s [kg/m^3]

    @property
    def velocity(self) -> float:
        """Velocity unit d * rate [m/s]."""
        return self.length * self.rate

    @property
    def time(self) -> float:
        """Time unit 1/rate [s]."""
        return 1.0 / self.rate


def _positive(name: str, value: float, unit: str) -> float:
    v = float(value)
    if not (v > 0.0 and math.isfinite(v)):
        raise ValueError(f"{name} must be a positive finite number in {unit}, got {value!r}")
    return v


def scales(params: ParameterSet, diameter: float, density: float, stiffness: float) -> Scales:
    """Scaled-unit system for ``params.contact`` (see :mod:`cohesive_rheology.units`)."""
    d = _positive("diameter", diameter, "m")
    rho = _positive("density", density, "kg/m^3")
    hertz = params.contact == "hertz"
    k = _positive("stiffness", stiffness, "Pa (Hertz)" if hertz else "N/m (Hookean)")
    if hertz:
        return Scales(d, k, math.sqrt(k / rho) / d, rho)
    return Scales(d, k / d, math.sqrt(k / (rho * d)) / d, rho)
