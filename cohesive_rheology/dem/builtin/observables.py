"""Measurements of the built-in engine: stress Eq. (5), coordination numbers, profiles.

Each function reads the engine state (:class:`.state.DEMState`) and
returns plain numbers or arrays; :func:`sample` assembles one row of the time series that
:func:`cohesive_rheology.dem.result.result_from_samples` averages.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import kernels as K
from .layout import ACC_CONTACT, ACC_COUNT, ACC_KINETIC, SF_OFFSET
from .state import DEMState

__all__ = [
    "stress_from_accumulator",
    "contact_numbers",
    "profiles",
    "granular_temperature",
    "sample",
    "n_profile_bins",
]


def stress_from_accumulator(acc: np.ndarray, volume: float) -> np.ndarray:
    """Time-averaged stress tensor of Eq. (5) over the accumulated steps.

    ``sigma = (1/V) [sum_pairs r_ij F_ij + sum_i m_i c_i c_i]``, with ``r_ij = x_i - x_j``
    (minimum image), ``F_ij`` the total force on i from j (contact + cohesion) and ``c_i`` the
    velocity relative to the streaming linear profile.  Compressive stress is positive.

    Parameters
    ----------
    acc : ndarray, shape (N_ACC,)
        Accumulator filled by :func:`.kernels.run_steps` (layout :mod:`.layout`).
    volume : float
        Box volume (d^3).

    Returns
    -------
    ndarray, shape (3, 3)
        Stress in k/d (Hookean) or k (Hertz).

    Examples
    --------
    >>> import numpy as np
    >>> from cohesive_rheology.dem.builtin.layout import ACC_CONTACT, ACC_COUNT, N_ACC
    >>> from cohesive_rheology.dem.builtin.observables import stress_from_accumulator
    >>> acc = np.zeros(N_ACC)
    >>> acc[ACC_CONTACT:ACC_CONTACT + 9] = np.eye(3).ravel() * 6.0    # two steps, volume 3
    >>> acc[ACC_COUNT] = 2.0
    >>> stress_from_accumulator(acc, 3.0).diagonal().tolist()
    [1.0, 1.0, 1.0]
    """
    nacc = acc[ACC_COUNT]
    if nacc <= 0:
        return np.full((3, 3), np.nan)
    contact = acc[ACC_CONTACT:ACC_CONTACT + 9].reshape(3, 3)
    kinetic = acc[ACC_KINETIC:ACC_KINETIC + 9].reshape(3, 3)
    return (contact + kinetic) / (nacc * volume)


def contact_numbers(state: DEMState) -> dict[str, float]:
    """Z, Z_2, Z_ext, Z_com and the mean overlap at the current configuration.

    * ``Z = 2 N_c / N`` with N_c the pairs with overlap > 0 (cohesive pairs that do not touch
      are not contacts).
    * ``Z_2``: mean contact number of the particles with at least 2 contacts (Sec. IV, Fig. 8).
    * ``Z_ext``, ``Z_com``: the part of Z from contacts whose normal lies in the extension
      (``n_x n_z > 0``) or compression (``n_x n_z < 0``) quadrants of the shear plane (Fig. 5);
      ``Z_ext + Z_com = Z``.
    * ``overlap``: mean ``delta / d`` over contacts.
    """
    n = state.pos.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    # the near list holds every touching pair (no far pair touches between valid list builds)
    nc, n_ext, n_com, sum_ov = K.contact_statistics(
        state.pos, state.nl_start, state.nl_j, state.L, state.sf[SF_OFFSET], state.diam, counts
    )
    sel = counts >= 2
    z2 = float(counts[sel].mean()) if sel.any() else 0.0
    return {
        "coordination": 2.0 * nc / n,
        "z2": z2,
        "z_ext": 2.0 * n_ext / n,
        "z_com": 2.0 * n_com / n,
        "overlap": sum_ov / nc / state.diam if nc else 0.0,
    }


def n_profile_bins(box_length: float) -> int:
    """Number of z bins of the profiles: about 2 d wide, at least 4.

    Examples
    --------
    >>> from cohesive_rheology.dem.builtin.observables import n_profile_bins
    >>> n_profile_bins(5.0), n_profile_bins(15.0)
    (4, 7)
    """
    return max(4, int(box_length / 2.0))


def profiles(state: DEMState, nbins: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean peculiar x-velocity / (gdot L) and volume fraction in ``nbins`` slabs across z.

    The peculiar velocity is the velocity minus the imposed linear profile, so a homogeneous
    run gives a flat zero velocity profile (Appendix A, Fig. 18 plots the sum of both).
    """
    v = np.zeros(nbins)
    ph = np.zeros(nbins)
    K.z_profiles(state.pos, state.vel, state.L, state.diam, nbins, v, ph)
    g = state.gdot * state.L
    return (v / g if g > 0 else v), ph


def granular_temperature(state: DEMState) -> float:
    """``T = <|c|^2> / 3`` with c the velocity relative to the streaming profile."""
    return float(np.mean(np.sum(state.vel**2, axis=1)) / 3.0)


def sample(state: DEMState, acc: np.ndarray, nbins: int) -> dict[str, Any]:
    """One row of the time series: interval-averaged stress plus instantaneous structure."""
    row: dict[str, Any] = {"strain": state.strain, "stress": stress_from_accumulator(acc, state.volume)}
    row.update(contact_numbers(state))
    row["temperature"] = granular_temperature(state)
    v, ph = profiles(state, nbins)
    row["velocity_profile"] = v
    row["phi_profile"] = ph
    return row
