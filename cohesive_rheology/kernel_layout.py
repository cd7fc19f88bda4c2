"""Layout of the parameter vector of the compiled closures (numba, C, Fortran), without numba.

:func:`pack` turns a :class:`~cohesive_rheology.parameters.ParameterSet` into the float64 vector
that :mod:`cohesive_rheology.jit` functions take and that has the memory layout of the C struct
``cr_params`` (``include/cohesive_rheology.h``) and of the Fortran ``type(cr_params)``; the index
constants name its entries. :mod:`cohesive_rheology.jit` re-exports everything here; this module
exists so that :mod:`cohesive_rheology.export` (the C and Fortran initializers) works without
numba. The table of entries is in the :mod:`cohesive_rheology.jit` docstring.
"""

from __future__ import annotations

import numpy as np

from .parameters import MODEL_CONSTANTS, ParameterSet

__all__ = [
    "pack", "N_PARAMS", "LAYOUT_VERSION", "FIELDS",
    "PHI_C", "CHI", "EPS", "ALPHA_QS", "ALPHA_INT", "ALPHA_INERT", "PHI_A", "ALPHA_COH1",
    "ALPHA_COH2", "ETA_S", "I_0", "ALPHA_1", "BETA_1", "GAMMA_HAT_0", "ALPHA_2", "BETA_2",
    "ALPHA_3", "ALPHA_4", "ALPHA_5", "CONTACT", "COHESION", "M_INT", "M_COH", "I0_POW_BETA_1",
    "GAMMA0_POW_BETA_2", "LAYOUT", "CONTACT_HOOKEAN", "CONTACT_HERTZ", "COHESION_VDW",
    "COHESION_ROGNON",
]

#: Version of the layout of the parameter vector (entry ``LAYOUT``; ``CR_LAYOUT_VERSION`` in C).
LAYOUT_VERSION = 1

(PHI_C, CHI, EPS, ALPHA_QS, ALPHA_INT, ALPHA_INERT, PHI_A, ALPHA_COH1, ALPHA_COH2, ETA_S, I_0,
 ALPHA_1, BETA_1, GAMMA_HAT_0, ALPHA_2, BETA_2, ALPHA_3, ALPHA_4, ALPHA_5) = range(19)
CONTACT, COHESION, M_INT, M_COH, I0_POW_BETA_1, GAMMA0_POW_BETA_2, LAYOUT = range(19, 26)
#: Length of the parameter vector.
N_PARAMS = 26
#: Field names of the parameter vector (and of the C struct ``cr_params``), by index.
FIELDS: tuple[str, ...] = MODEL_CONSTANTS + (
    "contact", "cohesion", "m_int", "m_coh", "I_0_pow_beta_1", "gamma_hat_0_pow_beta_2",
    "layout")
#: Codes of the ``CONTACT`` and ``COHESION`` entries.
CONTACT_HOOKEAN, CONTACT_HERTZ = 0.0, 1.0
COHESION_VDW, COHESION_ROGNON = 0.0, 1.0

assert len(FIELDS) == N_PARAMS and FIELDS[ALPHA_5] == "alpha_5"


def pack(ps: ParameterSet) -> np.ndarray:
    """The parameter vector of a set, for the compiled functions of this module and the C header.

    Parameters
    ----------
    ps : ParameterSet
        A complete set (every constant its model uses is known).

    Returns
    -------
    ndarray
        float64, shape ``(N_PARAMS,)``; the layout is tabulated in :mod:`cohesive_rheology.jit`.

    Raises
    ------
    MissingParameterError
        The set lacks a constant (the message names it and says how it is obtained).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology import kernel_layout as kl
    >>> P = kl.pack(cr.parameter_set("hookean-rognon", mu=0.1))
    >>> P[kl.PHI_C], P[kl.COHESION] == kl.COHESION_ROGNON, P.shape
    (np.float64(0.614), np.True_, (26,))
    """
    ps.require(*ps.needed_names)   # raises, naming every missing constant
    out = np.zeros(N_PARAMS)
    for i, name in enumerate(MODEL_CONSTANTS):
        v = getattr(ps, name)
        out[i] = 0.0 if v is None or name not in ps.needed_names else v
    out[CONTACT] = CONTACT_HERTZ if ps.contact == "hertz" else CONTACT_HOOKEAN
    out[COHESION] = COHESION_ROGNON if ps.cohesion == "rognon" else COHESION_VDW
    eps, chi = ps.eps, ps.chi
    out[M_INT] = 2.0 * eps / (eps + chi)
    out[M_COH] = eps / (eps + chi)
    out[I0_POW_BETA_1] = ps.I_0 ** ps.beta_1
    out[GAMMA0_POW_BETA_2] = ps.gamma_hat_0 ** ps.beta_2
    out[LAYOUT] = LAYOUT_VERSION
    return out
