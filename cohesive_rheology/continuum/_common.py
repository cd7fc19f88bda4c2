"""Scales, errors and small helpers shared by the continuum solvers."""

from __future__ import annotations

import math

import numpy as np

from ..provenance import code_version
from ..units import Scales, scales

__all__ = ["ConvergenceError", "NoSteadyStateError", "DomainError", "Scales", "scales",
           "code_version", "number", "check_integer"]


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


class DomainError(ValueError):
    """The state the solver reached leaves the closure's domain somewhere (a rate beyond the
    edge of the monotone branch of Eq. 10, a volume fraction at phi_a or PHI_MAX): no result is
    returned. The message names the bound and the input to change."""


def number(name: str, value, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = True, hi_open: bool = False, unit: str = "",
           allow_none: bool = False) -> float | None:
    """``value`` as a float after checking it is a real number (not a bool) in the range.

    Parameters
    ----------
    name : str
        Argument name quoted in the error.
    value : object
        Candidate.
    lo, hi : float or None
        Bounds (None: unbounded on that side).
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    unit : str
        Unit quoted in the error.
    allow_none : bool
        Accept None (returned as None).

    Raises
    ------
    TypeError
        Not a real number (bools and strings included), naming ``name``.
    ValueError
        Outside the range or not finite, naming ``name`` and the range.
    """
    if value is None and allow_none:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                    np.floating)):
        raise TypeError(f"{name} must be a real number{' in ' + unit if unit else ''}"
                        f"{' or None' if allow_none else ''}, got {type(value).__name__} "
                        f"{value!r}")
    v = float(value)
    left = "-inf" if lo is None else f"{lo:g}"
    right = "inf" if hi is None else f"{hi:g}"
    rng = f"{'(' if lo_open or lo is None else '['}{left}, {right}{')' if hi_open or hi is None else ']'}"
    bad = not math.isfinite(v)
    if lo is not None:
        bad |= v <= lo if lo_open else v < lo
    if hi is not None:
        bad |= v >= hi if hi_open else v > hi
    if bad:
        raise ValueError(f"{name} must be a finite number in {rng}{' ' + unit if unit else ''}, "
                         f"got {value!r}")
    return v


def check_integer(name: str, value, minimum: int, maximum: int | None = None) -> int:
    """``value`` as an int >= ``minimum`` (and <= ``maximum``); bools and floats refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    n = int(value)
    if n < minimum or (maximum is not None and n > maximum):
        top = f" and <= {maximum}" if maximum is not None else ""
        raise ValueError(f"{name} must be an integer >= {minimum}{top}, got {value!r}")
    return n
