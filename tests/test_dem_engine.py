"""The built-in engine end to end: preparation, regimes on short runs, checkpoints, errors."""

from __future__ import annotations

import numpy as np
import pytest

from cohesive_rheology.dem import Scene, run
from cohesive_rheology.dem.builtin import DEMBlowUpError, RunInterrupted, prepare
from cohesive_rheology.dem.builtin import kernels as K


def short(phi, gamma_hat, strain=3.0, avg=1.5, n=250, **kw):
    return run(Scene(phi=phi, gamma_hat=gamma_hat, n_particles=n, seed=1, **kw),
               strain=strain, average_strain=avg, progress=False)


def test_preparation_reaches_target_phi_without_large_overlaps():
    for phi in (0.45, 0.66):
        sc = Scene(phi=phi, gamma_hat=1e-3, n_particles=250, seed=4)
        st = prepare(sc)
        assert st.L == pytest.approx(sc.box_length)
        assert np.all((st.pos >= 0) & (st.pos < st.L))
        counts = np.zeros(st.n, np.int64)
        nc, _, _, sum_ov = K.contact_statistics(st.pos, st.nl_start, st.nl_j, st.L, 0.0, 1.0, counts)
        mean_ov = sum_ov / nc if nc else 0.0
        assert mean_ov < (1e-3 if phi < 0.6 else 0.05)
        assert np.all(st.vel == 0.0)  # shear starts from the linear profile


def test_preparation_is_seeded():
    a = prepare(Scene(phi=0.55, gamma_hat=1e-3, n_particles=100, seed=3))
    b = prepare(Scene(phi=0.55, gamma_hat=1e-3, n_particles=100, seed=3))
    c = prepare(Scene(phi=0.55, gamma_hat=1e-3, n_particles=100, seed=4))
    np.testing.assert_array_equal(a.pos, b.pos)
    assert not np.allclose(a.pos, c.pos)


def test_preparation_numbers_particles_cell_by_cell():
    # prepare() renumbers the packing cell by cell (memory locality of the pair loop); the
    # numbering must be a permutation of the packing and leave the cell keys non-decreasing
    from cohesive_rheology.dem.builtin import spatial_order

    sc = Scene(phi=0.55, gamma_hat=1e-3, n_particles=200, seed=3)
    st = prepare(sc)
    np.testing.assert_array_equal(spatial_order(st.pos, st.L, st.ncell), np.arange(st.n))
    rng = np.random.default_rng(0)
    pos = rng.random((500, 3)) * 7.0
    p = spatial_order(pos, 7.0, 5)
    np.testing.assert_array_equal(np.sort(p), np.arange(500))
    c = np.minimum((pos[p] / 1.4).astype(int), 4)
    key = (c[:, 2] * 5 + c[:, 1]) * 5 + c[:, 0]
    assert np.all(np.diff(key) >= 0)


def test_bagnold_scaling_in_inertial_regime():
    # Inertial regime (phi = 0.50 < phi_c, noncohesive): p = alpha rho d^2 gdot^2 f(phi), Eq. (8):
    # doubling the rate multiplies p by 4 (elastic softening adds some ten per cent here).
    a = short(0.50, 3e-3)
    b = short(0.50, 6e-3)
    assert a.homogeneous and b.homogeneous
    assert 3.4 < b.pressure / a.pressure < 5.0
    assert a.stress_ratio == pytest.approx(b.stress_ratio, abs=0.08)


def test_quasistatic_rate_independence():
    # Quasistatic regime (phi = 0.63 > phi_c(mu=0.1) = 0.614, Table I): p set by phi, Eq. (7);
    # a four-fold rate change moves p by far less than the inertial factor 16.
    a = short(0.63, 2.5e-4, strain=1.0, avg=0.5)
    b = short(0.63, 1e-3, strain=1.0, avg=0.5)
    assert 0.8 < b.pressure / a.pressure < 1.3
    assert a.coordination > 5.0  # a contact network carries the stress


def test_pressure_grows_with_bond_number():
    # Cohesive regime (Sec. IV): at fixed phi and rate the pressure grows with Bo*.
    res = [short(0.58, 1e-3, strain=1.5, avg=0.75, cohesion=c, bond=b)
           for c, b in (("none", 0.0), ("vdw", 1e-4), ("vdw", 1e-3))]
    p = [r.pressure for r in res]
    e = [r.pressure_err for r in res]
    assert p[1] - p[0] > 3 * np.hypot(e[0], e[1])
    assert p[2] - p[1] > 3 * np.hypot(e[1], e[2])
    assert res[2].coordination > res[0].coordination


def test_result_fields():
    r = short(0.55, 1e-2, strain=0.5, avg=0.25, n=100)
    assert r.steps > 0 and r.wall_time > 0 and r.particle_steps_per_s > 0
    assert r.pressure > 0 and r.pressure_err > 0 and r.shear_stress > 0
    assert r.stress.shape == (3, 3) and np.allclose(r.stress, r.stress.T, rtol=0.5, atol=1e-6)
    assert r.pressure == pytest.approx(np.trace(r.stress) / 3)
    assert r.z_ext + r.z_com == pytest.approx(r.coordination, rel=1e-9, abs=1e-12)
    assert isinstance(r.homogeneous, bool)
    assert r.profiles["phi"].mean() == pytest.approx(0.55, rel=0.01)
    assert r.engine == "builtin" and r.code_version
    assert r.strain == pytest.approx(0.5, rel=0.01)


def test_target_rel_err_stops_early():
    sc = Scene(phi=0.55, gamma_hat=1e-2, n_particles=100, seed=2)
    r = run(sc, strain=0.5, average_strain=0.25, target_rel_err=0.2, max_strain=20.0, progress=False)
    assert r.extra["stop_reason"] == "target_rel_err"
    assert r.strain < 20.0
    assert r.pressure_err / r.pressure < 0.2 and r.shear_stress_err / r.shear_stress < 0.2


def test_checkpoint_resume_equals_uninterrupted(tmp_path):
    sc = Scene(phi=0.6, gamma_hat=1e-2, n_particles=100, seed=5, cohesion="vdw", bond=1e-3, mu=0.3)
    kw = dict(strain=0.3, average_strain=0.15, progress=False)
    ref = run(sc, **kw)
    ck = tmp_path / "run.npz"
    with pytest.raises(RunInterrupted):
        run(sc, checkpoint=ck, checkpoint_every=1e9, _interrupt_at_strain=0.13, **kw)
    assert ck.exists()
    res = run(sc, checkpoint=ck, **kw)
    assert res.steps == ref.steps
    assert res.pressure == ref.pressure  # bit for bit: state, history and samples all restored
    assert res.shear_stress == ref.shear_stress
    assert res.coordination == ref.coordination
    # a checkpoint of another scene is refused
    with pytest.raises(ValueError, match="another scene"):
        run(sc.replace(seed=6), checkpoint=ck, **kw)


def test_blow_up_is_reported_with_advice():
    sc = Scene(phi=0.64, gamma_hat=1e-2, n_particles=200, dt_fraction=0.5)
    with pytest.raises(DEMBlowUpError, match="dt_fraction"):
        run(sc, strain=0.5, average_strain=0.2, progress=False)


def test_memory_grows_linearly():
    # cell list + Verlet list: state bytes per particle independent of N (100 000 fit in ~0.1 GB)
    from cohesive_rheology.dem.builtin import make_state

    per = []
    for n in (2000, 16000):
        sc = Scene(phi=0.5, gamma_hat=1e-3, n_particles=n, cohesion="vdw", bond=1e-4)
        m = int(np.ceil(n ** (1 / 3)))
        g = (np.arange(m) + 0.5) * sc.box_length / m
        pos = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T[:n].copy()
        st = make_state(sc, pos)
        arrays = [st.pos, st.vel, st.omega, st.force, st.torque, st.disp, st.nl_start, st.nl_j,
                  st.hist, st.fl_start, st.fl_j, *st.scratch.values()]
        per.append(sum(a.nbytes for a in arrays) / n)
    assert per[1] == pytest.approx(per[0], rel=0.1)
    assert per[1] < 1500  # bytes per particle


def test_short_last_chunk_gives_finite_averages():
    # stresses are accumulated every acc_every-th step; a last chunk shorter than that must not
    # leave an empty (nan) sample in the series
    sc = Scene(phi=0.55, gamma_hat=1e-2, n_particles=100, seed=2)
    for strain in (0.1, 0.1013, 0.1029):
        r = run(sc, strain=strain, average_strain=0.05, progress=False, sample_every=7, acc_every=4)
        assert np.isfinite(r.pressure) and np.isfinite(r.pressure_err)
        assert np.all(np.isfinite(r.stress))


def test_target_error_checks_are_sparse_and_resume_safe():
    """The target_rel_err check runs every 10 samples early, then at 5-10 % intervals."""
    from cohesive_rheology.dem.stationarity import check_due as _check_due

    due = [n for n in range(1, 20001) if _check_due(n)]
    assert due[:3] == [10, 20, 30]
    gaps = np.diff(due)
    assert gaps.min() >= 10
    later = np.array(due[1:]) >= 200
    frac = gaps[later] / np.array(due[:-1])[later]
    assert frac.max() <= 0.10 + 1e-12 and frac.min() >= 0.05 - 1e-12
    assert len(due) < 120  # every 10 samples would be 2000 checks
    # a pure function of the sample count: the same answer twice (resume-safe)
    assert due == [n for n in range(1, 20001) if _check_due(n)]
