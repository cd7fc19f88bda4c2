"""Chute solver under refinement, on the branch reached from rest, against its quadrature.

Three cases (docs/validation/continuum.md, "Refinement"): noncohesive (hertz-vdw, 24 deg), Hertz
cohesive (hertz-vdw, Bo* = 4e-6, 20 deg: a creeping plug) and Hookean cohesive (hookean-vdw,
mu = 0.1, Bo* = 4e-6, 20 deg: the stress ratio at fixed p falls, then rises with the rate, so the
rate jumps at the yield depth). The reference is ``chute_quadrature`` of the same regularised model.
"""

import math

import numpy as np
import pytest

pytest.importorskip("fipy")

import cohesive_rheology as cr  # noqa: E402
from cohesive_rheology.continuum import chute_quadrature, solve_chute  # noqa: E402
from cohesive_rheology.continuum._local import tau_at_pressure  # noqa: E402
from cohesive_rheology.continuum.chute_reference import (  # noqa: E402
    bagnold_parameter_set,
)

GEOM = dict(depth=0.04, diameter=1e-3, density=2500.0)
CASES = {
    "noncohesive": ("hertz-vdw", dict(stiffness=1e7, bond=0.0, theta_deg=24.0)),
    "hertz-cohesive": ("hertz-vdw", dict(stiffness=1e7, bond=4e-6, theta_deg=20.0)),
    "hookean-cohesive": ("hookean-vdw", dict(stiffness=1e4, bond=4e-6, theta_deg=20.0)),
}


def _refine(case, ns, n_nodes):
    name, kw = CASES[case]
    ps = cr.parameter_set(name, mu=0.1)
    kw = {**GEOM, **kw}
    rs = [solve_chute(ps, n_cells=n, **kw) for n in ns]
    zs = np.concatenate([r.z for r in rs])
    order = np.argsort(zs)
    q = chute_quadrature(ps, z_out=zs[order], n_nodes=n_nodes, **kw)
    uq = np.empty_like(zs)
    uq[order] = q.u_hat
    out, k = [], 0
    for r in rs:
        ref = uq[k:k + r.z.size]
        k += r.z.size
        out.append(float(np.max(np.abs(r.u_hat - ref)) / np.max(ref)))
    return rs, q, np.array(out)


# expected orders: 1.5 where the free surface shears (gamma ~ sqrt(H - z), singular derivative),
# 2 with a plug on top (smooth, or a rate jump placed on the local law)
EXPECTED = {"noncohesive": 1.5, "hertz-cohesive": 2.0, "hookean-cohesive": 2.0}


@pytest.mark.parametrize("case", list(CASES))
def test_chute_refinement_and_quadrature_agreement(case):
    rs, q, err = _refine(case, (50, 100, 200), 600)
    orders = np.log2(err[:-1] / err[1:])
    assert np.all(np.diff(err) < 0), err                       # monotone
    assert np.all(orders > EXPECTED[case] - 0.3), orders
    assert err[-1] < 1e-4                                        # agreement at 200 cells
    d = [r.plug_depth() for r in rs]
    if case == "noncohesive":
        assert d == [0.0, 0.0, 0.0]
    else:
        assert d[-1] == pytest.approx(q.plug_depth(), rel=1e-2)
        # the plug depth stops moving with the mesh
        assert abs(d[2] - d[1]) < 0.5 * abs(d[1] - d[0])
    for r in rs:
        assert r.info["branch"].startswith("from rest")
        assert r.info["steady_residual"] < r.info["steady_tol"]


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_chute_refinement_full_range(case):
    # N = 50 ... 1600: every mesh converges (the rate residual does not grow with N) and the
    # error falls monotonically, at the expected order over the range (the local order
    # scatters: data/continuum_refinement_chute.csv, docs/validation/continuum.md)
    ns = (50, 100, 200, 400, 800, 1600)
    rs, q, err = _refine(case, ns, 4800)
    assert np.all(np.diff(err) < 0), err
    assert np.log2(err[0] / err[-1]) / (len(ns) - 1) > EXPECTED[case] - 0.3, err
    assert all(r.info["steady_residual"] < r.info["steady_tol"] for r in rs)


def test_hookean_chute_holds_the_branch_from_rest():
    # at every point the rate is the smallest root of tau_r(p, gamma) = tan(theta) p: below it
    # the stress stays below tan(theta) p (checked on a dense scan, independently of the solver)
    name, kw = CASES["hookean-cohesive"]
    ps = cr.parameter_set(name, mu=0.1)
    r = solve_chute(ps, n_cells=60, **{**GEOM, **kw})
    t = math.tan(math.radians(kw["theta_deg"]))
    g_reg = r.info["gamma_reg_hat"]
    jumps = r.info["rate_jumps_z_hat"]
    assert len(jumps) == 1                       # one rate jump, at the yield depth
    assert r.plug_depth() / 1e-3 == pytest.approx(40.0 - jumps[0], rel=2e-2)
    for p, g in zip(r.p_hat[::3], r.gamma_hat[::3]):
        below = np.geomspace(g_reg * 1e-2, g * (1 - 1e-6), 400)
        assert np.all(tau_at_pressure(p, below, kw["bond"], ps, g_reg) < t * p)
        assert tau_at_pressure(p, np.array([g, g]), kw["bond"], ps, g_reg)[0] == \
            pytest.approx(t * p, rel=1e-9)


def test_point_rate_in_the_top_cell():
    # Bagnold: gamma(z) = I_theta sqrt(g cos(theta) phi (H - z)) exactly; the point value at the
    # top cell centre (an average of face and surface rates was 29 % low there)
    bag = bagnold_parameter_set(cr.parameter_set("hertz-vdw", mu=0.1))
    r = solve_chute(bag, n_cells=40, theta_deg=24.0, stiffness=1e7, **GEOM)
    eta_s, a1, i0, b1, phi_c, chi, a_in = bag.require(
        "eta_s", "alpha_1", "I_0", "beta_1", "phi_c", "chi", "alpha_inert")
    tt = math.tan(math.radians(24.0))
    inert = i0 * ((tt - eta_s) / (eta_s + a1 - tt)) ** (1 / b1)
    phi = phi_c - (a_in * inert ** 2) ** (1 / chi)
    gc = r.info["g_hat"] * math.cos(math.radians(24.0))
    exact = inert * np.sqrt(gc * phi * (40.0 - r.z_hat))
    np.testing.assert_allclose(r.gamma_hat, exact, rtol=1e-3)
    np.testing.assert_allclose(r.phi, phi, rtol=1e-6)
    np.testing.assert_allclose(r.p_hat, gc * phi * (40.0 - r.z_hat), rtol=1e-6)


KW = dict(theta_deg=24.0, stiffness=1e7, n_cells=20, **GEOM)


@pytest.mark.parametrize("bad, name, exc", [
    (dict(bond=2.0), "bond", ValueError),
    (dict(regularization=-1.0), "regularization", ValueError),
    (dict(depth=1000.0), "depth", ValueError),
    (dict(stiffness=1e-3), "stiffness", ValueError),
    (dict(n_cells=True), "n_cells", TypeError),
    (dict(theta_deg=True), "theta_deg", TypeError),
    (dict(bond="1e-6"), "bond", TypeError),
    (dict(n_cells=20.0), "n_cells", TypeError),
])
def test_chute_refuses_bad_input_naming_it(bad, name, exc):
    ps = cr.parameter_set("hertz-vdw", mu=0.1)
    with pytest.raises(exc, match=name):
        solve_chute(ps, **{**KW, **bad})
    if name not in ("n_cells",):
        with pytest.raises(exc, match=name):
            chute_quadrature(ps, **{k: v for k, v in {**KW, **bad}.items() if k != "n_cells"})
