r"""Closures of the cohesive dense-flow rheology of Gu, Chialvo & Sundaresan (2014).

All quantities are dimensionless (scaled units d = rho_s = k = 1):

* ``phi``: solid volume fraction;
* ``gamma_hat``: scaled shear rate, gdot d / sqrt(k / (rho_s d)) (Hookean) or gdot d / sqrt(k/rho_s)
  (Hertz);
* ``bond``: the modified Bond number Bo* (Sec. II of the paper): A / (24 k theta^2 d^2) Hookean vdW,
  A / (24 k theta^2 d^3) Hertz vdW, N_A / (k d) Rognon;
* pressures ``p``: p d / k (Hookean) or p / k (Hertz).

Each paper equation lives in one small function whose docstring cites it; the scaled forms of the
Hookean equations (7)-(12) and of their Hertz counterparts (20)-(24) are identical, so one function
serves both. The blended public functions are :func:`pressure` (Eq. 10, which is Eq. 6 at Bo* = 0)
and :func:`stress_ratio` (Eqs. 13-15 with Eq. 19, 25 or 26), plus :func:`shear_stress`,
:func:`inertial_number`, :func:`regime`, :func:`pressure_derivatives`,
:func:`stress_derivatives` and :func:`volume_fraction` (the inverse of the pressure in phi).

Validity
--------
The paper's DEM data cover 0.50 <= phi <= 0.64, 3.2e-6 <= gamma_hat <= about 0.3 and
0 <= Bo* <= 5e-5 (Hookean). Inputs are *accepted* on the wider, physically meaningful domain
0 < phi < 0.74 (the densest sphere packing), 1e-100 <= gamma_hat <= 100 (0 <= gamma_hat for the
pressure alone) and 0 <= Bo* <= 1; anything else, or NaN, raises a ValueError naming the input, how many entries are bad and
the valid range. Pass ``check=False`` to skip that validation in inner loops.

Broadcasting follows numpy ufuncs; scalars in give floats out; any float input (float32 too) is
computed in float64.
"""

from __future__ import annotations

import enum
import functools
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .parameters import ParameterSet

__all__ = [
    # one function per equation
    "p_quasistatic", "p_intermediate", "p_inertial", "p_cohesive_1", "p_cohesive_2",
    "pressure_noncohesive",
    "eta_hard", "eta_soft", "eta_noncohesive", "eta_mohr_coulomb", "cohesion_rumpf_corrected",
    "eta_cohesive_rate_independent", "eta_cohesive", "eta_cohesive_rognon",
    # blended public functions
    "pressure", "stress_ratio", "shear_stress", "inertial_number", "regime", "Regime",
    "pressure_derivatives", "stress_derivatives", "PressureDerivatives", "StressDerivatives",
    "volume_fraction",
    "PHI_MAX", "PHI_DATA_RANGE", "GAMMA_HAT_MIN", "GAMMA_HAT_MAX", "BOND_MAX",
]

#: Upper bound of admissible volume fractions: the densest sphere packing, pi / sqrt(18).
PHI_MAX = float(np.pi / np.sqrt(18.0))
#: Range of volume fractions covered by the paper's DEM data.
PHI_DATA_RANGE = (0.50, 0.64)
#: Largest accepted scaled shear rate. Above gamma_hat ~ 1 the shear is faster than the contact
#: frequency and the soft-sphere picture fails (the paper's data stop near 0.3); 100 leaves room
#: while keeping every term of the closures far from overflow.
GAMMA_HAT_MAX = 100.0
#: Smallest accepted scaled shear rate of the rate-dependent functions (stress ratio, inertial
#: number, derivatives; the pressure accepts 0): below it gamma_hat^2 underflows. The paper's data
#: start at 3.2e-6; the static limit is reached long before 1e-100.
GAMMA_HAT_MIN = 1e-100
#: Largest accepted Bo*: at Bo* = 1 the cohesive force equals the contact force at an overlap of
#: a whole diameter (the paper's data stop at 5e-5).
BOND_MAX = 1.0


# ---------------------------------------------------------------------------------------------
# input handling
# ---------------------------------------------------------------------------------------------

def _as_f64(x: ArrayLike) -> np.ndarray:
    a = np.asarray(x)
    if a.dtype.kind not in "biuf":
        raise TypeError(f"expected real numbers, got dtype {a.dtype}")
    return a.astype(np.float64, copy=False)


def _check(name: str, a: np.ndarray, bad: np.ndarray, valid: str) -> None:
    nbad = int(np.count_nonzero(bad))
    if nbad:
        first = float(a[bad].flat[0] if a.ndim else a.item())
        raise ValueError(
            f"{name}: {nbad} of {a.size} entr{'y' if a.size == 1 else 'ies'} outside the valid "
            f"range {valid} (first bad value: {first!r})")


def _inputs(phi, gamma_hat, bond, *, check: bool, allow_zero_rate: bool = False):
    """Convert to float64 arrays and validate; return (phi, g, bond, scalar_output)."""
    scalar = np.ndim(phi) == 0 and np.ndim(gamma_hat) == 0 and np.ndim(bond) == 0
    phi = _as_f64(phi)
    g = _as_f64(gamma_hat)
    b = _as_f64(bond)
    if check:
        with np.errstate(invalid="ignore"):
            _check("phi", phi, ~((phi > 0.0) & (phi < PHI_MAX)),
                   f"0 < phi < {PHI_MAX:.4f} (densest sphere packing); the paper's data cover "
                   f"{PHI_DATA_RANGE[0]} <= phi <= {PHI_DATA_RANGE[1]}")
            if allow_zero_rate:
                _check("gamma_hat", g, ~((g >= 0.0) & (g <= GAMMA_HAT_MAX)),
                       f"0 <= gamma_hat <= {GAMMA_HAT_MAX:g} (scaled shear rate)")
            else:
                _check("gamma_hat", g, ~((g >= GAMMA_HAT_MIN) & (g <= GAMMA_HAT_MAX)),
                       f"{GAMMA_HAT_MIN:g} <= gamma_hat <= {GAMMA_HAT_MAX:g} (scaled shear rate; "
                       "the stress ratio of a static packing is indeterminate)")
            _check("bond", b, ~((b >= 0.0) & (b <= BOND_MAX)),
                   f"0 <= bond <= {BOND_MAX:g} (Bo*)")
    return phi, g, b, scalar


def _out(x: np.ndarray, scalar: bool):
    return float(x) if scalar else x


# ---------------------------------------------------------------------------------------------
# fused, cache-blocked evaluation of the blended functions
# ---------------------------------------------------------------------------------------------
#
# The public blended functions evaluate Eq. (10) and Eqs. (13)-(15), (19)/(25)/(26) in blocks of
# _BLOCK points that stay in cache (L2), sharing log(gamma_hat) and log|phi - phi_c| between the terms
# and using numpy's SIMD exp/log. The composition of the per-equation functions below
# (_pressure_terms/_blend, _stress_ratio_from) is the reference; tests/test_closure_fastpath.py
# checks the two agree to round-off. Set USE_FAST = False to use the reference path.

#: Use the fused evaluator (True) or the per-equation reference composition (False).
USE_FAST = True
_BLOCK = 16384
_TINY = 1e-300
MODE_PRESSURE, MODE_ETA, MODE_TAU, MODE_INERTIAL = 0, 1, 2, 3
_P_NAMES = ("phi_c", "chi", "eps", "alpha_qs", "alpha_int", "alpha_inert", "phi_a",
            "alpha_coh1", "alpha_coh2")
_ETA_NAMES = ("eta_s", "alpha_1", "I_0", "beta_1", "gamma_hat_0", "alpha_2", "beta_2",
              "alpha_4")


def _flat(x: np.ndarray, shape: tuple, n: int):
    if x.size == 1:
        return float(x.reshape(()))
    if x.shape == shape:
        return np.ascontiguousarray(x).reshape(n)
    return np.ascontiguousarray(np.broadcast_to(x, shape)).reshape(n)


def _power(x, a: float):
    if a == 1.0:
        return x
    if a == 2.0:
        return x * x
    if a == 1.5:
        return x * np.sqrt(x)
    return x ** a


def _block_stats(fp, fg, fb, allow_zero_rate: bool, check: bool):
    """(valid, max Bo*, min gamma_hat) of a block with min/max reductions (NaN fails them)."""
    gmin = float(np.min(fg))
    bmax = float(np.max(fb))
    if not check:
        return True, bmax, gmin
    with np.errstate(invalid="ignore"):
        ok = (0.0 < np.min(fp) and np.max(fp) < PHI_MAX
              and (gmin >= 0.0 if allow_zero_rate else gmin >= GAMMA_HAT_MIN)
              and np.max(fg) <= GAMMA_HAT_MAX and np.min(fb) >= 0.0 and bmax <= BOND_MAX)
    return bool(ok), bmax, gmin


def _block(ph, gg, bb, mode, c, k_coh, rognon, any_coh, any_zero_rate):
    """One cache-sized block of Eq. (10) (and Eqs. 13-15, 19/25/26); in-place to save traffic."""
    (phi_c, chi, eps, a_qs, a_int, a_inert, phi_a, a_c1, a_c2, eta_s, a1, i0, b1, g0, a2, b2,
     a4) = c
    # branch b = p_int + p_coh2, Eqs. (8), (12)
    bbr = np.log(gg)
    bbr *= 2.0 * eps / (eps + chi)
    np.exp(bbr, out=bbr)
    bbr *= a_int
    if any_coh:
        # log(0) and exp(-inf) take numpy's slow path: offset Bo* = 0 and mask it out exactly
        t = bb + _TINY
        np.log(t, out=t)
        t *= eps / (eps + chi)
        np.exp(t, out=t)
        t *= a_c2 * (bb > 0.0)
        bbr += t
    d = ph - phi_c
    above = d >= 0.0
    s = np.abs(d)
    # phi == phi_c exactly belongs to the upper branch; the floor keeps the (discarded) lower
    # branch finite there, so that the branches can be selected by multiplying with the mask
    np.maximum(s, 1e-300, out=s)
    # one exp for both branches: s^eps above phi_c (Eq. 7), s^-chi below (Eq. 9)
    e = np.log(s)
    e *= above * (eps + chi) - chi
    np.exp(e, out=e)
    up = e * a_qs
    up += bbr
    aa = e
    aa *= gg
    aa *= gg
    aa *= a_inert
    if any_coh:
        w = ph - phi_a
        np.abs(w, out=w)
        w *= bb
        w *= a_c1
        w /= s
        aa += w
    den = aa + bbr
    aa /= den
    aa *= bbr
    if any_zero_rate:
        aa[~(den > 0.0)] = 0.0
    # select the branch by multiplying with the mask: exact (x * 1 = x, y * 0 = 0, both finite)
    # and much cheaper than np.where with a random mask
    up *= above
    aa *= ~above
    p = up
    p += aa
    if mode == MODE_PRESSURE:
        return p
    inert = np.sqrt(p)
    np.divide(gg, inert, out=inert)
    if mode == MODE_INERTIAL:
        return inert
    x = _power(inert, b1)
    eta = x / (x + i0 ** b1)
    eta *= a1
    eta += eta_s
    y = _power(gg, b2)
    soft = y / (y + g0 ** b2)
    soft *= a2
    eta -= soft
    if any_coh:
        cc = np.sqrt(bb)
        cc *= a4
        cor = gg + cc
        np.divide(cc, cor, out=cor)
        if rognon:
            kk = ph - phi_a
            kk *= ph
            kk *= k_coh
        else:
            kk = ph * k_coh
        kk *= bb
        kk /= p
        kk *= cor
        eta += kk
    if mode == MODE_ETA:
        return eta
    eta *= p
    return eta


@functools.lru_cache(maxsize=64)
def _fast_constants(params: ParameterSet, with_eta: bool):
    vals = [getattr(params, n) for n in _P_NAMES]
    k_coh = None
    if with_eta:
        vals += [getattr(params, n) for n in _ETA_NAMES]
        k_coh = params.alpha_5 if params.cohesion == "rognon" else params.alpha_3
        if k_coh is None:
            return None
    else:
        vals += [0.0] * len(_ETA_NAMES)
    if any(v is None for v in vals):
        return None
    return tuple(vals), k_coh


def _fast(phi, gamma_hat, bond, params, mode, check, allow_zero_rate=False):
    """Fused evaluation; None where the reference path must be used (a constant is missing)."""
    if not USE_FAST:
        return None
    consts = _fast_constants(params, mode != MODE_PRESSURE)
    if consts is None:
        return None
    scalar = np.ndim(phi) == 0 and np.ndim(gamma_hat) == 0 and np.ndim(bond) == 0
    pa, ga, ba = _as_f64(phi), _as_f64(gamma_hat), _as_f64(bond)
    shape = np.broadcast_shapes(pa.shape, ga.shape, ba.shape)
    n = int(np.prod(shape))
    if n == 0:
        return np.empty(shape)
    fp, fg, fb = (_flat(x, shape, n) for x in (pa, ga, ba))
    c, k_coh = consts
    rognon = params.cohesion == "rognon"
    out = np.empty(n)
    # broadcast scalars once to a block-sized array (the block works in place)
    m = min(n, _BLOCK)
    fp, fg, fb = (np.full(m, x) if isinstance(x, float) else x for x in (fp, fg, fb))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for i0 in range(0, n, _BLOCK):
            i1 = min(i0 + _BLOCK, n)
            ph, gg, bb = (x[:i1 - i0] if x.shape[0] == m and n > m else x[i0:i1]
                          for x in (fp, fg, fb))
            # validation and the per-block switches work on data already in cache
            ok, bmax, gmin = _block_stats(ph, gg, bb, allow_zero_rate, check)
            if not ok:
                _inputs(phi, gamma_hat, bond, check=True, allow_zero_rate=allow_zero_rate)
            any_coh = bmax > 0.0
            any_zero = allow_zero_rate and gmin == 0.0
            out[i0:i1] = _block(ph, gg, bb, mode, c, k_coh, rognon, any_coh, any_zero)
    return float(out[0]) if scalar else out.reshape(shape)


# ---------------------------------------------------------------------------------------------
# pressure: one function per equation
# ---------------------------------------------------------------------------------------------

def p_quasistatic(phi: ArrayLike, phi_c: float, eps: float, alpha_qs: float) -> np.ndarray:
    r"""Quasistatic pressure, Eq. (7) (Hookean, p d/k) and Eq. (20) (Hertz, p/k).

    .. math:: \hat p_{QS} = \alpha_{QS} |\phi - \phi_c|^{\epsilon}

    Parameters
    ----------
    phi : array_like
        Volume fraction (used for phi >= phi_c in the blend, Eq. 10).
    phi_c, eps, alpha_qs : float
        Critical volume fraction, exponent epsilon and prefactor (Table I).

    Returns
    -------
    ndarray
        Scaled pressure.
    """
    return alpha_qs * np.abs(np.asarray(phi, dtype=np.float64) - phi_c) ** eps


def intermediate_exponent(eps: float, chi: float) -> float:
    r"""Exponent of the intermediate regime, m_int = 2 eps / (eps + chi) (Sec. IV, Eq. 8)."""
    return 2.0 * eps / (eps + chi)


def cohesive_exponent(eps: float, chi: float) -> float:
    r"""Exponent of the cohesive intermediate term, eps / (eps + chi) (Eq. 12)."""
    return eps / (eps + chi)


def p_intermediate(gamma_hat: ArrayLike, eps: float, chi: float, alpha_int: float) -> np.ndarray:
    r"""Intermediate-regime pressure, Eq. (8) (Hookean) and Eq. (21) (Hertz).

    .. math:: \hat p_{int} = \alpha_{int} \hat\gamma^{2\epsilon/(\epsilon+\chi)}

    Parameters
    ----------
    gamma_hat : array_like
        Scaled shear rate, >= 0.
    eps, chi, alpha_int : float
        Exponents of Eqs. (7) and (9) and the prefactor (Table I).
    """
    return alpha_int * np.asarray(gamma_hat, dtype=np.float64) ** intermediate_exponent(eps, chi)


def p_inertial(phi: ArrayLike, gamma_hat: ArrayLike, phi_c: float, chi: float,
               alpha_inert: float) -> np.ndarray:
    r"""Inertial (Bagnold) pressure, Eq. (9) (Hookean) and Eq. (22) (Hertz).

    .. math:: \hat p_{inert} = \frac{\alpha_{inert} \hat\gamma^2}{|\phi_c - \phi|^{\chi}}

    Used for phi < phi_c; infinite at phi = phi_c (NaN there at gamma_hat = 0, a 0/0 that the
    blend of Eq. (10) resolves to the limit). In dimensional form
    ``p = alpha_inert rho_s d^2 gdot^2 / |phi_c - phi|^chi``, independent of the stiffness.
    """
    phi = np.asarray(phi, dtype=np.float64)
    g = np.asarray(gamma_hat, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return alpha_inert * g * g / np.abs(phi_c - phi) ** chi


def p_cohesive_1(phi: ArrayLike, bond: ArrayLike, phi_c: float, phi_a: float,
                 alpha_coh1: float) -> np.ndarray:
    r"""Cohesive pressure below phi_c, Eq. (11) (Hookean) and Eq. (23) (Hertz).

    .. math:: \hat p_{coh,1} = \alpha_{coh,1} Bo^* \frac{|\phi - \phi_a|}{|\phi_c - \phi|}

    Rate independent; vanishes at phi = phi_a and diverges at phi_c. Fitted for
    0.50 <= phi < phi_c (Fig. 9).
    """
    phi = np.asarray(phi, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return alpha_coh1 * np.asarray(bond, dtype=np.float64) * np.abs(phi - phi_a) / np.abs(
            phi_c - phi)


def p_cohesive_2(bond: ArrayLike, eps: float, chi: float, alpha_coh2: float) -> np.ndarray:
    r"""Cohesive correction of the intermediate branch, Eq. (12) (Hookean) and Eq. (24) (Hertz).

    .. math:: \hat p_{coh,2} = \alpha_{coh,2} (Bo^*)^{\epsilon/(\epsilon+\chi)}
    """
    return alpha_coh2 * np.asarray(bond, dtype=np.float64) ** cohesive_exponent(eps, chi)


def _harmonic(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(1/a + 1/b)^-1 for a, b >= 0, 0 where both vanish, b where a is infinite."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        s = a + b
        h = np.where(np.isinf(a), b, a * (b / s))
    return np.where(s > 0.0, h, 0.0)


def _pressure_terms(phi, g, b, params: ParameterSet):
    """Return (above, p_qs, p_int, p_inert, p_coh1, p_coh2) on broadcast arrays."""
    phi_c, chi, eps, a_qs, a_int = params.require("phi_c", "chi", "eps", "alpha_qs",
                                                  "alpha_int")
    phi, g, b = np.broadcast_arrays(phi, g, b)
    above = phi >= phi_c
    below = ~above
    cohesive = b > 0.0
    p_int = p_intermediate(g, eps, chi, a_int)
    p_qs = np.where(above, p_quasistatic(phi, phi_c, eps, a_qs), 0.0)
    p_inert = np.zeros_like(phi)
    p_coh1 = np.zeros_like(phi)
    p_coh2 = np.zeros_like(phi)
    if np.any(below):
        (a_inert,) = params.require("alpha_inert")
        with np.errstate(divide="ignore"):
            p_inert = np.where(below, p_inertial(phi, g, phi_c, chi, a_inert), np.inf)
    if np.any(cohesive):
        (a_coh2,) = params.require("alpha_coh2")
        p_coh2 = p_cohesive_2(b, eps, chi, a_coh2)
        if np.any(cohesive & below):
            phi_a, a_coh1 = params.require("phi_a", "alpha_coh1")
            with np.errstate(divide="ignore", invalid="ignore"):
                p_coh1 = np.where(below, p_cohesive_1(phi, b, phi_c, phi_a, a_coh1), 0.0)
    return above, p_qs, p_int, p_inert, p_coh1, p_coh2


def _blend(above, p_qs, p_int, p_inert, p_coh1, p_coh2) -> np.ndarray:
    """Eq. (10): additive above phi_c, harmonic below."""
    branch_b = p_int + p_coh2
    return np.where(above, p_qs + branch_b, _harmonic(p_inert + p_coh1, branch_b))


def pressure(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet, *,
             check: bool = True):
    r"""Blended pressure of cohesive granular flow, Eq. (10) (Eq. 6 at Bo* = 0).

    .. math::

        \hat p = \begin{cases}
            \hat p_{QS} + (\hat p_{int} + \hat p_{coh,2}) & \phi \ge \phi_c \\
            \left[(\hat p_{inert} + \hat p_{coh,1})^{-1} + (\hat p_{int} + \hat p_{coh,2})^{-1}
            \right]^{-1} & \phi < \phi_c
        \end{cases}

    with the terms of Eqs. (7)-(9), (11), (12) (Hookean) or (20)-(24) (Hertz).

    Parameters
    ----------
    phi : array_like
        Volume fraction, 0 < phi < 0.74 (data: 0.50 <= phi <= 0.64).
    gamma_hat : array_like
        Scaled shear rate, >= 0 (data: 3.2e-6 to ~0.3). At gamma_hat = 0 the static limit is
        returned: p_QS (+ p_coh,2) above phi_c, the cohesive term below it.
    bond : array_like
        Modified Bond number Bo* >= 0 (data: up to 5e-5); 0 is the noncohesive model exactly.
    params : ParameterSet
        Model constants, e.g. ``parameter_set("hertz-vdw", mu=0.1)``.
    check : bool, default True
        Validate the inputs (ValueError naming the bad input). ``False`` skips it.

    Returns
    -------
    float or ndarray
        Scaled pressure p d/k (Hookean) or p/k (Hertz); continuous across phi_c.

    Raises
    ------
    ValueError
        Input outside its valid range, or NaN.
    MissingParameterError
        The set lacks a constant these inputs need (e.g. ``alpha_inert`` below phi_c).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> round(cr.pressure(0.62, 1e-4, 0.0, ps), 6)
    0.000115
    """
    fast = _fast(phi, gamma_hat, bond, params, MODE_PRESSURE, check, allow_zero_rate=True)
    if fast is not None:
        return fast
    phi, g, b, scalar = _inputs(phi, gamma_hat, bond, check=check, allow_zero_rate=True)
    return _out(_blend(*_pressure_terms(phi, g, b, params)), scalar)


def pressure_noncohesive(phi: ArrayLike, gamma_hat: ArrayLike, params: ParameterSet, *,
                         check: bool = True):
    r"""Blended pressure of noncohesive particles, Eq. (6): Eq. (10) at Bo* = 0.

    .. math::

        \hat p = \begin{cases} \hat p_{QS} + \hat p_{int} & \phi \ge \phi_c \\
        (\hat p_{inert}^{-1} + \hat p_{int}^{-1})^{-1} & \phi < \phi_c \end{cases}
    """
    return pressure(phi, gamma_hat, 0.0, params, check=check)


# ---------------------------------------------------------------------------------------------
# stress ratio: one function per equation
# ---------------------------------------------------------------------------------------------

def eta_hard(inertial: ArrayLike, eta_s: float, alpha_1: float, I_0: float,
             beta_1: float) -> np.ndarray:
    r"""Hard-particle stress ratio, Eq. (14).

    .. math:: \eta_{hard}(I) = \eta_s + \frac{\alpha_1}{(I_0/I)^{\beta_1} + 1}

    Written as alpha_1 I^beta_1 / (I_0^beta_1 + I^beta_1), which is the same and finite at I = 0.
    """
    x = np.asarray(inertial, dtype=np.float64) ** beta_1
    return eta_s + alpha_1 * x / (I_0 ** beta_1 + x)


def eta_soft(gamma_hat: ArrayLike, alpha_2: float, gamma_hat_0: float,
             beta_2: float) -> np.ndarray:
    r"""Softness correction of the stress ratio, Eq. (15).

    .. math:: \eta_{soft}(\hat\gamma) = \frac{\alpha_2}{(\hat\gamma_0/\hat\gamma)^{\beta_2} + 1}
    """
    x = np.asarray(gamma_hat, dtype=np.float64) ** beta_2
    return alpha_2 * x / (gamma_hat_0 ** beta_2 + x)


def eta_noncohesive(inertial: ArrayLike, gamma_hat: ArrayLike, params: ParameterSet) -> np.ndarray:
    r"""Stress ratio of noncohesive particles, Eq. (13): eta* = eta_hard(I) - eta_soft(gamma_hat)."""
    eta_s, a1, i0, b1, a2, g0, b2 = params.require(
        "eta_s", "alpha_1", "I_0", "beta_1", "alpha_2", "gamma_hat_0", "beta_2")
    return eta_hard(inertial, eta_s, a1, i0, b1) - eta_soft(gamma_hat, a2, g0, b2)


def eta_mohr_coulomb(eta_star: ArrayLike, cohesion: ArrayLike, p: ArrayLike) -> np.ndarray:
    r"""Mohr-Coulomb stress ratio, Eq. (16): eta = eta* + C / p (C and p in the same scale)."""
    return np.asarray(eta_star, dtype=np.float64) + np.asarray(cohesion, dtype=np.float64) / p


def cohesion_rumpf_corrected(z: ArrayLike, eta_star: ArrayLike, phi: ArrayLike, bond: ArrayLike,
                             *, a: float = 1.0, b: float = 1.0, z_n: float = 3.0) -> np.ndarray:
    r"""Rumpf cohesion corrected for nonaffine displacements, Eq. (17), scaled by k/d.

    .. math:: C^{corr}_{Rumpf} d/k = a (Z - Z_n)^b \eta^* \phi Bo^* / \pi

    The paper's fit (Fig. 13) uses a = b = 1, Z_n = 3.
    """
    return a * np.asarray(np.asarray(z, dtype=np.float64) - z_n) ** b * eta_star * phi * bond / np.pi


def eta_cohesive_rate_independent(eta_star: ArrayLike, phi: ArrayLike, bond: ArrayLike,
                                  p: ArrayLike, alpha_3: float) -> np.ndarray:
    r"""Stress ratio in the rate-independent regimes, Eq. (18).

    .. math:: \eta = \eta^* + \frac{\alpha_3 \phi Bo^*}{\hat p}
    """
    return np.asarray(eta_star, dtype=np.float64) + alpha_3 * phi * bond / p


def _rate_factor(gamma_hat, bond, alpha_4):
    """1 / (gamma_hat / (alpha_4 sqrt(Bo*)) + 1), written to be 0 (not NaN) at Bo* = 0."""
    c = alpha_4 * np.sqrt(bond)
    with np.errstate(invalid="ignore"):
        w = c / (gamma_hat + c)
    return np.where(c > 0.0, w, 0.0)


def eta_cohesive(eta_star: ArrayLike, phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike,
                 p: ArrayLike, alpha_3: float, alpha_4: float) -> np.ndarray:
    r"""Cohesive stress ratio across all regimes, Eq. (19) (Hookean) and Eq. (25) (Hertz).

    .. math::
        \eta = \eta^* + \frac{\alpha_3 \phi Bo^*}{\hat p}
               \frac{1}{\hat\gamma / (\alpha_4 \sqrt{Bo^*}) + 1}

    Eq. (25) prints gdot where Eq. (19) has gamma_hat; it is read as gamma_hat (scaled units).
    """
    w = _rate_factor(np.asarray(gamma_hat, dtype=np.float64), np.asarray(bond, dtype=np.float64),
                     alpha_4)
    return np.asarray(eta_star, dtype=np.float64) + alpha_3 * phi * bond / p * w


def eta_cohesive_rognon(eta_star: ArrayLike, phi: ArrayLike, gamma_hat: ArrayLike,
                        bond: ArrayLike, p: ArrayLike, alpha_5: float, phi_a: float,
                        alpha_4: float) -> np.ndarray:
    r"""Stress ratio for Rognon cohesion, Eq. (26).

    .. math::
        \eta = \eta^* + \frac{\alpha_5 (\phi - \phi_a) \phi Bo^*}{\hat p}
               \frac{1}{\hat\gamma / (\alpha_4 \sqrt{Bo^*}) + 1}

    Valid for phi > phi_a (= 0.50); the correction is negative below phi_a.
    """
    w = _rate_factor(np.asarray(gamma_hat, dtype=np.float64), np.asarray(bond, dtype=np.float64),
                     alpha_4)
    return np.asarray(eta_star, dtype=np.float64) + alpha_5 * (phi - phi_a) * phi * bond / p * w


# ---------------------------------------------------------------------------------------------
# blended public functions
# ---------------------------------------------------------------------------------------------

def _cohesion_coefficient(phi, params: ParameterSet):
    """K(phi) with eta = eta* + K(phi) Bo* W / p: alpha_3 phi (vdW) or alpha_5 (phi - phi_a) phi."""
    if params.cohesion == "rognon":
        a5, phi_a = params.require("alpha_5", "phi_a")
        return a5 * (phi - phi_a) * phi, a5 * (2.0 * phi - phi_a)
    (a3,) = params.require("alpha_3")
    return a3 * phi, a3 * np.ones_like(phi)


def _stress_ratio_from(phi, g, b, p, params: ParameterSet):
    inert = g / np.sqrt(p)
    eta_star = eta_noncohesive(inert, g, params)
    if not np.any(b > 0.0):
        return np.broadcast_to(eta_star, np.broadcast(phi, g, b).shape) + 0.0
    (a4,) = params.require("alpha_4")
    if params.cohesion == "rognon":
        a5, phi_a = params.require("alpha_5", "phi_a")
        return eta_cohesive_rognon(eta_star, phi, g, b, p, a5, phi_a, a4)
    (a3,) = params.require("alpha_3")
    return eta_cohesive(eta_star, phi, g, b, p, a3, a4)


def stress_ratio(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet, *,
                 check: bool = True):
    r"""Shear-stress ratio eta = tau / p across all four regimes.

    Eqs. (13)-(15) for eta*, with the inertial number I = gamma_hat / sqrt(p_hat) from the blended
    pressure (Eq. 10), plus the cohesive correction of Eq. (19) (Hookean, vdW), Eq. (25)
    (Hertz, vdW) or Eq. (26) (Rognon cohesion), chosen by ``params.cohesion``.

    Parameters
    ----------
    phi : array_like
        Volume fraction, 0 < phi < 0.74 (data: 0.50 <= phi <= 0.64).
    gamma_hat : array_like
        Scaled shear rate, > 0 (at rest the stress ratio is indeterminate).
    bond : array_like
        Modified Bond number Bo* >= 0.
    params : ParameterSet
        Model constants.
    check : bool, default True
        Validate inputs.

    Returns
    -------
    float or ndarray
        Stress ratio (dimensionless).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> round(cr.stress_ratio(0.62, 1e-4, 0.0, ps), 4)
    0.268
    """
    fast = _fast(phi, gamma_hat, bond, params, MODE_ETA, check)
    if fast is not None:
        return fast
    phi, g, b, scalar = _inputs(phi, gamma_hat, bond, check=check)
    p = _blend(*_pressure_terms(phi, g, b, params))
    eta = _stress_ratio_from(phi, g, b, p, params)
    return _out(eta, scalar)


def shear_stress(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet, *,
                 check: bool = True):
    r"""Scaled shear stress tau = eta p (tau d/k Hookean, tau/k Hertz); see :func:`stress_ratio`."""
    fast = _fast(phi, gamma_hat, bond, params, MODE_TAU, check)
    if fast is not None:
        return fast
    phi, g, b, scalar = _inputs(phi, gamma_hat, bond, check=check)
    p = _blend(*_pressure_terms(phi, g, b, params))
    eta = _stress_ratio_from(phi, g, b, p, params)
    return _out(eta * p, scalar)


def inertial_number(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet,
                    *, check: bool = True):
    r"""Inertial number I = gdot d / sqrt(p / rho_s) = gamma_hat / sqrt(p_hat) (Sec. V).

    The pressure is the blended model of Eq. (10). Note I is independent of the stiffness scaling:
    for Hertz p_hat = p/k and gamma_hat = gdot d sqrt(rho_s/k), so the ratio is the same.
    """
    fast = _fast(phi, gamma_hat, bond, params, MODE_INERTIAL, check)
    if fast is not None:
        return fast
    phi, g, b, scalar = _inputs(phi, gamma_hat, bond, check=check)
    p = _blend(*_pressure_terms(phi, g, b, params))
    return _out(g / np.sqrt(p), scalar)


class Regime(str, enum.Enum):
    """Flow regimes of the paper's regime map (Sec. III)."""

    QUASISTATIC = "quasistatic"
    INTERMEDIATE = "intermediate"
    INERTIAL = "inertial"
    COHESIVE = "cohesive"

    def __str__(self) -> str:  # pragma: no cover - trivial
        return self.value


def regime(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet, *,
           check: bool = True):
    """Which regime dominates the blended pressure of Eq. (10) at each point.

    Above phi_c (additive blend) the largest of p_QS, p_int and p_coh,2 dominates. Below phi_c
    (harmonic blend) the smaller branch controls: if p_inert + p_coh,1 < p_int + p_coh,2 the flow
    is inertial or cohesive (whichever of p_inert, p_coh,1 is larger), otherwise intermediate or
    cohesive (whichever of p_int, p_coh,2 is larger).

    Returns
    -------
    Regime or ndarray of str
        A :class:`Regime` for scalar input; an array of the regime names ('quasistatic',
        'intermediate', 'inertial', 'cohesive') otherwise (they compare equal to Regime members).
    """
    phi, g, b, scalar = _inputs(phi, gamma_hat, bond, check=check, allow_zero_rate=True)
    above, p_qs, p_int, p_inert, p_coh1, p_coh2 = _pressure_terms(phi, g, b, params)
    names = np.array([r.value for r in Regime])
    # index: 0 QS, 1 INT, 2 INERT, 3 COH
    above_idx = np.where((p_qs >= p_int) & (p_qs >= p_coh2), 0, np.where(p_int >= p_coh2, 1, 3))
    branch_a_small = (p_inert + p_coh1) < (p_int + p_coh2)
    below_idx = np.where(branch_a_small, np.where(p_inert >= p_coh1, 2, 3),
                         np.where(p_int >= p_coh2, 1, 3))
    idx = np.where(above, above_idx, below_idx)
    if scalar:
        return Regime(names[int(idx)])
    return names[idx]


# ---------------------------------------------------------------------------------------------
# derivatives for implicit solvers
# ---------------------------------------------------------------------------------------------

class PressureDerivatives(NamedTuple):
    """Pressure and its partial derivatives (scaled units)."""

    p: np.ndarray | float
    dp_dphi: np.ndarray | float
    dp_dgamma: np.ndarray | float


class StressDerivatives(NamedTuple):
    """Stress ratio and shear stress with their partial derivatives (scaled units)."""

    eta: np.ndarray | float
    deta_dphi: np.ndarray | float
    deta_dgamma: np.ndarray | float
    tau: np.ndarray | float
    dtau_dphi: np.ndarray | float
    dtau_dgamma: np.ndarray | float


def _pressure_and_derivatives(phi, g, b, params: ParameterSet):
    phi_c, chi, eps, a_qs, a_int = params.require("phi_c", "chi", "eps", "alpha_qs",
                                                  "alpha_int")
    phi, g, b = np.broadcast_arrays(phi, g, b)
    above = phi >= phi_c
    below = ~above
    cohesive = b > 0.0
    m = intermediate_exponent(eps, chi)
    # branch b = p_int + p_coh2 (independent of phi)
    bb = p_intermediate(g, eps, chi, a_int)
    dbb_dg = a_int * m * g ** (m - 1.0)
    if np.any(cohesive):
        (a_coh2,) = params.require("alpha_coh2")
        bb = bb + p_cohesive_2(b, eps, chi, a_coh2)
    # above phi_c
    s_up = np.where(above, phi - phi_c, 1.0)
    p_up = a_qs * s_up ** eps + bb
    with np.errstate(divide="ignore"):
        dp_dphi_up = np.where(s_up > 0, a_qs * eps * s_up ** (eps - 1.0),
                              np.inf if eps < 1.0 else (a_qs if eps == 1.0 else 0.0))
    p = np.where(above, p_up, 0.0)
    dp_dphi = np.where(above, dp_dphi_up, 0.0)
    dp_dg = np.where(above, dbb_dg, 0.0)
    if np.any(below):
        (a_inert,) = params.require("alpha_inert")
        s = np.where(below, phi_c - phi, 1.0)
        sc = s ** chi
        # a = p_inert + p_coh1 = A / s^chi + C |phi - phi_a| / s
        aa = a_inert * g * g / sc
        da_dphi = aa * chi / s
        da_dg = 2.0 * a_inert * g / sc
        if np.any(cohesive & below):
            phi_a, a_coh1 = params.require("phi_a", "alpha_coh1")
            dist = phi - phi_a
            C = a_coh1 * b
            aa = aa + C * np.abs(dist) / s
            da_dphi = da_dphi + C * np.sign(dist) / s + C * np.abs(dist) / (s * s)
        den = aa + bb
        with np.errstate(invalid="ignore", divide="ignore"):
            r = np.where(den > 0, aa / den, 0.0)   # dp/db = r^2
            q = np.where(den > 0, bb / den, 0.0)   # dp/da = q^2
        p_lo = bb * r
        dp_dphi_lo = q * q * da_dphi
        dp_dg_lo = q * q * da_dg + r * r * dbb_dg
        p = np.where(below, p_lo, p)
        dp_dphi = np.where(below, dp_dphi_lo, dp_dphi)
        dp_dg = np.where(below, dp_dg_lo, dp_dg)
    return p, dp_dphi, dp_dg


def pressure_derivatives(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike,
                         params: ParameterSet, *, check: bool = True) -> PressureDerivatives:
    r"""Pressure (Eq. 10) and its analytic derivatives d p/d phi and d p/d gamma_hat.

    For implicit solvers. Requires gamma_hat > 0 (d p_int/d gamma_hat ~ gamma_hat^(m-1) diverges at
    0 because m = 2 eps/(eps + chi) < 1). p is continuous but not differentiable at phi_c: below it
    d p/d phi -> 0 as phi -> phi_c, above it d p/d phi = alpha_QS eps (phi - phi_c)^(eps-1). At
    phi == phi_c exactly the right-hand (quasistatic-side) derivative is returned, which is
    +inf when eps < 1 (mu = 0.3, 0.5 in Table I).

    Returns
    -------
    PressureDerivatives
        Named tuple (p, dp_dphi, dp_dgamma).
    """
    phi, g, b, scalar = _inputs(phi, gamma_hat, bond, check=check)
    p, dphi, dg = _pressure_and_derivatives(phi, g, b, params)
    return PressureDerivatives(_out(p, scalar), _out(dphi, scalar), _out(dg, scalar))


def stress_derivatives(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike,
                       params: ParameterSet, *, check: bool = True) -> StressDerivatives:
    r"""Stress ratio eta and shear stress tau = eta p with analytic d/d phi and d/d gamma_hat.

    Differentiates Eqs. (13)-(15) with I = gamma_hat p^(-1/2) and the cohesive term of Eq. (19),
    (25) or (26), using :func:`pressure_derivatives` for p. Same domain as that function.

    Returns
    -------
    StressDerivatives
        Named tuple (eta, deta_dphi, deta_dgamma, tau, dtau_dphi, dtau_dgamma).
    """
    phi, g, b, scalar = _inputs(phi, gamma_hat, bond, check=check)
    p, p_phi, p_g = _pressure_and_derivatives(phi, g, b, params)
    phi, g, b = np.broadcast_arrays(phi, g, b)
    eta_s, a1, i0, b1, a2, g0, b2 = params.require(
        "eta_s", "alpha_1", "I_0", "beta_1", "alpha_2", "gamma_hat_0", "beta_2")
    inert = g / np.sqrt(p)
    dI_dphi = -0.5 * inert / p * p_phi
    dI_dg = 1.0 / np.sqrt(p) - 0.5 * inert / p * p_g
    xi = inert ** b1
    c1 = i0 ** b1
    h = eta_s + a1 * xi / (c1 + xi)
    dh_dI = a1 * b1 * inert ** (b1 - 1.0) * c1 / (c1 + xi) ** 2
    xg = g ** b2
    c2 = g0 ** b2
    soft = a2 * xg / (c2 + xg)
    dsoft_dg = a2 * b2 * g ** (b2 - 1.0) * c2 / (c2 + xg) ** 2
    eta = h - soft
    deta_dphi = dh_dI * dI_dphi
    deta_dg = dh_dI * dI_dg - dsoft_dg
    if np.any(b > 0.0):
        (a4,) = params.require("alpha_4")
        K, dK = _cohesion_coefficient(phi, params)
        c = a4 * np.sqrt(b)
        with np.errstate(invalid="ignore"):
            W = np.where(c > 0, c / (g + c), 0.0)
            dW = np.where(c > 0, -c / (g + c) ** 2, 0.0)
        T = K * b * W / p
        eta = eta + T
        deta_dphi = deta_dphi + b * W * ((dK - K * (p_phi / p)) / p)
        deta_dg = deta_dg + K * b * ((dW - W * (p_g / p)) / p)
    tau = eta * p
    dtau_dphi = deta_dphi * p + eta * p_phi
    dtau_dg = deta_dg * p + eta * p_g
    return StressDerivatives(*(_out(x, scalar) for x in (eta, deta_dphi, deta_dg, tau, dtau_dphi,
                                                          dtau_dg)))


# ---------------------------------------------------------------------------------------------
# inverse: volume fraction from pressure
# ---------------------------------------------------------------------------------------------

def volume_fraction(p_hat: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet,
                    *, check: bool = True):
    r"""Volume fraction at which the blended pressure (Eq. 10) equals ``p_hat``.

    The inverse of :func:`pressure` in phi on the branch where p is monotone increasing in phi:
    the whole range 0 < phi < 0.74 without cohesion, and phi_a < phi < 0.74 with cohesion (below
    phi_a the ``|phi - phi_a|`` of Eq. (11) makes p decrease with phi). Above phi_c and for Bo* = 0 the
    inverse is closed form; cohesive points below phi_c are solved by a vectorised bracketing root
    finder (``scipy.optimize.elementwise.find_root``).

    Parameters
    ----------
    p_hat : array_like
        Scaled pressure (p d/k Hookean, p/k Hertz), > 0.
    gamma_hat : array_like
        Scaled shear rate, > 0.
    bond : array_like
        Bo* >= 0.
    params : ParameterSet
        Model constants.

    Returns
    -------
    float or ndarray
        Volume fraction.

    Raises
    ------
    ValueError
        Bad input, or a pressure outside the range the model reaches on the monotone branch
        (the message says how many points and the reachable range).
    """
    from scipy.optimize import elementwise

    scalar = np.ndim(p_hat) == 0 and np.ndim(gamma_hat) == 0 and np.ndim(bond) == 0
    ph = _as_f64(p_hat)
    g = _as_f64(gamma_hat)
    b = _as_f64(bond)
    if check:
        with np.errstate(invalid="ignore"):
            _check("p_hat", ph, ~((ph > 0.0) & np.isfinite(ph)), "0 < p_hat < inf")
            _check("gamma_hat", g, ~((g >= GAMMA_HAT_MIN) & (g <= GAMMA_HAT_MAX)),
                   f"{GAMMA_HAT_MIN:g} <= gamma_hat <= {GAMMA_HAT_MAX:g}")
            _check("bond", b, ~((b >= 0.0) & (b <= BOND_MAX)), f"0 <= bond <= {BOND_MAX:g} (Bo*)")
    ph, g, b = (np.atleast_1d(x) for x in np.broadcast_arrays(ph, g, b))
    phi_c, chi, eps, a_qs, a_int = params.require("phi_c", "chi", "eps", "alpha_qs",
                                                  "alpha_int")
    cohesive = b > 0.0
    bb = p_intermediate(g, eps, chi, a_int)
    if np.any(cohesive):
        (a_coh2,) = params.require("alpha_coh2")
        bb = bb + p_cohesive_2(b, eps, chi, a_coh2)
    above = ph >= bb
    out = np.full(ph.shape, np.nan)
    # above phi_c: p = a_qs (phi - phi_c)^eps + bb
    with np.errstate(invalid="ignore"):
        out = np.where(above, phi_c + (np.maximum(ph - bb, 0.0) / a_qs) ** (1.0 / eps), out)
    below = ~above
    if np.any(below):
        (a_inert,) = params.require("alpha_inert")
        # 1/p = 1/a + 1/b  ->  a = p b / (b - p)
        with np.errstate(divide="ignore", invalid="ignore"):
            a_target = np.where(below, ph * bb / (bb - ph), 1.0)
        nonc = below & ~cohesive
        if np.any(nonc):
            s = (a_inert * g * g / a_target) ** (1.0 / chi)
            out = np.where(nonc, phi_c - s, out)
        coh = below & cohesive
        if np.any(coh):
            phi_a, a_coh1 = params.require("phi_a", "alpha_coh1")
            idx = np.nonzero(coh)
            at, gg, bo = a_target[idx], g[idx], b[idx]
            smax = phi_c - phi_a

            def resid(s, at, gg, bo):
                # log a(s) - log a_target; a(s) = p_inert + p_coh1 decreases in s on (0, phi_c - phi_a)
                return np.log(a_inert * gg * gg / s ** chi + a_coh1 * bo * (smax - s) / s) - np.log(
                    at)

            lo = np.full(at.shape, smax * 1e-15)
            hi = np.full(at.shape, smax)
            ok = resid(hi, at, gg, bo) <= 0.0
            sol = np.full(at.shape, np.nan)
            if np.any(ok):
                res = elementwise.find_root(resid, (lo[ok], hi[ok]), args=(at[ok], gg[ok],
                                                                             bo[ok]),
                                            tolerances=dict(xatol=1e-15, xrtol=1e-14))
                sol[ok] = np.where(res.success, phi_c - res.x, np.nan)
            out[idx] = sol
    bad = ~((out > 0.0) & (out < PHI_MAX) & np.isfinite(out))
    if np.any(bad):
        n = int(np.count_nonzero(bad))
        raise ValueError(
            f"p_hat: {n} of {ph.size} entries have no volume fraction on the monotone branch of "
            f"Eq. (10) within 0 < phi < {PHI_MAX:.4f} (phi > phi_a = {params.phi_a} when "
            f"Bo* > 0); first such p_hat = {float(ph[bad].flat[0])!r} at gamma_hat = "
            f"{float(g[bad].flat[0])!r}, bond = {float(b[bad].flat[0])!r}")
    return float(out[0]) if scalar else out
