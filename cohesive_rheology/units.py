"""Conversions between SI and the scaled units of the closures (Sec. II of the paper).

Scaled units take the particle diameter d [m], the solid density rho_s [kg/m^3] and the contact
stiffness k as units. The stiffness has different dimensions for the two contact laws:

* Hookean: k [N/m]; stress scale k/d; rate scale sqrt(k / (rho_s d)) / d, i.e.
  gamma_hat = gdot d / sqrt(k / (rho_s d)).
* Hertz: k [Pa]; stress scale k; gamma_hat = gdot d / sqrt(k / rho_s).

Bond numbers (Sec. II): Hookean vdW Bo* = A / (24 k theta^2 d^2); Hertz vdW
Bo* = A / (24 k theta^2 d^3); Rognon (Hookean) Bo* = N_A / (k d). theta = s_min / d = 4e-5.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import closures
from .parameters import ParameterSet

__all__ = [
    "THETA_DEFAULT", "gamma_hat_from_rate", "rate_from_gamma_hat", "stress_scale",
    "pressure_to_scaled", "pressure_to_si", "bond_from_hamaker", "hamaker_from_bond",
    "bond_from_rognon", "rognon_force_from_bond", "pressure_si", "stress_ratio_si",
    "shear_stress_si",
]

#: s_min / d used by the paper (Sec. II).
THETA_DEFAULT = 4e-5


def _contact(contact: str) -> str:
    if contact not in ("hookean", "hertz"):
        raise ValueError(f"contact must be 'hookean' or 'hertz', got {contact!r}")
    return contact


def _positive(name: str, value: float, unit: str) -> float:
    v = float(value)
    if not (v > 0.0 and np.isfinite(v)):
        raise ValueError(f"{name} must be a positive finite number in {unit}, got {value!r}")
    return v


def _scales(d, rho_s, k, contact):
    contact = _contact(contact)
    d = _positive("d", d, "m")
    rho_s = _positive("rho_s", rho_s, "kg/m^3")
    k = _positive("k", k, "N/m (Hookean)" if contact == "hookean" else "Pa (Hertz)")
    if contact == "hookean":
        return d, rho_s, k, k / d, np.sqrt(k / (rho_s * d)) / d
    return d, rho_s, k, k, np.sqrt(k / rho_s) / d


def stress_scale(d: float, k: float, contact: str = "hookean") -> float:
    """Stress unit [Pa]: k/d (Hookean, k in N/m) or k (Hertz, k in Pa)."""
    contact = _contact(contact)
    d = _positive("d", d, "m")
    k = _positive("k", k, "N/m (Hookean)" if contact == "hookean" else "Pa (Hertz)")
    return k / d if contact == "hookean" else k


def gamma_hat_from_rate(shear_rate: ArrayLike, d: float, rho_s: float, k: float,
                        contact: str = "hookean"):
    """Scaled shear rate from gdot [1/s] (Sec. III): gdot d / sqrt(k/(rho_s d)) or gdot d / sqrt(k/rho_s)."""
    *_, rate = _scales(d, rho_s, k, contact)
    return np.asarray(shear_rate, dtype=np.float64) / rate if np.ndim(shear_rate) else float(
        shear_rate) / rate


def rate_from_gamma_hat(gamma_hat: ArrayLike, d: float, rho_s: float, k: float,
                        contact: str = "hookean"):
    """Shear rate gdot [1/s] from the scaled rate (inverse of :func:`gamma_hat_from_rate`)."""
    *_, rate = _scales(d, rho_s, k, contact)
    return np.asarray(gamma_hat, dtype=np.float64) * rate if np.ndim(gamma_hat) else float(
        gamma_hat) * rate


def pressure_to_scaled(p: ArrayLike, d: float, k: float, contact: str = "hookean"):
    """Scaled stress from a stress in Pa: p d/k (Hookean) or p/k (Hertz)."""
    s = stress_scale(d, k, contact)
    return np.asarray(p, dtype=np.float64) / s if np.ndim(p) else float(p) / s


def pressure_to_si(p_hat: ArrayLike, d: float, k: float, contact: str = "hookean"):
    """Stress in Pa from a scaled stress (inverse of :func:`pressure_to_scaled`)."""
    s = stress_scale(d, k, contact)
    return np.asarray(p_hat, dtype=np.float64) * s if np.ndim(p_hat) else float(p_hat) * s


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
    """
    contact = _contact(contact)
    a = float(hamaker)
    if not (a >= 0 and np.isfinite(a)):
        raise ValueError(f"hamaker must be >= 0 J, got {hamaker!r}")
    d = _positive("d", d, "m")
    k = _positive("k", k, "N/m" if contact == "hookean" else "Pa")
    theta = _positive("theta", theta, "(dimensionless)")
    power = 2 if contact == "hookean" else 3
    return a / (24.0 * k * theta ** 2 * d ** power)


def hamaker_from_bond(bond: float, d: float, k: float, contact: str = "hookean",
                      theta: float = THETA_DEFAULT) -> float:
    """Hamaker constant A [J] giving the modified Bond number ``bond`` (inverse of
    :func:`bond_from_hamaker`)."""
    b = float(bond)
    if not (b >= 0 and np.isfinite(b)):
        raise ValueError(f"bond must be >= 0, got {bond!r}")
    return b / bond_from_hamaker(1.0, d, k, contact, theta)


def bond_from_rognon(n_a: float, d: float, k: float) -> float:
    """Modified Bond number of Rognon cohesion, Eq. (4): Bo* = N_A / (k d), k in N/m."""
    n = float(n_a)
    if not (n >= 0 and np.isfinite(n)):
        raise ValueError(f"n_a must be >= 0 N, got {n_a!r}")
    return n / (_positive("k", k, "N/m") * _positive("d", d, "m"))


def rognon_force_from_bond(bond: float, d: float, k: float) -> float:
    """Maximum attraction N_A [N] of Eq. (4) for a given Bo* (inverse of :func:`bond_from_rognon`)."""
    b = float(bond)
    if not (b >= 0 and np.isfinite(b)):
        raise ValueError(f"bond must be >= 0, got {bond!r}")
    return b * _positive("k", k, "N/m") * _positive("d", d, "m")


def pressure_si(phi: ArrayLike, shear_rate: ArrayLike, bond: ArrayLike, params: ParameterSet, *,
                d: float, rho_s: float, k: float):
    """Pressure [Pa] of Eq. (10) for a shear rate in 1/s; the stiffness unit follows
    ``params.contact`` (N/m Hookean, Pa Hertz)."""
    _, _, _, stress, rate = _scales(d, rho_s, k, params.contact)
    g = np.asarray(shear_rate, dtype=np.float64) / rate
    out = closures.pressure(phi, g, bond, params)
    return out * stress


def stress_ratio_si(phi: ArrayLike, shear_rate: ArrayLike, bond: ArrayLike, params: ParameterSet,
                    *, d: float, rho_s: float, k: float):
    """Stress ratio (Eqs. 13-19) for a shear rate in 1/s."""
    *_, rate = _scales(d, rho_s, k, params.contact)
    return closures.stress_ratio(phi, np.asarray(shear_rate, dtype=np.float64) / rate, bond,
                                 params)


def shear_stress_si(phi: ArrayLike, shear_rate: ArrayLike, bond: ArrayLike, params: ParameterSet,
                    *, d: float, rho_s: float, k: float):
    """Shear stress [Pa] for a shear rate in 1/s."""
    _, _, _, stress, rate = _scales(d, rho_s, k, params.contact)
    return closures.shear_stress(phi, np.asarray(shear_rate, dtype=np.float64) / rate, bond,
                                 params) * stress
