r"""Fused, cache-blocked evaluation of the blended closures (the fast path of the public API).

The public blended functions evaluate Eq. (10) and Eqs. (13)-(15), (19)/(25)/(26) in blocks of
``_BLOCK`` points that stay in cache (L2), sharing log(gamma_hat) and ``log|phi - phi_c|``
between the terms and using numpy's SIMD exp/log. The composition of the per-equation functions
(:func:`.regimes.blend` of :func:`.regimes.pressure_terms`, and the stress-ratio equations) is the
reference; ``tests/test_closure_fastpath.py`` checks that the two agree to round-off. Points at
rest (gamma_hat = 0) of the rate-dependent outputs take the static limit of :mod:`.static`.
Set ``USE_FAST = False`` (``cohesive_rheology.closures.fused.USE_FAST``) to use the reference
path everywhere.
"""

from __future__ import annotations

import functools

import numpy as np

from ..parameters import ParameterSet
from .domain import (BOND_MAX, GAMMA_HAT_MAX, GAMMA_HAT_MIN, PHI_MAX, as_f64, bad_rate,
                     state_inputs)
from .static import _static

__all__ = ["USE_FAST"]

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


def _block_stats(fp, fg, fb, all_rates: bool, check: bool):
    """(valid, max Bo*, min gamma_hat) of a block with min/max reductions (NaN fails them)."""
    gmin = float(np.min(fg))
    bmax = float(np.max(fb))
    if not check:
        return True, bmax, gmin
    with np.errstate(invalid="ignore"):
        ok = (0.0 < np.min(fp) and np.max(fp) < PHI_MAX and np.max(fg) <= GAMMA_HAT_MAX
              and np.min(fb) >= 0.0 and bmax <= BOND_MAX)
        if ok and not (gmin >= GAMMA_HAT_MIN or (all_rates and gmin >= 0.0)):
            # rates at rest (0) pass, tiny positive ones do not: the full test on this block
            ok = not np.any(bad_rate(fg, all_rates))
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


def evaluate(phi, gamma_hat, bond, params: ParameterSet, mode: int, check: bool):
    """Fused evaluation of one output (``mode``); None where the reference path must be used
    (``USE_FAST`` is off, or a constant is missing and the reference path raises for it)."""
    if not USE_FAST:
        return None
    consts = _fast_constants(params, mode != MODE_PRESSURE)
    if consts is None:
        return None
    all_rates = mode == MODE_PRESSURE
    scalar = np.ndim(phi) == 0 and np.ndim(gamma_hat) == 0 and np.ndim(bond) == 0
    pa, ga, ba = as_f64(phi, "phi"), as_f64(gamma_hat, "gamma_hat"), as_f64(bond, "bond")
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
            ok, bmax, gmin = _block_stats(ph, gg, bb, all_rates, check)
            if not ok:
                state_inputs(phi, gamma_hat, bond, check=True, all_rates=all_rates)
            any_coh = bmax > 0.0
            any_zero = gmin == 0.0
            res = _block(ph, gg, bb, mode, c, k_coh, rognon, any_coh, any_zero)
            if any_zero and mode != MODE_PRESSURE:
                rest = gg == 0.0
                res[rest] = _at_rest(ph[rest], bb[rest], params, mode)
            out[i0:i1] = res
    return float(out[0]) if scalar else out.reshape(shape)


def _at_rest(phi, bond, params, mode):
    """The static limit (:func:`.static.static_limit`) of one output at points at rest."""
    st = _static(phi, bond, params)
    return {MODE_ETA: st.eta, MODE_TAU: st.tau, MODE_INERTIAL: st.inertial}[mode]
