"""Kernel-level physics of the built-in DEM (Sec. II of Gu, Chialvo & Sundaresan 2014).

Every check is an analytic result or an exact invariant: restitution of a binary collision,
the saturated vdW force of Eq. (3), the Rognon maximum attraction of Eq. (4), momentum and
energy conservation, the Lees-Edwards velocity jump and contact history across the boundary.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cohesive_rheology.dem import Scene
from cohesive_rheology.dem.builtin import kernels as K
from cohesive_rheology.dem.builtin import advance, kernel_params, make_state

BIG = dict(n_particles=2000, phi=0.3)  # any valid scene; kernels get their own box


def collide(scene: Scene, v_impact: float, L: float = 8.0) -> float:
    """Head-on collision along x at relative speed ``v_impact``; returns e = -v_out / v_in."""
    gap = 0.05
    pos = np.array([[L / 2 - 0.5 - gap / 2, L / 2, L / 2], [L / 2 + 0.5 + gap / 2, L / 2, L / 2]])
    vel = np.array([[v_impact / 2, 0, 0], [-v_impact / 2, 0, 0]])
    st = make_state(scene, pos, vel, box_length=L, gdot=0.0)
    prm = kernel_params(scene)
    acc = np.zeros(K.N_ACC)
    dt = scene.dt
    t_total = gap / v_impact + 3 * scene.t_c * (1 + 1 / max(v_impact, 1e-3) ** 0.2)
    advance(st, prm, dt, int(t_total / dt) + 10, acc)
    dx = st.pos[1, 0] - st.pos[0, 0]
    assert dx > 1.0, "particles still in contact at the end of the collision"
    v_out = st.vel[1, 0] - st.vel[0, 0]
    return v_out / v_impact


def test_hookean_restitution_is_0p7():
    # Sec. II: gamma_n chosen so that e = exp(-gamma_n pi / sqrt(4 k_n/m_eff - gamma_n^2)) = 0.7.
    # The dashpot sees the half-step velocity (as in LAMMPS's velocity Verlet), so e converges
    # at first order in dt: to 1e-3 at t_c/400, within 5e-3 at the default t_c/50.
    fine = Scene(contact="hookean", gamma_hat=1e-3, dt_fraction=1 / 400, **BIG)
    for v in (0.1, 0.01):  # the linear spring-dashpot gives the same e at every impact speed
        assert collide(fine, v) == pytest.approx(0.7, abs=1e-3)
    errs = [abs(collide(fine.replace(dt_fraction=f), 0.1) - 0.7) for f in (1 / 50, 1 / 100)]
    assert errs[0] < 5e-3
    assert 1.5 < errs[0] / errs[1] < 3.0  # first order


def test_gamma_n_formula_inverts_restitution():
    sc = Scene(gamma_hat=1e-3, restitution=0.55, **BIG)
    g, w0sq = sc.gamma_n, sc.k_n / sc.m_eff
    assert math.exp(-g * math.pi / math.sqrt(4 * w0sq - g * g)) == pytest.approx(0.55, rel=1e-12)
    assert Scene(gamma_hat=1e-3, restitution=1.0, **BIG).gamma_n == 0.0


def test_hertz_restitution_depends_on_impact_velocity():
    # Sec. II: Hertz with the same gamma_n / sqrt(k_n/m_eff): e depends on collision velocity;
    # the damping grows as sqrt(delta), so faster impacts dissipate more (e decreases with v).
    sc = Scene(contact="hertz", gamma_hat=1e-3, dt_fraction=1 / 50, **BIG)
    e_slow = collide(sc, 0.001)  # max overlap ~ 0.003 d
    e_fast = collide(sc, 0.03)  # max overlap ~ 0.05 d
    assert 0.0 < e_fast < e_slow < 1.0
    assert e_slow - e_fast > 0.02


def two_at_rest(scene: Scene, separation: float, L: float = 8.0):
    pos = np.array([[L / 2, L / 2, L / 2], [L / 2 + separation, L / 2, L / 2]])
    st = make_state(scene, pos, box_length=L, gdot=0.0)
    return st.force[1, 0]  # on the right particle, +x is repulsive


def test_vdw_saturated_force_at_rest():
    # Eq. (3) saturated at s_min = theta d: F_max = A d^6 / (6 s_min^2 (s_min+2d)^2 (s_min+d)^3)
    # ~ A / (24 theta^2 d) = Bo* k d (Hookean definition of Bo*, Sec. II), to O(theta).
    bond = 1e-3
    sc = Scene(cohesion="vdw", bond=bond, gamma_hat=1e-3, **BIG)
    th = sc.theta
    exact = sc.hamaker / (6 * th**2 * (th + 2) ** 2 * (th + 1) ** 3)
    for gap in (0.5 * sc.s_min, 0.0):  # inside the saturation gap, and touching
        f = two_at_rest(sc, 1.0 + gap)
        assert f == pytest.approx(-exact, rel=1e-12)
        assert f == pytest.approx(-bond, rel=1e-3)
    # at a finite gap, Eq. (3) itself; beyond s_max, nothing
    s = 0.01
    f = two_at_rest(sc, 1.0 + s)
    assert f == pytest.approx(-sc.hamaker / (6 * s**2 * (s + 2) ** 2 * (s + 1) ** 3), rel=1e-12)
    assert two_at_rest(sc, 1.0 + sc.s_max + 1e-3) == 0.0


def test_vdw_inside_overlap_adds_to_contact_force():
    sc = Scene(cohesion="vdw", bond=1e-3, gamma_hat=1e-3, **BIG)
    delta = 2e-3
    f = two_at_rest(sc, 1.0 - delta)
    assert f == pytest.approx(sc.k_n * delta - 1e-3, rel=1e-3)


def test_rognon_maximum_attraction():
    # Eq. (4): static normal force k delta - sqrt(4 k N_A delta); min -N_A at delta = N_A / k.
    bond = 2e-3
    sc = Scene(cohesion="rognon", bond=bond, gamma_hat=1e-3, **BIG)
    na = sc.n_a
    deltas = np.linspace(1e-5, 4 * na, 401)
    forces = np.array([two_at_rest(sc, 1.0 - d) for d in deltas])
    i = int(np.argmin(forces))
    assert forces[i] == pytest.approx(-na, rel=1e-4)
    assert deltas[i] == pytest.approx(na / sc.k_n, rel=0.02)
    assert two_at_rest(sc, 1.0 + 1e-4) == 0.0  # no force out of contact


def random_cluster(n: int, L: float, phi_seed: int, scene: Scene, vscale: float = 0.05):
    from cohesive_rheology.dem.builtin.kernels import random_sequential_packing

    pos, placed = random_sequential_packing(n, L, 0.97, phi_seed, 10**6)  # slight overlaps
    assert placed == n
    rng = np.random.default_rng(phi_seed)
    vel = rng.normal(scale=vscale, size=(n, 3))
    omega = rng.normal(scale=vscale, size=(n, 3))
    return make_state(scene, pos, vel, omega, box_length=L, gdot=0.0)


def test_momentum_conserved_without_shear():
    # Newton's third law pair by pair: total linear momentum is constant to round-off.
    sc = Scene(cohesion="vdw", bond=1e-2, mu=0.5, gamma_hat=1e-3, **BIG)
    st = random_cluster(120, 6.0, 3, sc)
    p0 = st.vel.sum(axis=0).copy()
    acc = np.zeros(K.N_ACC)
    advance(st, kernel_params(sc), sc.dt, 3000, acc)
    scale = np.abs(st.vel).sum()
    assert np.abs(st.vel.sum(axis=0) - p0).max() < 1e-12 * max(scale, 1.0)
    assert st.rebuilds >= 0


def total_energy(st, sc) -> float:
    prm = kernel_params(sc)
    ke = 0.5 * sc.mass * np.sum(st.vel**2) + 0.5 * (sc.mass / 10) * np.sum(st.omega**2)
    return ke + K.elastic_energy(st.pos, st.nl_start, st.nl_j, st.hist, st.L, st.sf[1], prm)


def energy_error(dt_fraction: float, steps: int) -> float:
    sc = Scene(restitution=1.0, mu=0.0, gamma_hat=1e-3, dt_fraction=dt_fraction, **BIG)
    st = random_cluster(60, 4.6, 5, sc, vscale=0.03)
    prm = kernel_params(sc)
    e0 = total_energy(st, sc)
    acc = np.zeros(K.N_ACC)
    worst = 0.0
    chunk = steps // 50
    for _ in range(50):
        advance(st, prm, sc.dt, chunk, acc)
        worst = max(worst, abs(total_energy(st, sc) - e0) / e0)
    return worst


def test_energy_conserved_elastic_frictionless():
    # e = 1, mu = 0, no cohesion, no shear: velocity Verlet keeps the energy of a many-body
    # system without drift over 1e5 steps
    assert energy_error(1 / 50, 100_000) < 2e-3


def collision_energy_error(dt_fraction: float, gap: float, v: float = 0.1, L: float = 8.0) -> float:
    sc = Scene(restitution=1.0, mu=0.0, gamma_hat=1e-3, dt_fraction=dt_fraction, **BIG)
    pos = np.array([[L / 2 - 0.5 - gap / 2, L / 2, L / 2], [L / 2 + 0.5 + gap / 2, L / 2, L / 2]])
    vel = np.array([[v / 2, 0, 0], [-v / 2, 0, 0]])
    st = make_state(sc, pos, vel, box_length=L, gdot=0.0)
    prm = kernel_params(sc)
    acc = np.zeros(K.N_ACC)
    e0 = total_energy(st, sc)
    worst = 0.0
    for _ in range(int((gap / v + 2 * sc.t_c) / sc.dt)):
        advance(st, prm, sc.dt, 1, acc)
        worst = max(worst, abs(total_energy(st, sc) - e0) / e0)
    return worst


def test_energy_error_is_second_order_in_dt():
    # The integrator's order: the largest energy error during an elastic collision, averaged over
    # the phase of the contact onset within a step (17 initial gaps), falls 4x per halving of dt.
    gaps = np.linspace(0.01, 0.05, 17)
    errs = [np.mean([collision_energy_error(f, g) for g in gaps]) for f in (1 / 25, 1 / 50, 1 / 100)]
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.15)
    assert errs[1] / errs[2] == pytest.approx(4.0, rel=0.15)


def test_lees_edwards_velocity_jump_in_relative_velocity():
    # A pair straddling the sheared z boundary feels the same relative velocity (and so the same
    # damping and tangential spring) as the same pair inside the box: v_rel = c_i - c_j + gdot dz.
    sc = Scene(mu=0.5, gamma_hat=0.05, **BIG)
    L = 7.0
    gdot = sc.shear_rate
    acc = np.zeros(K.N_ACC)
    prm = kernel_params(sc)
    rel = np.array([0.3, 0.1, 0.92])  # i - j, overlap ~ 0.02
    # interior
    pj = np.array([3.0, 3.0, 3.0])
    st_in = make_state(sc, np.array([pj + rel, pj]), box_length=L, gdot=gdot)
    # straddling: j just below the top, i's image just above -> i sits at the bottom
    st_b = make_state(sc, np.array([pj + rel, pj]), box_length=L, gdot=gdot)
    st_b.sf[1] = 2.345  # LE offset
    off = st_b.sf[1]
    st_b.pos[1] = [3.0 + off, 3.0, L - 0.4]  # j near the top, shifted by the offset ...
    st_b.pos[0] = [3.0 + rel[0], 3.0 + rel[1], -0.4 + rel[2]]  # ... its image below i
    K.wrap_positions(st_b.pos, L, off)
    assert st_b.pos[0, 2] < 1.0 and st_b.pos[1, 2] > L - 1.0
    st_b.rebuild()
    out = []
    for st in (st_in, st_b):
        K.compute_forces(st.pos, st.vel, st.omega, st.nl_start, st.nl_j, st.hist, st.fl_start,
                         st.fl_j, st.L, st.sf[1], gdot, prm, sc.dt, True, st.force, st.torque,
                         acc, False)
        i_first = 0 if st.pos[0, 2] < st.pos[1, 2] or st is st_in else 0
        out.append((st.force.copy(), st.hist[: st.n_near].copy(), st.torque.copy()))
    (f_in, h_in, t_in), (f_b, h_b, t_b) = out
    np.testing.assert_allclose(f_b, f_in, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(t_b, t_in, rtol=1e-10, atol=1e-14)
    assert np.abs(h_in).sum() > 0
    np.testing.assert_allclose(np.abs(h_b).sum(), np.abs(h_in).sum(), rtol=1e-10)
    # the damping part of the normal force sees the jump: with gdot = 0 the force differs
    st0 = make_state(sc, np.array([pj + rel, pj]), box_length=L, gdot=0.0)
    assert not np.allclose(st0.force, f_in, rtol=1e-6)


def bonded_pair_run(z0: float, L: float, sc: Scene, t_end: float):
    gdot = sc.shear_rate
    rel = np.array([0.2, 0.0, 0.97])
    pj = np.array([2.0, 3.0, z0])
    vel = np.array([[0.0, 0.0, 0.03], [0.0, 0.0, 0.03]])
    st = make_state(sc, np.array([pj + rel, pj]), vel, box_length=L, gdot=gdot)
    prm = kernel_params(sc)
    acc = np.zeros(K.N_ACC)
    dt = sc.dt
    hist_mag, seps, crossed = [], [], False
    nchunks = 60
    for _ in range(nchunks):
        zb = st.pos[:, 2].copy()
        advance(st, prm, dt, int(t_end / dt / nchunks), acc)
        crossed |= bool(np.any(np.abs(st.pos[:, 2] - zb) > L / 2))
        hist_mag.append(np.linalg.norm(st.hist[: st.n_near], axis=1).max())
        dx, dy, dz = K.min_image(*(st.pos[0] - st.pos[1]), L, st.sf[1])
        seps.append(math.sqrt(dx * dx + dy * dy + dz * dz))
    return np.array(hist_mag), np.array(seps), crossed, st


def test_contact_history_survives_boundary_crossing_and_rewrap():
    # A vdW-bonded doublet drifts across the sheared z boundary while the LE shift wraps around
    # several times; its tangential spring evolves exactly as for the same doublet in the interior.
    sc = Scene(cohesion="vdw", bond=0.05, mu=0.3, gamma_hat=0.05, **BIG)
    L = 6.0
    t_end = 60.0  # offset gdot L t = 18 > 2 L: at least two re-wraps
    h_in, s_in, crossed_in, _ = bonded_pair_run(1.0, L, sc, t_end)
    h_b, s_b, crossed_b, st = bonded_pair_run(L - 1.2, L, sc, t_end)
    assert not crossed_in and crossed_b
    assert np.all(s_in < 1.0) and np.all(s_b < 1.0), "doublet broke apart"
    assert h_in.min() > 0.0
    np.testing.assert_allclose(h_b, h_in, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(s_b, s_in, rtol=1e-9)


def test_neighbor_list_matches_brute_force_under_shear():
    # The O(N) cell search finds every pair within r_list, across the LE boundary too: those
    # closer than r_near = d + skin in the near list, the others in the far list.
    sc = Scene(gamma_hat=0.05, cohesion="vdw", bond=1e-3, **BIG)
    rng = np.random.default_rng(7)
    L = 5.3
    pos = rng.random((300, 3)) * L
    st = make_state(sc, pos, box_length=L, gdot=sc.shear_rate)
    assert st.r_near == pytest.approx(sc.diameter + st.skin) and st.r_near < st.r_list
    for off in (0.0, 1.234, 4.9):
        st.sf[1] = off
        st.rebuild()
        near = set()
        far = set()
        for i in range(st.n):
            for k in range(st.nl_start[i], st.nl_start[i + 1]):
                near.add((i, int(st.nl_j[k])))
            for k in range(st.fl_start[i], st.fl_start[i + 1]):
                far.add((i, int(st.fl_j[k])))
        brute_near = set()
        brute_far = set()
        for i in range(st.n):
            for j in range(i + 1, st.n):
                dx, dy, dz = K.min_image(*(st.pos[i] - st.pos[j]), L, off)
                r2 = dx * dx + dy * dy + dz * dz
                if r2 < st.r_near**2:
                    brute_near.add((i, j))
                elif r2 < st.r_list**2:
                    brute_far.add((i, j))
        assert near == brute_near and far == brute_far and far


def test_list_rebuild_carries_history_and_orders_rows_by_distance():
    # A rebuild keeps each surviving pair's spring (contact history, Sec. II) and orders every
    # row by distance (touching pairs first); pairs new to the list start without a spring.
    sc = Scene(gamma_hat=0.05, cohesion="vdw", bond=1e-3, **BIG)
    rng = np.random.default_rng(11)
    L = 5.3
    st = make_state(sc, rng.random((300, 3)) * L, box_length=L, gdot=sc.shear_rate)
    m = st.n_near
    st.hist[:m] = rng.normal(size=(m, 3))
    old = {(i, int(st.nl_j[k])): st.hist[k].copy()
           for i in range(st.n) for k in range(st.nl_start[i], st.nl_start[i + 1])}
    st.pos += rng.normal(scale=0.02, size=st.pos.shape)  # small moves: most pairs survive
    K.wrap_positions(st.pos, L, 0.0)
    st.rebuild()
    kept = 0
    for i in range(st.n):
        r2 = []
        for k in range(st.nl_start[i], st.nl_start[i + 1]):
            j = int(st.nl_j[k])
            dx, dy, dz = K.min_image(*(st.pos[i] - st.pos[j]), L, st.sf[1])
            r2.append(dx * dx + dy * dy + dz * dz)
            if (i, j) in old:
                np.testing.assert_array_equal(st.hist[k], old[(i, j)])
                kept += 1
            else:
                assert np.all(st.hist[k] == 0.0)
        assert all(a <= b for a, b in zip(r2, r2[1:]))
    assert kept > 0.8 * len(old)
