"""Conversions between SI and the scaled units of the closures (Sec. II of the paper).

Scaled units take the particle diameter d [m], the solid density rho_s [kg/m^3] and the contact
stiffness k as units. The stiffness has different dimensions for the two contact laws:

* Hookean: k [N/m]; stress scale k/d; rate scale sqrt(k / (rho_s d)) / d, i.e.
  gamma_hat = gdot d / sqrt(k / (rho_s d)).
* Hertz: k [Pa]; stress scale k; gamma_hat = gdot d / sqrt(k / rho_s).

:func:`scales` returns these units as a :class:`Scales` record; the continuum solvers take
their SI inputs through it.

Bond numbers (Sec. II): Hookean vdW Bo* = A / (24 k theta^2 d^2); Hertz vdW
Bo* = A / (24 k theta^2 d^3); Rognon (Hookean) Bo* = N_A / (k d). theta = s_min / d = 4e-5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from . import closures
from .checks import check_positive
from .parameters import ParameterSet

__all__ = [
    "THETA_DEFAULT", "Scales", "scales", "gamma_hat_from_rate", "rate_from_gamma_hat",
    "stress_scale", "pressure_to_scaled", "pressure_to_si", "bond_from_hamaker",
    "hamaker_from_bond", "bond_from_rognon", "rognon_force_from_bond", "pressure_si",
    "stress_ratio_si", "shear_stress_si",
]

#: s_min / d used by the paper (Sec. II).
THETA_DEFAULT = 4e-5


def _contact(contact: str | ParameterSet) -> str:
    if isinstance(contact, ParameterSet):
        return contact.contact
    if contact not in ("hookean", "hertz"):
        raise ValueError(f"contact must be 'hookean' or 'hertz', got {contact!r}")
    return contact


def _stiffness_unit(contact: str) -> str:
    return "N/m (Hookean)" if contact == "hookean" else "Pa (Hertz)"


def _non_negative(name: str, value: float, unit: str) -> float:
    v = float(value)
    if not (v >= 0 and np.isfinite(v)):
        raise ValueError(f"{name} must be >= 0{unit}, got {value!r}")
    return v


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


def scales(contact: str | ParameterSet, diameter: float, density: float,
           stiffness: float) -> Scales:
    """The SI units of the scaled variables for one contact law (Sec. II).

    Parameters
    ----------
    contact : {"hookean", "hertz"} or ParameterSet
        Contact law, or a parameter set (its ``contact``).
    diameter : float
        Particle diameter d [m].
    density : float
        Solid density rho_s [kg/m^3].
    stiffness : float
        Contact stiffness k: [N/m] (Hookean) or [Pa] (Hertz).

    Returns
    -------
    Scales
        Length d, stress k/d (Hookean) or k (Hertz), rate sqrt(k/(rho_s d))/d (Hookean) or
        sqrt(k/rho_s)/d (Hertz), density rho_s.

    Examples
    --------
    >>> sc = scales("hertz", diameter=1e-3, density=2500.0, stiffness=1e7)
    >>> sc.stress, round(sc.rate, 6), round(sc.velocity, 6)
    (10000000.0, 63245.553203, 63.245553)
    """
    contact = _contact(contact)
    d = check_positive("d (diameter)", diameter, "m")
    rho = check_positive("rho_s (density)", density, "kg/m^3")
    k = check_positive("k (stiffness)", stiffness, _stiffness_unit(contact))
    if contact == "hertz":
        return Scales(d, k, math.sqrt(k / rho) / d, rho)
    return Scales(d, k / d, math.sqrt(k / (rho * d)) / d, rho)


def stress_scale(d: float, k: float, contact: str = "hookean") -> float:
    """Stress unit [Pa]: k/d (Hookean, k in N/m) or k (Hertz, k in Pa).

    Examples
    --------
    >>> stress_scale(1e-4, 1e3, "hookean"), stress_scale(1e-4, 1e9, "hertz")
    (10000000.0, 1000000000.0)
    """
    contact = _contact(contact)
    d = check_positive("d (diameter)", d, "m")
    k = check_positive("k (stiffness)", k, _stiffness_unit(contact))
    return k / d if contact == "hookean" else k


def _times(x: ArrayLike, factor: float):
    """``x * factor``: a float for a scalar ``x``, else a float64 array."""
    return np.asarray(x, dtype=np.float64) * factor if np.ndim(x) else float(x) * factor


def _over(x: ArrayLike, divisor: float):
    """``x / divisor``: a float for a scalar ``x``, else a float64 array."""
    return np.asarray(x, dtype=np.float64) / divisor if np.ndim(x) else float(x) / divisor


def gamma_hat_from_rate(shear_rate: ArrayLike, d: float, rho_s: float, k: float,
                        contact: str = "hookean"):
    """Scaled shear rate from gdot [1/s] (Sec. III): gdot d / sqrt(k/(rho_s d)) (Hookean) or
    gdot d / sqrt(k/rho_s) (Hertz).

    Examples
    --------
    >>> round(gamma_hat_from_rate(50.0, 1e-4, 2500.0, 1e3, "hookean"), 9)
    7.9057e-05
    """
    return _over(shear_rate, scales(contact, d, rho_s, k).rate)


def rate_from_gamma_hat(gamma_hat: ArrayLike, d: float, rho_s: float, k: float,
                        contact: str = "hookean"):
    """Shear rate gdot [1/s] from the scaled rate (inverse of :func:`gamma_hat_from_rate`).

    Examples
    --------
    >>> g = gamma_hat_from_rate(50.0, 1e-4, 2500.0, 1e3)
    >>> round(rate_from_gamma_hat(g, 1e-4, 2500.0, 1e3), 9)
    50.0
    """
    return _times(gamma_hat, scales(contact, d, rho_s, k).rate)


def pressure_to_scaled(p: ArrayLike, d: float, k: float, contact: str = "hookean"):
    """Scaled stress from a stress in Pa: p d/k (Hookean) or p/k (Hertz).

    Examples
    --------
    >>> pressure_to_scaled(1e4, 1e-4, 1e3, "hookean")
    0.001
    """
    return _over(p, stress_scale(d, k, contact))


def pressure_to_si(p_hat: ArrayLike, d: float, k: float, contact: str = "hookean"):
    """Stress in Pa from a scaled stress (inverse of :func:`pressure_to_scaled`).

    Examples
    --------
    >>> pressure_to_si(1e-3, 1e-4, 1e3, "hookean")
    10000.0
    """
    return _times(p_hat, stress_scale(d, k, contact))


def bond_from_hamaker(hamaker: float, d: float, k: float, contact: str = "hookean",
                      theta: float = THETA_DEFAULT) -> float:
    """Modified Bond number of van der Waals cohesion, Sec. II.

    Parameters
    ----------
    hamaker : float
        Hamaker constant A [J].
    d : float
        Particle diameter [m].
    k : float
        Stiffness [N/m] (Hookean) or [Pa] (Hertz).
    contact : {"hookean", "hertz"}
    theta : float
        s_min / d, the saturation distance of Eq. (3) (default 4e-5).

    Returns
    -------
    float
        Bo* = A / (24 k theta^2 d^2) (Hookean) or A / (24 k theta^2 d^3) (Hertz).

    Examples
    --------
    >>> f"{bond_from_hamaker(1e-19, 1e-4, 1e3, 'hookean'):.4g}"
    '2.604e-07'
    """
    contact = _contact(contact)
    a = _non_negative("hamaker", hamaker, " J")
    d = check_positive("d (diameter)", d, "m")
    k = check_positive("k (stiffness)", k, _stiffness_unit(contact))
    theta = check_positive("theta", theta, "(dimensionless)")
    power = 2 if contact == "hookean" else 3
    return a / (24.0 * k * theta ** 2 * d ** power)


def hamaker_from_bond(bond: float, d: float, k: float, contact: str = "hookean",
                      theta: float = THETA_DEFAULT) -> float:
    """Hamaker constant A [J] giving the modified Bond number ``bond`` (inverse of
    :func:`bond_from_hamaker`).

    Examples
    --------
    >>> a = hamaker_from_bond(1e-3, 1e-4, 1e3)
    >>> round(bond_from_hamaker(a, 1e-4, 1e3), 12)
    0.001
    """
    b = _non_negative("bond", bond, "")
    return b / bond_from_hamaker(1.0, d, k, contact, theta)


def bond_from_rognon(n_a: float, d: float, k: float) -> float:
    """Modified Bond number of Rognon cohesion, Eq. (4): Bo* = N_A / (k d), k in N/m.

    Examples
    --------
    >>> round(bond_from_rognon(2e-3, 1e-4, 1e3), 12)
    0.02
    """
    n = _non_negative("n_a", n_a, " N")
    return n / (check_positive("k (stiffness)", k, "N/m")
                * check_positive("d (diameter)", d, "m"))


def rognon_force_from_bond(bond: float, d: float, k: float) -> float:
    """Maximum attraction N_A [N] of Eq. (4) for a given Bo* (inverse of
    :func:`bond_from_rognon`).

    Examples
    --------
    >>> round(rognon_force_from_bond(0.02, 1e-4, 1e3), 12)
    0.002
    """
    b = _non_negative("bond", bond, "")
    return b * check_positive("k (stiffness)", k, "N/m") * check_positive("d (diameter)", d, "m")


def pressure_si(phi: ArrayLike, shear_rate: ArrayLike, bond: ArrayLike, params: ParameterSet, *,
                d: float, rho_s: float, k: float):
    """Pressure [Pa] of Eq. (10) for a shear rate in 1/s; the stiffness unit follows
    ``params.contact`` (N/m Hookean, Pa Hertz).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> p = pressure_si(0.6, 30.0, 5e-5, ps, d=1e-4, rho_s=2500.0, k=1e9)
    >>> g = gamma_hat_from_rate(30.0, 1e-4, 2500.0, 1e9, "hertz")
    >>> bool(abs(p / (cr.pressure(0.6, g, 5e-5, ps) * 1e9) - 1) < 1e-12)
    True
    """
    sc = scales(params, d, rho_s, k)
    g = np.asarray(shear_rate, dtype=np.float64) / sc.rate
    return closures.pressure(phi, g, bond, params) * sc.stress


def stress_ratio_si(phi: ArrayLike, shear_rate: ArrayLike, bond: ArrayLike, params: ParameterSet,
                    *, d: float, rho_s: float, k: float):
    """Stress ratio (Eqs. 13-19) for a shear rate in 1/s.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> rates = np.array([0.3, 30.0])                      # 1/s
    >>> eta = stress_ratio_si(0.6, rates, 5e-5, ps, d=1e-4, rho_s=2500.0, k=1e9)
    >>> eta.shape, bool(eta[1] < eta[0])      # cohesion raises eta most at low rates
    ((2,), True)
    """
    sc = scales(params, d, rho_s, k)
    return closures.stress_ratio(phi, np.asarray(shear_rate, dtype=np.float64) / sc.rate, bond,
                                 params)


def shear_stress_si(phi: ArrayLike, shear_rate: ArrayLike, bond: ArrayLike, params: ParameterSet,
                    *, d: float, rho_s: float, k: float):
    """Shear stress [Pa] for a shear rate in 1/s.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> kw = dict(d=1e-4, rho_s=2500.0, k=1e9)
    >>> tau = shear_stress_si(0.6, 30.0, 5e-5, ps, **kw)
    >>> p, eta = pressure_si(0.6, 30.0, 5e-5, ps, **kw), stress_ratio_si(0.6, 30.0, 5e-5, ps, **kw)
    >>> bool(abs(tau / (eta * p) - 1) < 1e-12)
    True
    """
    sc = scales(params, d, rho_s, k)
    return closures.shear_stress(phi, np.asarray(shear_rate, dtype=np.float64) / sc.rate, bond,
                                 params) * sc.stress
