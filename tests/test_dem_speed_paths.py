"""The fast paths of the built-in DEM's pair loop against a plain reference.

``_kernels._pair_forces`` evaluates the pair forces in three stages (a branch-free scan of the
list in chunks, SIMD loops over blocks of touching pairs and of vdW pairs, scatter), which
sums the contributions in another order than one scalar loop over the pairs.  Here the
scalar loop of the previous engine version (the contact law of Eqs. (1)-(2), vdW Eq. (3),
Rognon Eq. (4), Lees-Edwards velocity jump) over one list of all pairs is the reference for
the near list (contact and vdW paths) plus the far list (vdW only): on sheared dense states,
with pairs straddling the Lees-Edwards boundary, forces, torques and the virial must agree to
round-off and the springs (contact history) bit for bit.  The far list must hold no touching
pair at any step (the rebuild criterion, ``_kernels.build_neighbor_list``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from cohesive_rheology.dem import Scene
from cohesive_rheology.dem.builtin import kernels as K
from cohesive_rheology.dem.builtin import DEMState, advance, kernel_params, prepare


@njit(error_model="numpy", fastmath={"contract"})
def reference_pair_forces(pos, vel, omega, nl_start, nl_j, hist, L, offset, gdot, prm, dt,
                          update_hist, force, torque, acc, do_acc):
    """One scalar loop over the pairs: the engine's pair loop up to commit 0b0690a, verbatim
    (``force`` and ``torque`` are added to)."""
    n = pos.shape[0]
    d = prm[K.P_DIAM]
    rad = 0.5 * d
    kn = prm[K.P_KN]
    kt = prm[K.P_KT]
    gn_meff = prm[K.P_GN] * prm[K.P_MEFF]
    mu = prm[K.P_MU]
    hertz = prm[K.P_HERTZ] > 0.5
    coh = int(prm[K.P_COH])
    ham = prm[K.P_HAM]
    s_min = prm[K.P_SMIN]
    s_max = prm[K.P_SMAX]
    n_a = prm[K.P_NA]
    rc = d
    if coh == K.COH_VDW and ham > 0.0:
        rc = d + s_max
    rc2 = rc * rc
    d6 = d * d * d * d * d * d
    max_delta = 0.0
    s00 = 0.0
    s01 = 0.0
    s02 = 0.0
    s10 = 0.0
    s11 = 0.0
    s12 = 0.0
    s20 = 0.0
    s21 = 0.0
    s22 = 0.0
    for i in range(n):
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        fxi = 0.0
        fyi = 0.0
        fzi = 0.0
        txi = 0.0
        tyi = 0.0
        tzi = 0.0
        for k in range(nl_start[i], nl_start[i + 1]):
            j = nl_j[k]
            dx, dy, dz = K.min_image(xi - pos[j, 0], yi - pos[j, 1], zi - pos[j, 2], L, offset)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= rc2:
                if update_hist:  # not touching: no spring (a plain store is cheaper than a test)
                    hist[k, 0] = 0.0
                    hist[k, 1] = 0.0
                    hist[k, 2] = 0.0
                continue
            r = math.sqrt(r2)
            rinv = 1.0 / r
            nx = dx * rinv
            ny = dy * rinv
            nz = dz * rinv
            delta = d - r
            fn = 0.0
            ftx = 0.0
            fty = 0.0
            ftz = 0.0
            if delta > 0.0:
                if delta > max_delta:
                    max_delta = delta
                vrx = vel[i, 0] - vel[j, 0] + gdot * dz
                vry = vel[i, 1] - vel[j, 1]
                vrz = vel[i, 2] - vel[j, 2]
                vn = vrx * nx + vry * ny + vrz * nz
                fac = 1.0
                if hertz:
                    fac = math.sqrt(0.25 * delta * d)
                fc = fac * (kn * delta - gn_meff * vn)  # Eq. (1), along n (on i)
                wsx = rad * (omega[i, 0] + omega[j, 0])
                wsy = rad * (omega[i, 1] + omega[j, 1])
                wsz = rad * (omega[i, 2] + omega[j, 2])
                # tangential velocity at the contact point: v_t - (w_sum x n)
                vtx = vrx - vn * nx - (wsy * nz - wsz * ny)
                vty = vry - vn * ny - (wsz * nx - wsx * nz)
                vtz = vrz - vn * nz - (wsx * ny - wsy * nx)
                hx = hist[k, 0]
                hy = hist[k, 1]
                hz = hist[k, 2]
                if update_hist:
                    hx += vtx * dt
                    hy += vty * dt
                    hz += vtz * dt
                hn = hx * nx + hy * ny + hz * nz  # keep u_t in the tangent plane
                hx -= hn * nx
                hy -= hn * ny
                hz -= hn * nz
                ktf = fac * kt
                ftx = -ktf * hx  # Eq. (2), gamma_t = 0
                fty = -ktf * hy
                ftz = -ktf * hz
                ft2 = ftx * ftx + fty * fty + ftz * ftz
                fmax = mu * abs(fc)
                if ft2 > fmax * fmax:
                    ft = math.sqrt(ft2)
                    sc = fmax / ft
                    hx *= sc
                    hy *= sc
                    hz *= sc
                    ftx *= sc
                    fty *= sc
                    ftz *= sc
                if update_hist:
                    hist[k, 0] = hx
                    hist[k, 1] = hy
                    hist[k, 2] = hz
                fn = fc
                if coh == K.COH_ROGNON:
                    fn -= math.sqrt(4.0 * kn * n_a * delta)  # Eq. (4)
                # torque on i and on j: -R n x F_t (F_t acting on i)
                tqx = -rad * (ny * ftz - nz * fty)
                tqy = -rad * (nz * ftx - nx * ftz)
                tqz = -rad * (nx * fty - ny * ftx)
                txi += tqx
                tyi += tqy
                tzi += tqz
                torque[j, 0] += tqx
                torque[j, 1] += tqy
                torque[j, 2] += tqz
            else:
                if update_hist:
                    hist[k, 0] = 0.0
                    hist[k, 1] = 0.0
                    hist[k, 2] = 0.0
            if coh == K.COH_VDW:
                s = r - d
                if s < s_max:
                    if s < s_min:
                        s = s_min
                    a = s + 2.0 * d
                    b = s + d
                    fn -= ham * d6 / (6.0 * s * s * a * a * b * b * b)  # Eq. (3)
            fx = fn * nx + ftx
            fy = fn * ny + fty
            fz = fn * nz + ftz
            fxi += fx
            fyi += fy
            fzi += fz
            force[j, 0] -= fx
            force[j, 1] -= fy
            force[j, 2] -= fz
            if do_acc:
                s00 += dx * fx
                s01 += dx * fy
                s02 += dx * fz
                s10 += dy * fx
                s11 += dy * fy
                s12 += dy * fz
                s20 += dz * fx
                s21 += dz * fy
                s22 += dz * fz
        force[i, 0] += fxi
        force[i, 1] += fyi
        force[i, 2] += fzi
        torque[i, 0] += txi
        torque[i, 1] += tyi
        torque[i, 2] += tzi
    if do_acc:
        acc[0] += s00
        acc[1] += s01
        acc[2] += s02
        acc[3] += s10
        acc[4] += s11
        acc[5] += s12
        acc[6] += s20
        acc[7] += s21
        acc[8] += s22
    return max_delta


BASE = Scene(phi=0.62, gamma_hat=0.05, mu=0.3, contact="hookean", cohesion="vdw", bond=2e-3,
             n_particles=300, seed=3)


@pytest.fixture(scope="module")
def sheared():
    """A dense cohesive packing sheared for 600 steps (springs loaded, LE offset nonzero),
    with random spins and extra random velocities so that every term of Eq. (2) acts."""
    st = prepare(BASE)
    advance(st, kernel_params(BASE), BASE.dt, 600, np.zeros(K.N_ACC), 4)
    rng = np.random.default_rng(5)
    st.vel += rng.normal(scale=0.01, size=st.vel.shape)
    st.omega += rng.normal(scale=0.02, size=st.omega.shape)
    return st


def _pairs_across_le_boundary(st: DEMState) -> int:
    """Touching pairs whose minimum image crosses the sheared (z) boundary."""
    n = 0
    for i in range(st.n):
        for k in range(st.nl_start[i], st.nl_start[i + 1]):
            j = st.nl_j[k]
            raw = st.pos[i, 2] - st.pos[j, 2]
            dx, dy, dz = K.min_image(*(st.pos[i] - st.pos[j]), st.L, st.sf[1])
            if abs(raw) > st.L / 2 and dx * dx + dy * dy + dz * dz < st.diam**2:
                n += 1
    return n


def merged_list(st):
    """One CSR list of all pairs (each row: its near pairs, then its far pairs; far springs
    zero) and the index of every near pair in it."""
    start = [0]
    js = []
    hs = []
    where = np.empty(st.n_near, np.int64)
    for i in range(st.n):
        a, b = st.nl_start[i], st.nl_start[i + 1]
        where[a:b] = len(js) + np.arange(b - a)
        js.extend(st.nl_j[a:b])
        hs.extend(st.hist[a:b])
        fa, fb = st.fl_start[i], st.fl_start[i + 1]
        js.extend(st.fl_j[fa:fb])
        hs.extend(np.zeros((fb - fa, 3)))
        start.append(len(js))
    return (np.array(start, np.int64), np.array(js, np.int64), np.array(hs).reshape(-1, 3), where)


def reference_on_both_lists(st, prm, dt, update_hist, f, t, a, do_acc):
    """The scalar reference over the near and far pairs of ``st`` in one list; returns the
    overlap, the near pairs' springs and the far pairs' springs (must stay zero)."""
    start, js, h, where = merged_list(st)
    md = reference_pair_forces(st.pos, st.vel, st.omega, start, js, h, st.L, st.sf[1], st.gdot,
                               prm, dt, update_hist, f, t, a, do_acc)
    far = np.ones(h.shape[0], bool)
    far[where] = False
    return md, h[where], h[far]


def _both(st, scene, update_hist):
    prm = kernel_params(scene)
    out = []
    f = np.zeros_like(st.force)
    t = np.zeros_like(st.torque)
    a = np.zeros(K.N_ACC)
    md, h, hfar = reference_on_both_lists(st, prm, scene.dt, update_hist, f, t, a, True)
    assert not np.any(hfar)
    out.append((f, t, h, a, md))
    f = np.zeros_like(st.force)
    t = np.zeros_like(st.torque)
    a = np.zeros(K.N_ACC)
    h = st.hist.copy()
    md = K.compute_forces(st.pos, st.vel, st.omega, st.nl_start, st.nl_j, h, st.fl_start,
                          st.fl_j, st.L, st.sf[1], st.gdot, prm, scene.dt, update_hist, f, t, a,
                          True)
    out.append((f, t, h[:st.n_near], a, md))
    return out


@pytest.mark.parametrize("variant", [dict(), dict(contact="hertz"), dict(cohesion="none", bond=0.0),
                                     dict(cohesion="rognon")])
@pytest.mark.parametrize("update_hist", [True, False])
def test_blocked_pair_loop_equals_scalar_reference(sheared, variant, update_hist):
    scene = BASE.replace(**variant)
    assert sheared.sf[1] != 0.0 and _pairs_across_le_boundary(sheared) > 0
    assert sheared.n_far > sheared.n  # the far list is exercised
    (f0, t0, h0, a0, m0), (f1, t1, h1, a1, m1) = _both(sheared, scene, update_hist)
    assert np.count_nonzero(np.any(h0 != 0.0, axis=1)) > sheared.n  # springs
    np.testing.assert_allclose(f1, f0, rtol=0, atol=1e-12 * np.abs(f0).max())
    np.testing.assert_allclose(t1, t0, rtol=0, atol=1e-12 * np.abs(t0).max())
    np.testing.assert_allclose(a1, a0, rtol=0, atol=1e-12 * np.abs(a0).max())
    np.testing.assert_array_equal(h1, h0)
    assert m1 == m0 > 0.0


def test_time_loop_keeps_pair_rows_in_step_with_rebuilds(sheared):
    # run_steps rebuilds the list on its own and must rebuild the row of every pair with it:
    # the forces it leaves behind equal a fresh evaluation at the final positions (elastic
    # contacts, e = 1: the forces do not depend on the velocities kicked after them).
    scene = BASE.replace(restitution=1.0)
    st = DEMState.from_arrays(scene, sheared.arrays())
    prm = kernel_params(scene)
    st.rebuilds = 0
    advance(st, prm, scene.dt, 400, np.zeros(K.N_ACC), 4)
    assert st.rebuilds >= 2
    assert st.n_far > st.n
    f = np.zeros_like(st.force)
    t = np.zeros_like(st.torque)
    reference_on_both_lists(st, prm, scene.dt, False, f, t, np.zeros(K.N_ACC), False)
    np.testing.assert_allclose(st.force, f, rtol=0, atol=1e-9 * np.abs(f).max())
    np.testing.assert_allclose(st.torque, t, rtol=0, atol=1e-9 * np.abs(t).max())


@njit(error_model="numpy", fastmath={"contract"})
def _closest_far_pair(pos, fl_start, fl_j, L, offset):
    r2min = np.inf
    for i in range(pos.shape[0]):
        for k in range(fl_start[i], fl_start[i + 1]):
            j = fl_j[k]
            dx, dy, dz = K.min_image(pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1],
                                     pos[i, 2] - pos[j, 2], L, offset)
            r2min = min(r2min, dx * dx + dy * dy + dz * dz)
    return math.sqrt(r2min)


@pytest.mark.parametrize("gamma_hat", [0.05, 0.1])
def test_far_pairs_never_touch_between_builds(sheared, gamma_hat):
    # the far list (pairs beyond d + skin at the build) has no contact path: the rebuild
    # criterion must keep every far pair apart (r >= d) at every step until the next build,
    # also at a shear rate where the affine term of the criterion dominates
    scene = BASE.replace(gamma_hat=gamma_hat)
    st = DEMState.from_arrays(scene, sheared.arrays())
    st.gdot = scene.shear_rate
    prm = kernel_params(scene)
    rmin = np.inf
    st.rebuilds = 0
    for _ in range(300):
        advance(st, prm, scene.dt, 1, np.zeros(K.N_ACC), 1)
        rmin = min(rmin, _closest_far_pair(st.pos, st.fl_start, st.fl_j, st.L, st.sf[1]))
    assert st.rebuilds >= 3 and st.n_far > st.n
    assert rmin >= st.diam, rmin


def test_pair_rows():
    start = np.array([0, 2, 2, 5, 6], np.int64)
    pi = np.full(8, -1, np.int64)
    K.pair_rows(start, 4, pi)
    np.testing.assert_array_equal(pi[:6], [0, 0, 2, 2, 2, 3])
    with pytest.raises(ValueError):
        K.pair_rows(start, 4, np.zeros(5, np.int64))  # shorter than the list
