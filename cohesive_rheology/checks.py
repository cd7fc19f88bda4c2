"""Input checks shared by the package: a real number, an integer, a positive quantity.

Each returns the value as a Python scalar or raises :class:`ValueError` with a message that
names the input and its valid range, so that the callers (``Scene``, sweeps, unit
conversions) report bad input the same way.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["check_real", "check_int", "check_positive"]


def check_real(name: str, value: Any) -> float:
    """``value`` as a finite Python float (numpy real scalars accepted, bools refused).

    Parameters
    ----------
    name : str
        The input's name, used in the error message.
    value : int, float or numpy real scalar

    Returns
    -------
    float
        ``value``, converted.

    Raises
    ------
    ValueError
        ``value`` is not a real number, or not finite.

    Examples
    --------
    >>> check_real("phi", np.float32(0.5))
    0.5
    >>> check_real("phi", "0.5")
    Traceback (most recent call last):
    ...
    ValueError: phi must be a real number, got '0.5'
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        if not (isinstance(value, np.generic) and np.isrealobj(value) and value.ndim == 0):
            raise ValueError(f"{name} must be a real number, got {value!r}")
        value = float(value)
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def check_int(name: str, value: Any, what: str) -> int:
    """``value`` as a Python int (numpy integers accepted, bools refused).

    Parameters
    ----------
    name : str
        The input's name, used in the error message.
    value : int or numpy integer
    what : str
        What ``name`` must be, for the message "``name`` must be ``what``".

    Returns
    -------
    int

    Raises
    ------
    ValueError
        ``value`` is not an integer.

    Examples
    --------
    >>> check_int("seed", np.int64(3), "a non-negative integer")
    3
    >>> check_int("seed", 1.5, "a non-negative integer")
    Traceback (most recent call last):
    ...
    ValueError: seed must be a non-negative integer, got 1.5
    """
    if isinstance(value, bool) or not isinstance(value, int):
        if not isinstance(value, np.integer):
            raise ValueError(f"{name} must be {what}, got {value!r}")
        value = int(value)
    return value


def check_positive(name: str, value: Any, unit: str) -> float:
    """``value`` as a positive finite Python float.

    Parameters
    ----------
    name : str
        Named in the error message.
    value : float-like
        In the unit ``unit``.
    unit : str
        Unit of ``value``, for the message.

    Returns
    -------
    float
        ``value`` (in ``unit``), > 0.

    Raises
    ------
    ValueError
        ``value`` is not > 0 and finite.

    Examples
    --------
    >>> check_positive("diameter", 1e-3, "m")
    0.001
    >>> check_positive("diameter", 0.0, "m")
    Traceback (most recent call last):
    ...
    ValueError: diameter must be a positive finite number in m, got 0.0
    """
    v = float(value)
    if not (v > 0.0 and math.isfinite(v)):
        raise ValueError(f"{name} must be a positive finite number in {unit}, got {value!r}")
    return v
