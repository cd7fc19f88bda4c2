"""Accepted domain of the closures and the validation of their inputs.

The bounds are module constants; every error message quotes the exact bound its check applies
(``repr`` of the float), names the argument and counts the bad entries.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..parameters import ParameterSet

__all__ = ["PHI_MAX", "PHI_DATA_RANGE", "GAMMA_HAT_MIN", "GAMMA_HAT_MAX", "BOND_MAX",
           "PHI_RANGE_TEXT", "BOND_RANGE_TEXT", "rate_range_text"]

#: Upper bound of admissible volume fractions: the densest sphere packing, pi / sqrt(18)
#: (0.7404804896930609...); phi must be strictly below it.
PHI_MAX = float(np.pi / np.sqrt(18.0))
#: Range of volume fractions covered by the paper's DEM data.
PHI_DATA_RANGE = (0.50, 0.64)
#: Largest accepted scaled shear rate. Above gamma_hat ~ 1 the shear is faster than the contact
#: frequency and the soft-sphere picture fails (the paper's data stop near 0.3); 100 leaves room
#: while keeping every term of the closures far from overflow.
GAMMA_HAT_MAX = 100.0
#: Smallest accepted positive scaled shear rate of the rate-dependent functions (stress ratio,
#: inertial number, derivatives, inverse): below it gamma_hat^2 underflows. They also accept
#: gamma_hat = 0 exactly, where they return the static limit (:mod:`.static`); the pressure
#: accepts every 0 <= gamma_hat <= GAMMA_HAT_MAX. The paper's data start at 3.2e-6.
GAMMA_HAT_MIN = 1e-100
#: Largest accepted Bo*: at Bo* = 1 the cohesive force equals the contact force at an overlap of
#: a whole diameter (the paper's data stop at 5e-5).
BOND_MAX = 1.0

#: Valid range of phi as the error messages state it.
PHI_RANGE_TEXT = (f"0 < phi < {PHI_MAX!r} (pi/sqrt(18), the densest sphere packing); the "
                  f"paper's data cover {PHI_DATA_RANGE[0]} <= phi <= {PHI_DATA_RANGE[1]}")
#: Valid range of Bo* as the error messages state it.
BOND_RANGE_TEXT = (f"0 <= bond <= {BOND_MAX!r} (modified Bond number Bo*; the paper's data "
                   "reach 5e-5)")


def rate_range_text(all_rates: bool) -> str:
    """Valid range of gamma_hat as the messages state it (``all_rates``: the pressure's).

    >>> rate_range_text(True)
    '0 <= gamma_hat <= 100.0 (scaled shear rate)'
    """
    if all_rates:
        return f"0 <= gamma_hat <= {GAMMA_HAT_MAX!r} (scaled shear rate)"
    return (f"gamma_hat == 0 (at rest: the static limit) or {GAMMA_HAT_MIN!r} <= gamma_hat <= "
            f"{GAMMA_HAT_MAX!r} (scaled shear rate)")


def as_f64(x: ArrayLike, name: str) -> np.ndarray:
    """``x`` as a float64 array; TypeError naming ``name`` for bools and non-numbers."""
    if isinstance(x, (bool, np.bool_)):
        raise TypeError(f"{name} must be a real number or an array of them, got the bool {x!r}")
    try:
        a = np.asarray(x)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a real number or an array of them, got "
                        f"{type(x).__name__}: {exc}") from None
    if a.dtype.kind not in "iuf":
        what = "bools" if a.dtype.kind == "b" else f"dtype {a.dtype}"
        raise TypeError(f"{name} must be a real number or an array of them, got {what} "
                        f"({type(x).__name__})")
    return a.astype(np.float64, copy=False)


def check_params(params: object) -> None:
    """TypeError naming ``params`` unless it is a :class:`~cohesive_rheology.ParameterSet`."""
    if not isinstance(params, ParameterSet):
        raise TypeError(f"params must be a ParameterSet (e.g. cohesive_rheology.parameter_set("
                        f"'hertz-vdw', mu=0.1)), got {type(params).__name__}")


def check_range(name: str, a: np.ndarray, bad: np.ndarray, valid: str) -> None:
    """ValueError naming ``name`` if any entry of ``bad`` is set."""
    nbad = int(np.count_nonzero(bad))
    if nbad:
        first = float(a[bad].flat[0] if a.ndim else a.item())
        raise ValueError(
            f"{name}: {nbad} of {a.size} entr{'y' if a.size == 1 else 'ies'} outside the valid "
            f"range {valid} (first bad value: {first!r})")


def bad_rate(g: np.ndarray, all_rates: bool) -> np.ndarray:
    """Mask of rates outside the accepted domain (NaN included)."""
    if all_rates:
        return ~((g >= 0.0) & (g <= GAMMA_HAT_MAX))
    return ~(((g >= GAMMA_HAT_MIN) | (g == 0.0)) & (g <= GAMMA_HAT_MAX))


def check_rate(name: str, g: np.ndarray, all_rates: bool) -> None:
    """Validate shear rates (see :func:`rate_range_text`)."""
    with np.errstate(invalid="ignore"):
        check_range(name, g, bad_rate(g, all_rates), rate_range_text(all_rates))


def check_bond(b: np.ndarray) -> None:
    """Validate Bo*."""
    with np.errstate(invalid="ignore"):
        check_range("bond", b, ~((b >= 0.0) & (b <= BOND_MAX)), BOND_RANGE_TEXT)


def state_inputs(phi, gamma_hat, bond, *, check: bool, all_rates: bool = False):
    """Convert the state to float64 arrays and validate; return (phi, g, bond, scalar_output).

    ``all_rates`` accepts every 0 <= gamma_hat <= GAMMA_HAT_MAX (the pressure); otherwise the
    rate is 0 or in [GAMMA_HAT_MIN, GAMMA_HAT_MAX]. Types are always checked (TypeError naming
    the argument); ranges only with ``check``.

    >>> state_inputs(0.6, 0.0, 0.0, check=True)[3]
    True
    """
    scalar = np.ndim(phi) == 0 and np.ndim(gamma_hat) == 0 and np.ndim(bond) == 0
    phi = as_f64(phi, "phi")
    g = as_f64(gamma_hat, "gamma_hat")
    b = as_f64(bond, "bond")
    if check:
        with np.errstate(invalid="ignore"):
            check_range("phi", phi, ~((phi > 0.0) & (phi < PHI_MAX)), PHI_RANGE_TEXT)
        check_rate("gamma_hat", g, all_rates)
        check_bond(b)
    return phi, g, b, scalar


def out(x: np.ndarray, scalar: bool):
    """A float for scalar input, the array otherwise."""
    return float(x) if scalar else x

