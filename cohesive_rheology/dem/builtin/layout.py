"""Named layouts of the vectors the kernels share with the Python side.

Every index into the parameter vector ``prm``, the float state ``sf`` and the stress
accumulator ``acc`` is a module-level integer here; numba reads module-level integers as
compile-time constants, so ``sf[SF_OFFSET]`` compiles to the same code as ``sf[1]``.  The
status codes of :func:`.kernels.run_steps` and the cohesion codes live here too.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "ACC_CONTACT", "ACC_COUNT", "ACC_KINETIC", "N_ACC",
    "BAD_POSITION", "NEED_CAPACITY", "NEED_FAR_CAPACITY", "OK", "OVERLAP_BLOWUP",
    "VELOCITY_BLOWUP",
    "COH_NONE", "COH_ROGNON", "COH_VDW",
    "N_PRM", "P_COH", "P_DIAM", "P_DRAG", "P_GN", "P_HAM", "P_HERTZ", "P_INERTIA", "P_KN",
    "P_KT", "P_MASS", "P_MEFF", "P_MU", "P_NA", "P_SMAX", "P_SMIN",
    "N_SF", "SF_LAST_BUILD", "SF_MAX_DISP", "SF_OFFSET", "SF_STEP", "SF_TIME", "SF_VMAX",
    "make_params",
]

# indices into the parameter vector ``prm``
P_DIAM = 0
P_KN = 1
P_KT = 2
P_GN = 3
P_MEFF = 4
P_MU = 5
P_HERTZ = 6
P_COH = 7
P_HAM = 8
P_SMIN = 9
P_SMAX = 10
P_NA = 11
P_MASS = 12
P_INERTIA = 13
P_DRAG = 14
N_PRM = 15

COH_NONE = 0
COH_VDW = 1
COH_ROGNON = 2

# run_steps status codes
OK = 0
#: the near list (``nl_j``/``hist`` and the build arrays ``nb_j``/``nb_hist``) is full
NEED_CAPACITY = 1
OVERLAP_BLOWUP = 2
VELOCITY_BLOWUP = 3
#: a position is not finite or lies outside [0, L]^3 (the particle index is returned instead of
#: a capacity); no cell index is computed from it
BAD_POSITION = 4
#: the far list (``fl_j`` and the build array ``nbf_j``) is full
NEED_FAR_CAPACITY = 5

# float state ``sf`` of run_steps
#: time since the start of shear
SF_TIME = 0
#: Lees-Edwards offset ``gdot L t (mod L)`` of the image above the box
SF_OFFSET = 1
#: time of the last neighbour-list build
SF_LAST_BUILD = 2
#: largest peculiar speed at the last step (``inf`` when one is not finite)
SF_VMAX = 3
#: largest non-affine displacement since the last build
SF_MAX_DISP = 4
#: shear steps done (phases the sub-sampling of the stress, ``acc_every``)
SF_STEP = 5
N_SF = 6

# stress accumulator ``acc``
#: first of the 9 entries of the contact virial ``sum r_ij F_ij`` (row-major, ``r_a F_b``)
ACC_CONTACT = 0
#: first of the 9 entries of the kinetic sum ``sum m c c`` (row-major)
ACC_KINETIC = 9
#: number of accumulated steps
ACC_COUNT = 18
N_ACC = 19


def make_params(
    diam: float,
    k_n: float,
    k_t: float,
    gamma_n: float,
    m_eff: float,
    mu: float,
    hertz: bool,
    cohesion: int,
    hamaker: float,
    s_min: float,
    s_max: float,
    n_a: float,
    mass: float,
    inertia: float,
    drag: float = 0.0,
) -> np.ndarray:
    """Pack the contact-law constants into the parameter vector the kernels read."""
    prm = np.zeros(N_PRM)
    for index, value in ((P_DIAM, diam), (P_KN, k_n), (P_KT, k_t), (P_GN, gamma_n),
                         (P_MEFF, m_eff), (P_MU, mu), (P_HERTZ, 1.0 if hertz else 0.0),
                         (P_COH, float(cohesion)), (P_HAM, hamaker), (P_SMIN, s_min),
                         (P_SMAX, s_max), (P_NA, n_a), (P_MASS, mass), (P_INERTIA, inertia),
                         (P_DRAG, drag)):
        prm[index] = value
    return prm
