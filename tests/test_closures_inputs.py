"""Input validation of every closure entry point: exact bounds in the messages, bools and
non-numbers refused with a TypeError that names the argument."""

from __future__ import annotations

import re

import numpy as np
import pytest

import cohesive_rheology as cr
from cohesive_rheology import closures as C

PS = cr.parameter_set("hertz-vdw", mu=0.1)

STATE_FUNCTIONS = [cr.pressure, cr.stress_ratio, cr.shear_stress, cr.inertial_number, cr.regime,
                   cr.pressure_derivatives, cr.stress_derivatives, cr.pressure_terms,
                   cr.pressure_shares, cr.well_posedness]


def _call(f, phi=0.6, gamma_hat=1e-3, bond=0.0, params=PS, **kw):
    return f(phi, gamma_hat, bond, params, **kw)


@pytest.mark.parametrize("f", STATE_FUNCTIONS)
def test_phi_message_states_the_bound_it_applies(f):
    with pytest.raises(ValueError) as exc:
        _call(f, phi=cr.PHI_MAX)
    bound = float(re.search(r"0 < phi < ([0-9.eE+-]+)", str(exc.value)).group(1))
    assert bound == cr.PHI_MAX == np.pi / np.sqrt(18.0)
    # just below the stated bound is accepted, just above is not
    _call(f, phi=np.nextafter(bound, 0.0))
    with pytest.raises(ValueError, match="phi"):
        _call(f, phi=np.nextafter(bound, 1.0))
    with pytest.raises(ValueError, match="phi"):
        _call(f, phi=0.74049)      # above pi/sqrt(18) = 0.7404805 although below 0.7405


def test_static_limit_phi_message_exact():
    with pytest.raises(ValueError, match=re.escape(repr(cr.PHI_MAX))):
        cr.static_limit(0.74049, 0.0, PS)


@pytest.mark.parametrize("f", STATE_FUNCTIONS)
@pytest.mark.parametrize("arg", ["phi", "gamma_hat", "bond"])
@pytest.mark.parametrize("value", [True, False, np.bool_(True), np.array([True, False])])
def test_bools_refused_naming_the_argument(f, arg, value):
    with pytest.raises(TypeError, match=rf"^{arg} must be a real number"):
        _call(f, **{arg: value})
    with pytest.raises(TypeError, match=rf"^{arg} "):
        _call(f, check=False, **{arg: value})   # a type error is never skipped


@pytest.mark.parametrize("f", STATE_FUNCTIONS)
@pytest.mark.parametrize("arg", ["phi", "gamma_hat", "bond"])
@pytest.mark.parametrize("value", ["0.6", None, [0.5, None], object()])
def test_non_numbers_refused_naming_the_argument(f, arg, value):
    with pytest.raises(TypeError, match=rf"^{arg} must be a real number"):
        _call(f, **{arg: value})


@pytest.mark.parametrize("f", STATE_FUNCTIONS)
@pytest.mark.parametrize("params", [None, "hertz-vdw", {"phi_c": 0.6}])
def test_params_must_be_a_parameter_set(f, params):
    with pytest.raises(TypeError, match=r"^params must be a ParameterSet"):
        _call(f, params=params)


def test_inverse_and_static_refuse_bools_and_strings():
    with pytest.raises(TypeError, match="^p_hat must be a real number"):
        cr.volume_fraction(True, 1e-3, 0.0, PS)
    with pytest.raises(TypeError, match="^gamma_hat must be a real number"):
        cr.volume_fraction(1e-3, "fast", 0.0, PS)
    with pytest.raises(TypeError, match="^bond must be a real number"):
        cr.static_limit(0.6, False, PS)
    with pytest.raises(TypeError, match="^params must be a ParameterSet"):
        cr.volume_fraction(1e-3, 1e-3, 0.0, None)


@pytest.mark.parametrize("f", STATE_FUNCTIONS + [cr.volume_fraction])
def test_bond_message_states_the_range(f):
    first = 1e-3 if f is cr.volume_fraction else 0.6
    with pytest.raises(ValueError, match=re.escape(f"0 <= bond <= {C.BOND_MAX!r} (modified "
                                                   "Bond number Bo*")):
        f(first, 1e-3, 1.5, PS)
    if f is not cr.volume_fraction:
        f(first, 1e-3, C.BOND_MAX, PS)


@pytest.mark.parametrize("f", [cr.stress_ratio, cr.stress_derivatives, cr.volume_fraction,
                               cr.well_posedness])
def test_rate_message_states_the_bounds(f):
    text = re.escape(f"gamma_hat == 0 (at rest: the static limit) or {C.GAMMA_HAT_MIN!r} <= "
                     f"gamma_hat <= {C.GAMMA_HAT_MAX!r}")
    first = 1e-3 if f is cr.volume_fraction else 0.6
    for bad in (1e-150, -1e-3, 150.0, np.nan):
        with pytest.raises(ValueError, match=text):
            f(first, bad, 0.0, PS)
    with pytest.raises(ValueError, match=re.escape(f"0 <= gamma_hat <= {C.GAMMA_HAT_MAX!r}")):
        cr.pressure(0.6, 150.0, 0.0, PS)


@pytest.mark.parametrize("mu", [0.1, 0.3, 0.5])
def test_stress_derivatives_mixed_bond_array_matches_scalars_at_phi_c(mu):
    """A Bo* = 0 point evaluated in one array with cohesive points gives its scalar value.

    At phi = phi_c with eps < 1 (Table I, mu = 0.3 and 0.5) dp/dphi is infinite; the cohesive
    term of a neighbouring point must not turn the noncohesive point's derivative into NaN.
    """
    ps = cr.parameter_set("hookean-vdw", mu=mu)
    phi = np.array([ps.phi_c, ps.phi_c, 0.58, 0.58])
    bond = np.array([0.0, 5e-5, 0.0, 5e-5])
    arr = cr.stress_derivatives(phi, 1e-3, bond, ps)
    for i in range(phi.size):
        one = cr.stress_derivatives(float(phi[i]), 1e-3, float(bond[i]), ps)
        for name, a, s in zip(arr._fields, arr, one):
            assert not np.isnan(a[i]), (name, i)
            assert a[i] == pytest.approx(s, rel=1e-14, abs=0.0) or a[i] == s, (name, i)
