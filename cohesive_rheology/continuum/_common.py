"""Scales, errors and small helpers shared by the continuum solvers."""

from __future__ import annotations

from ..provenance import code_version
from ..units import Scales, scales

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
