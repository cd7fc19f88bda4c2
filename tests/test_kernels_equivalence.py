"""One source of truth: the numba, C and Fortran closures against the numpy reference.

The numpy closures (cohesive_rheology.closures) are the reference. On 1e5 random points per
complete parameter set, covering every regime of the regime map (Sec. III) and points within
1e-10 of phi_c, the numba functions (cohesive_rheology.jit), the C header (inlined, through a C
loop loaded with ctypes) and the Fortran module (bind(C) interfaces to cohesive_rheology_ext.c)
must agree with numpy to 1e-12 relative, for the pressure, stress ratio, shear stress, the
derivatives and the inverse (volume_fraction).

Two quantities are compared on the scale they are conditioned on, because near a zero
crossing or an ill-conditioned inverse no two correct float64 implementations agree in their
last relative digits:

* a derivative df/dx that passes through zero is compared against max(|df/dx|, |f| / x_scale)
  with x_scale = gamma_hat for rate derivatives and 1 / (|d ln p/d phi| + 1/phi) for phi
  derivatives (the error of log-derivatives, d ln f/d ln x, to 1e-12);
* volume_fraction(p) is compared to 1e-12 relative times the condition number of the inverse,
  max(1, p / (phi dp/dphi)) (large just below phi_c, where p hardly depends on phi); at the
  few points (< 1 %) beyond that, sitting on phi_c where dp/dphi jumps from 0 to its
  quasistatic value, the result must reproduce p_hat to 1e-12 (backward error).

The compilers are compiled once per session (module fixture, gcc and gfortran in a tmp dir).
"""

from __future__ import annotations

import ctypes
import dataclasses
import re
import shutil
import subprocess
from pathlib import Path

import numba
import numpy as np
import pytest

import cohesive_rheology as cr
from cohesive_rheology import jit
from cohesive_rheology.parameters import MODEL_CONSTANTS, MissingParameterError

N_POINTS = 100_000
RTOL = 1e-12
INC = Path(cr.get_include())
SETS = [(name, mu) for name, by_mu in cr.PARAMETER_SETS.items() for mu, ps in by_mu.items()
        if ps.complete]
# output columns of every implementation's loop
COLS = ("p", "eta", "tau", "ps_p", "ps_eta", "pd_p", "dp_dphi", "dp_dgamma", "sd_eta",
        "deta_dphi", "deta_dgamma", "sd_tau", "dtau_dphi", "dtau_dgamma", "vf")
NCOL = len(COLS)

C_LOOP = r"""
#include "cohesive_rheology.h"
void crc_eval(int n, const double *phi, const double *g, const double *b, const double *pv,
              const cr_params *P, double *out);
int crc_sizeof_params(void);
int crc_sizeof_params(void) { return (int)sizeof(cr_params); }
void crc_eval(int n, const double *phi, const double *g, const double *b, const double *pv,
              const cr_params *P, double *out)
{
    int i;
    for (i = 0; i < n; ++i) {
        double *o = out + (long)i * %(NCOL)d;
        o[0] = cr_pressure(phi[i], g[i], b[i], P);
        o[1] = cr_stress_ratio(phi[i], g[i], b[i], P);
        o[2] = cr_shear_stress(phi[i], g[i], b[i], P);
        cr_pressure_stress_ratio(phi[i], g[i], b[i], P, o + 3, o + 4);
        cr_pressure_derivatives(phi[i], g[i], b[i], P, o + 5, o + 6, o + 7);
        cr_stress_derivatives(phi[i], g[i], b[i], P, o + 8, o + 9, o + 10, o + 11, o + 12,
                              o + 13);
        o[14] = cr_volume_fraction(pv[i], g[i], b[i], P);
    }
}
""" % {"NCOL": NCOL}

F_LOOP = """
subroutine crf_eval(n, phi, g, b, pv, params, out) bind(C, name="crf_eval")
  use, intrinsic :: iso_c_binding, only: c_int
  use cohesive_rheology
  implicit none
  integer(c_int), value :: n
  real(c_double), intent(in) :: phi(n), g(n), b(n), pv(n)
  type(cr_params), intent(in) :: params
  real(c_double), intent(out) :: out(%(NCOL)d, n)
  integer :: i
  do i = 1, n
     out(1, i) = cr_pressure(phi(i), g(i), b(i), params)
     out(2, i) = cr_stress_ratio(phi(i), g(i), b(i), params)
     out(3, i) = cr_shear_stress(phi(i), g(i), b(i), params)
     call cr_pressure_stress_ratio(phi(i), g(i), b(i), params, out(4, i), out(5, i))
     call cr_pressure_derivatives(phi(i), g(i), b(i), params, out(6, i), out(7, i), out(8, i))
     call cr_stress_derivatives(phi(i), g(i), b(i), params, out(9, i), out(10, i), &
          out(11, i), out(12, i), out(13, i), out(14, i))
     out(15, i) = cr_volume_fraction(pv(i), g(i), b(i), params)
  end do
end subroutine crf_eval

subroutine crf_derive(params) bind(C, name="crf_derive")
  use cohesive_rheology
  implicit none
  type(cr_params), intent(inout) :: params
  call cr_params_derive(params)
end subroutine crf_derive
""" % {"NCOL": NCOL}


@numba.njit(cache=True)
def _numba_eval(phi, g, b, pv, P):
    n = phi.size
    out = np.empty((n, 15))
    for i in range(n):
        out[i, 0] = jit.pressure(phi[i], g[i], b[i], P)
        out[i, 1] = jit.stress_ratio(phi[i], g[i], b[i], P)
        out[i, 2] = jit.shear_stress(phi[i], g[i], b[i], P)
        out[i, 3], out[i, 4] = jit.pressure_stress_ratio(phi[i], g[i], b[i], P)
        out[i, 5], out[i, 6], out[i, 7] = jit.pressure_derivatives(phi[i], g[i], b[i], P)
        r = jit.stress_derivatives(phi[i], g[i], b[i], P)
        for k in range(6):
            out[i, 8 + k] = r[k]
        out[i, 14] = jit.volume_fraction(pv[i], g[i], b[i], P)
    return out


def _compile(cmd, cwd):
    res = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    assert res.returncode == 0, f"{' '.join(cmd)} failed:\n{res.stdout}\n{res.stderr}"
    return res


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    """ctypes handles of the C loop (header inlined) and the Fortran loop (bind(C) module)."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc not installed: the C kernels are not tested")
    d = tmp_path_factory.mktemp("kernels")
    (d / "c_loop.c").write_text(C_LOOP)
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-fPIC"]
    _compile(["gcc", *flags, f"-I{INC}", "-shared", "c_loop.c", "-o", "libc_loop.so", "-lm"], d)
    out = {"C": ctypes.CDLL(str(d / "libc_loop.so"))}
    if shutil.which("gfortran") is None:
        out["Fortran"] = None
        return out
    (d / "f_loop.f90").write_text(F_LOOP)
    _compile(["gcc", *flags, f"-I{INC}", "-c", str(INC / "cohesive_rheology_ext.c"), "-o",
              "ext.o"], d)
    fflags = ["-std=f2003", "-Wall", "-Wextra", "-Werror", "-O2", "-fPIC"]
    _compile(["gfortran", *fflags, "-c", str(INC / "cohesive_rheology.f90"), "-o", "crf.o"], d)
    _compile(["gfortran", *fflags, "-c", "f_loop.f90", "-o", "f_loop.o"], d)
    _compile(["gfortran", "-shared", "crf.o", "f_loop.o", "ext.o", "-o", "libf_loop.so", "-lm"],
             d)
    out["Fortran"] = ctypes.CDLL(str(d / "libf_loop.so"))
    return out


def _ptr(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def _run(impl, lib, phi, g, b, pv, P):
    phi, g, b, pv, P = (np.ascontiguousarray(x, dtype=np.float64) for x in (phi, g, b, pv, P))
    if impl == "numba":
        return _numba_eval(phi, g, b, pv, P)
    out = np.empty((phi.size, NCOL))
    fn = lib.crc_eval if impl == "C" else lib.crf_eval
    fn.restype = None
    fn(ctypes.c_int(phi.size), _ptr(phi), _ptr(g), _ptr(b), _ptr(pv), _ptr(P), _ptr(out))
    return out


def _points(ps, n, rng):
    """Random points over the regime map: (phi, gamma_hat, bond)."""
    bond = np.where(rng.random(n) < 0.35, 0.0, 10.0 ** rng.uniform(-8.0, -4.0, n))
    g = 10.0 ** rng.uniform(-7.0, -0.3, n)
    lo = np.where(bond > 0.0, ps.phi_a + 0.01, 0.40)
    phi = lo + (0.70 - lo) * rng.random(n)
    near = rng.random(n) < 0.2                                    # within 1e-10 of phi_c
    phi[near] = ps.phi_c + rng.uniform(-1e-10, 1e-10, int(near.sum()))
    phi[:50] = ps.phi_c                                           # exactly at phi_c
    return phi, g, bond


def _reference(ps, phi, g, b):
    pd = cr.pressure_derivatives(phi, g, b, ps)
    sd = cr.stress_derivatives(phi, g, b, ps)
    p = cr.pressure(phi, g, b, ps)
    ref = {"p": p, "eta": cr.stress_ratio(phi, g, b, ps), "tau": cr.shear_stress(phi, g, b, ps),
           "pd_p": pd.p, "dp_dphi": pd.dp_dphi, "dp_dgamma": pd.dp_dgamma, "sd_eta": sd.eta,
           "deta_dphi": sd.deta_dphi, "deta_dgamma": sd.deta_dgamma, "sd_tau": sd.tau,
           "dtau_dphi": sd.dtau_dphi, "dtau_dgamma": sd.dtau_dgamma}
    ref["ps_p"], ref["ps_eta"] = ref["p"], ref["eta"]
    return ref


def _scale(col, ref, phi, g):
    """Scale a column is compared on (see the module docstring)."""
    if col in ("dp_dphi", "deta_dphi", "dtau_dphi", "dp_dgamma", "deta_dgamma", "dtau_dgamma"):
        f = {"dp": ref["p"], "de": ref["eta"], "dt": ref["tau"]}[col[:2]]
        if col.endswith("dgamma"):
            w = 1.0 / g
        else:
            with np.errstate(invalid="ignore"):
                w = np.abs(ref["dp_dphi"]) / ref["p"] + 1.0 / phi
        return np.maximum(np.abs(ref[col]), np.abs(f) * w)
    return np.abs(ref[col])


def _assert_close(impl, col, got, want, scale, tol=RTOL):
    # at phi == phi_c with eps < 1, dp/dphi = +inf and the phi-derivatives built on it are
    # +-inf (numpy's vectorised cohesive term makes some of them NaN: 0 * inf at Bo* = 0)
    inf = ~np.isfinite(want)
    assert not np.any(np.isfinite(got[inf])), f"{impl} {col}: finite where numpy is not"
    both = inf & np.isinf(got) & np.isinf(want)
    assert np.array_equal(got[both], want[both]), f"{impl} {col}: infinities differ"
    with np.errstate(invalid="ignore"):
        err = np.where(got[~inf] == want[~inf], 0.0,
                       np.abs(got[~inf] - want[~inf]) / scale[~inf])
    assert np.all(np.isfinite(got[~inf])), f"{impl} {col}: non-finite values"
    worst = int(np.argmax(err))
    assert err[worst] <= tol, (f"{impl} {col}: error {err[worst]:.3g} > {tol:g} "
                               f"(got {got[~inf][worst]!r}, numpy {want[~inf][worst]!r})")


@pytest.fixture(scope="module", params=SETS, ids=[f"{n}-mu{m:g}" for n, m in SETS])
def case(request):
    name, mu = request.param
    ps = cr.parameter_set(name, mu)
    rng = np.random.default_rng(20141)
    phi, g, b = _points(ps, N_POINTS, rng)
    ref = _reference(ps, phi, g, b)
    # the inverse: pressures of other random points on the monotone branch
    lo = np.where(b > 0.0, ps.phi_a + 0.01, 0.40)
    phi2 = lo + (0.70 - lo) * rng.random(N_POINTS)
    near = rng.random(N_POINTS) < 0.2
    phi2[near] = ps.phi_c + rng.uniform(-1e-10, 1e-10, int(near.sum()))
    pv = cr.pressure(phi2, g, b, ps)
    ref["vf"] = cr.volume_fraction(pv, g, b, ps)
    dv = cr.pressure_derivatives(ref["vf"], g, b, ps)
    with np.errstate(divide="ignore"):
        kappa = np.maximum(1.0, pv / (ref["vf"] * dv.dp_dphi))
    return ps, phi, g, b, pv, ref, kappa


def test_points_cover_every_regime(case):
    ps, phi, g, b, *_ = case
    names, counts = np.unique(cr.regime(phi, g, b, ps), return_counts=True)
    assert set(names) == {r.value for r in cr.Regime}, names
    assert counts.min() > 1000
    assert np.count_nonzero(np.abs(phi - ps.phi_c) <= 1e-10) > 0.15 * phi.size


@pytest.mark.parametrize("impl", ["numba", "C", "Fortran"])
def test_agrees_with_numpy(case, compiled, impl):
    ps, phi, g, b, pv, ref, kappa = case
    lib = compiled.get(impl)
    if impl == "Fortran" and lib is None:
        pytest.skip("gfortran not installed: the Fortran module is not tested")
    out = _run(impl, lib, phi, g, b, pv, jit.pack(ps))
    for k, col in enumerate(COLS):
        if col == "vf":
            got = out[:, k]
            fwd = np.abs(got - ref["vf"]) / (np.abs(ref["vf"]) * kappa)
            # where the forward error exceeds the tolerance, the inverse must still be one:
            # its pressure reproduces p_hat (backward error)
            odd = ~(fwd <= RTOL)
            assert np.count_nonzero(odd) < 1e-2 * odd.size, f"{impl} vf: {odd.sum()} points"
            assert np.all(np.abs(ref["vf"][odd] - ps.phi_c) < 1e-6), f"{impl} vf: off phi_c"
            back = np.abs(cr.pressure(got[odd], g[odd], b[odd], ps) - pv[odd]) / pv[odd]
            assert np.all(back <= RTOL), f"{impl} vf: backward error {back.max():.3g}"
        else:
            _assert_close(impl, col, out[:, k], ref[col], _scale(col, ref, phi, g))


numpy_static = pytest.mark.skipif(
    not hasattr(cr, "static_limit"),
    reason="the numpy closures of this version do not define the static limit at gamma_hat = 0")


@numpy_static
@pytest.mark.parametrize("impl", ["numba", "C", "Fortran"])
def test_static_limit_agrees_with_numpy(case, compiled, impl):
    """Cells at rest: every output at gamma_hat = 0 is numpy's static limit (to 1e-12)."""
    ps, phi, g, b, *_ = case
    lib = compiled.get(impl)
    if impl == "Fortran" and lib is None:
        pytest.skip("gfortran not installed: the Fortran module is not tested")
    n = 20_000
    phi, b = phi[:n].copy(), b[:n].copy()
    phi[50:60], b[50:55] = ps.phi_a, 1e-5            # phi = phi_a: p0 = 0 with cohesion
    z = np.zeros(n)
    ref = _reference(ps, phi, z, b)
    # pressures of other points at rest (without cohesion only phi > phi_c carries load)
    lo = np.where(b > 0.0, ps.phi_a + 0.01, ps.phi_c)
    pv = cr.pressure(lo + (0.70 - lo) * np.random.default_rng(5).random(n), z, b, ps)
    ref["vf"] = cr.volume_fraction(pv, z, b, ps)
    out = _run(impl, lib, phi, z, b, pv, jit.pack(ps))
    for k, col in enumerate(COLS):
        want = ref[col]
        if col == "vf":
            dv = cr.pressure_derivatives(want, z, b, ps)
            with np.errstate(divide="ignore", invalid="ignore"):
                kappa = np.maximum(1.0, pv / (want * dv.dp_dphi))
            _assert_close(impl, col, out[:, k], want, np.abs(want) * np.nan_to_num(kappa,
                                                                                    nan=1.0))
        else:
            # numpy's fused pressure floors |phi - phi_c| at 1e-300: exactly on phi_c at rest
            # without cohesion it returns alpha_QS (1e-300)^eps (down to ~1e-200) for 0, hence
            # an absolute floor far below any physical value
            _assert_close(impl, col, out[:, k], want, np.maximum(np.abs(want), 1e-140))


def test_pressure_at_rest(compiled):
    """gamma_hat = 0: the static limit of the pressure, as numpy (p_QS + p_coh,2, p_coh,1 blend)."""
    for name, mu in SETS:
        ps = cr.parameter_set(name, mu)
        P = jit.pack(ps)
        phi = np.linspace(ps.phi_a + 0.01, 0.70, 101)
        b = np.r_[np.zeros(50), np.logspace(-8, -4, 51)]
        want = cr.pressure(phi, 0.0, b, ps)
        for impl in ("numba", "C", "Fortran"):
            lib = compiled.get(impl)
            if impl == "Fortran" and lib is None:
                continue
            if impl == "numba":
                got = np.array([jit.pressure(x, 0.0, y, P) for x, y in zip(phi, b)])
            else:
                got = _run(impl, lib, phi, np.zeros_like(phi), b, np.ones_like(phi), P)[:, 0]
            np.testing.assert_allclose(got, want, rtol=RTOL, atol=0.0, err_msg=impl)


EXPONENTS = [
    # (what, formula of the exponent in the paper, function of the point giving the power law)
    ("Eq. (7): p_QS ~ (phi - phi_c)^eps", "eps"),
    ("Eq. (8): p_int ~ gamma_hat^(2 eps/(eps + chi))", "m_int"),
    ("Eq. (12): p_coh,2 ~ Bo*^(eps/(eps + chi))", "m_coh"),
    ("Eq. (9): p_inert ~ (phi_c - phi)^-chi", "chi"),
    ("Eq. (15): eta_soft ~ gamma_hat^beta_2", "beta_2"),
    ("Eq. (14): eta_hard - eta_s ~ I^beta_1", "beta_1"),
]


@pytest.mark.parametrize("what,expo", EXPONENTS, ids=[e[1] for e in EXPONENTS])
@pytest.mark.parametrize("impl", ["numba", "C", "Fortran"])
def test_exponents(compiled, impl, what, expo):
    """Every exponent against its formula: doubling the variable of a pure power law.

    Pure single-term states isolate each power law (e.g. phi = phi_c, Bo* = 0 leaves only
    p_int), so p(2x) / p(x) = 2^exponent with the exponent written from the paper's formula
    here (catches 2/3-style integer division or a swapped exponent in C/Fortran).
    """
    lib = compiled.get(impl)
    if impl == "Fortran" and lib is None:
        pytest.skip("gfortran not installed")
    for name, mu in SETS:
        ps = cr.parameter_set(name, mu)
        P = jit.pack(ps)
        eps, chi = ps.eps, ps.chi

        def ev(phi, g, b, col=0):
            phi, g, b = (np.ascontiguousarray(x) for x in np.broadcast_arrays(
                np.atleast_1d(phi).astype(float), g, b))
            return _run(impl, lib, phi, g, b, np.ones_like(phi), P)[:, col]

        x = np.array([1e-6, 1e-4, 1e-2])
        if expo == "eps":       # above phi_c at rest without cohesion: p = alpha_QS s^eps
            ratio, want = ev(ps.phi_c + 2 * x, 0.0, 0.0) / ev(ps.phi_c + x, 0.0, 0.0), eps
        elif expo == "m_int":   # at phi_c without cohesion: p = alpha_int gamma_hat^m
            ratio, want = ev(ps.phi_c, 2 * x, 0.0) / ev(ps.phi_c, x, 0.0), 2 * eps / (eps + chi)
        elif expo == "m_coh":   # at phi_c and rest: p = alpha_coh2 Bo*^(eps/(eps+chi))
            bx = 1e-3 * x
            ratio, want = ev(ps.phi_c, 0.0, 2 * bx) / ev(ps.phi_c, 0.0, bx), eps / (eps + chi)
        elif expo == "chi":     # below phi_c, p_inert << p_int: 1/p - 1/p_int = s^chi/(A g^2)
            s = np.array([0.05, 0.1])
            g = 1e-3
            pint = ps.alpha_int * g ** (2 * eps / (eps + chi))
            inv = 1.0 / ev(ps.phi_c - s, g, 0.0) - 1.0 / pint
            inv2 = 1.0 / ev(ps.phi_c - 2 * s, g, 0.0) - 1.0 / pint
            ratio, want = inv / inv2, -chi   # (s)^chi / (2s)^chi = 2^-chi
        elif expo == "beta_2":  # without the hard term: (eta_s - eta) / (alpha_2 - ...) = (g/g0)^b2
            P2 = jit.pack(dataclasses.replace(ps, alpha_1=0.0))
            g = np.array([1e-3, 1e-2, 0.05])

            def r(gg):
                d = ps.eta_s - _run(impl, lib, np.full(3, 0.6), gg, np.zeros(3), np.ones(3),
                                    P2)[:, 1]
                return d / (ps.alpha_2 - d)

            ratio, want = r(2 * g) / r(g), ps.beta_2
        else:   # beta_1: without the soft term (eta - eta_s) / (alpha_1 - ...) = (I/I_0)^b1
            P2 = jit.pack(dataclasses.replace(ps, alpha_2=0.0))
            g = np.array([1e-4, 1e-3, 1e-2])

            def r(gg):
                o = _run(impl, lib, np.full(3, ps.phi_c + 0.02), gg, np.zeros(3), np.ones(3), P2)
                d = o[:, 1] - ps.eta_s
                return d / (ps.alpha_1 - d), gg / np.sqrt(o[:, 0])

            (r1, i1), (r2, i2) = r(g), r(2 * g)
            ratio, want = (r2 / r1) ** (np.log(2.0) / np.log(i2 / i1)), ps.beta_1
        np.testing.assert_allclose(np.log2(ratio), want, rtol=1e-9, atol=0,
                                   err_msg=f"{impl}, {name} mu={mu}: {what}")


def test_layout_matches_header_and_module(compiled):
    """The cr_params fields of the C header and the Fortran module are jit.FIELDS, in order."""
    h = (INC / "cohesive_rheology.h").read_text()
    struct = re.search(r"typedef struct cr_params \{(.*?)\} cr_params;", h, re.S).group(1)
    c_fields = re.findall(r"double (\w+);", struct)
    assert tuple(c_fields) == jit.FIELDS
    assert jit.FIELDS[:19] == MODEL_CONSTANTS
    assert compiled["C"].crc_sizeof_params() == 8 * jit.N_PARAMS
    f = (INC / "cohesive_rheology.f90").read_text()
    ftype = re.search(r"type, bind\(C\) :: cr_params(.*?)end type", f, re.S).group(1)
    f_fields = re.findall(r"\b(\w+)\b", re.sub(r"real\(c_double\) ::|&", " ", ftype))
    assert tuple(f_fields) == jit.FIELDS
    assert f"#define CR_LAYOUT_VERSION {jit.LAYOUT_VERSION}" in h
    assert f"cr_layout_version = {jit.LAYOUT_VERSION}" in f


def test_derive_matches_pack(compiled):
    """cr_params_derive (C through Fortran) fills the derived entries as pack() does."""
    if compiled.get("Fortran") is None:
        pytest.skip("gfortran not installed")
    for name, mu in SETS:
        P = jit.pack(cr.parameter_set(name, mu))
        Q = P.copy()
        Q[jit.M_INT:] = 0.0
        compiled["Fortran"].crf_derive(_ptr(Q))
        np.testing.assert_allclose(Q, P, rtol=1e-15, atol=0)


def test_pack_refuses_incomplete_set():
    ps = cr.parameter_set("hertz-vdw", mu=0.3)
    with pytest.raises(MissingParameterError, match="phi_c"):
        jit.pack(ps)


def test_pack_layout_values():
    ps = cr.parameter_set("hookean-rognon", mu=0.1)
    P = jit.pack(ps)
    assert P.shape == (jit.N_PARAMS,) and P.dtype == np.float64
    for i, name in enumerate(MODEL_CONSTANTS):
        assert P[i] == (getattr(ps, name) if name in ps.needed_names else 0.0), name
    assert P[jit.ALPHA_3] == 0.0 and P[jit.ALPHA_5] == ps.alpha_5
    assert P[jit.COHESION] == jit.COHESION_ROGNON and P[jit.CONTACT] == jit.CONTACT_HOOKEAN
    assert P[jit.M_INT] == 2 * ps.eps / (ps.eps + ps.chi)
    assert P[jit.LAYOUT] == jit.LAYOUT_VERSION
    assert jit.pack(cr.parameter_set("hertz-vdw", 0.1))[jit.CONTACT] == jit.CONTACT_HERTZ
