"""Tests of :mod:`cohesive_rheology.dem.replicas` (pooling independent packings).

The pooled error must recover a known between-seed variance (the part a single run's
blocking error cannot see, ``docs/validation/dem.md`` "Standard errors: are they honest?"), the
Student-t intervals must cover at their nominal rate, and mismatched scenes must be refused.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from scipy.stats import t as student_t

from cohesive_rheology.dem import Scene, ShearResult, run
from cohesive_rheology.dem.replicas import PooledResult, pool_replicas, pool_values

BASE = Scene(phi=0.64, gamma_hat=1e-3, mu=0.1, n_particles=500, seed=1)


def fake(scene: Scene, p: float, p_err: float, tau: float, tau_err: float,
         z: float = 4.0, homogeneous: bool | None = True, engine: str = "builtin") -> ShearResult:
    """A ShearResult with given averages (the rest filled consistently)."""
    stress = np.diag([p, p, p]).astype(float)
    stress[0, 2] = stress[2, 0] = -tau
    serr = np.full((3, 3), p_err)
    return ShearResult(
        scene=scene, pressure=p, pressure_err=p_err, shear_stress=tau, shear_stress_err=tau_err,
        stress_ratio=tau / p, stress_ratio_err=tau_err / p, stress=stress, stress_err=serr,
        coordination=z, coordination_err=0.01, z2=z, z_ext=z / 2, z_com=z / 2,
        mean_overlap=1e-3, granular_temperature=1e-6, inertial_number=1e-3,
        homogeneous=homogeneous, homogeneity_velocity=0.01, homogeneity_phi=0.01, profiles={},
        steps=1000, strain=12.0, average_strain=10.0, n_samples=800, wall_time=1.0,
        particle_steps_per_s=1e7, engine=engine, code_version="test")


def draw(rng: np.random.Generator, m: int, mu: float, sb: float, sw: float) -> list[ShearResult]:
    """M replicas: x_i = mu + b_i + w_i, b_i ~ N(0, sb^2) packing, w_i ~ N(0, sw^2) time noise,
    each reporting its (correct) within-run error sw."""
    x = mu + sb * rng.standard_normal(m) + sw * rng.standard_normal(m)
    tau = 0.3 * mu + 0.3 * sb * rng.standard_normal(m) + 0.3 * sw * rng.standard_normal(m)
    return [fake(BASE.replace(seed=100 + i), float(x[i]), sw, float(tau[i]), 0.3 * sw)
            for i in range(m)]


# ----------------------------------------------------------------------- exact formulas
def test_pool_values_hand_computed():
    # three replicas 1, 2, 4 with errors 0.3, 0.4, 0.5: mean 7/3, std = sqrt(7/3),
    # sem = std/sqrt(3), t_{0.975, 2} = 4.3027 (tables), within rms = sqrt(0.5/3)
    q = pool_values("x", [1.0, 2.0, 4.0], [0.3, 0.4, 0.5])
    assert q.mean == pytest.approx(7.0 / 3.0)
    assert q.scatter == pytest.approx(math.sqrt(7.0 / 3.0))
    assert q.sem == pytest.approx(math.sqrt(7.0 / 3.0) / math.sqrt(3.0))
    assert q.ci95 == pytest.approx(4.3027 * q.sem, rel=1e-4)
    assert q.within_err == pytest.approx(math.sqrt(0.5 / 3.0))
    assert q.within_sem == pytest.approx(math.sqrt(0.5 / 3.0) / math.sqrt(3.0))
    assert q.excess_var_raw == pytest.approx(7.0 / 3.0 - 0.5 / 3.0)
    assert q.excess == pytest.approx(math.sqrt(13.0 / 6.0))
    assert q.excess_rel == pytest.approx(math.sqrt(13.0 / 6.0) / (7.0 / 3.0))
    assert q.ratio == pytest.approx(math.sqrt(7.0 / 0.5))
    assert q.ratio_err == pytest.approx(q.ratio / 2.0)
    assert q.n_replicas == 3


def test_excess_floored_at_zero_and_nan_handling():
    q = pool_values("x", [1.0, 1.01], [1.0, 1.0])  # scatter far below the reported errors
    assert q.excess_var_raw < 0
    assert q.excess == 0.0 and q.excess_rel == 0.0
    q = pool_values("z", [math.nan, math.nan], [0.1, 0.1])  # e.g. Z not recorded
    assert math.isnan(q.mean) and q.n_replicas == 0
    q = pool_values("x", [1.0, 2.0], None)  # no within-run errors: scatter only
    assert q.sem == pytest.approx(0.5) and math.isnan(q.within_err) and math.isnan(q.excess)
    # M = 2: t_{0.975, 1} = 12.706
    assert q.ci95 == pytest.approx(12.706 * 0.5, rel=1e-3)


def test_pooled_result_fields_and_rows():
    rs = [fake(BASE.replace(seed=s), 0.0118 + 1e-4 * s, 1.7e-4, 0.0031 - 3e-5 * s, 5e-5)
          for s in (1, 2, 3, 4)]
    pr = pool_replicas(rs)
    assert isinstance(pr, PooledResult)
    assert pr.seeds == (1, 2, 3, 4) and pr.n_replicas == 4
    p = np.array([r.pressure for r in rs])
    assert pr.pressure.mean == pytest.approx(p.mean())
    assert pr.pressure.sem == pytest.approx(p.std(ddof=1) / 2.0)
    assert pr["sigma_xx"].mean == pytest.approx(p.mean())
    assert pr.stress[0, 2] == pytest.approx(-pr.shear_stress.mean)
    assert pr.stress_err[0, 0] == pytest.approx(pr.pressure.sem)
    assert pr.eta.mean == pytest.approx(np.mean([r.stress_ratio for r in rs]))
    assert pr.coordination.mean == pytest.approx(4.0)
    d = pr.to_dict()
    json.dumps(d)  # plain types only
    assert d["quantities"]["pressure"]["sem"] == pytest.approx(pr.pressure.sem)
    import pandas as pd

    df = pd.DataFrame([pr.to_row()])
    assert df.loc[0, "pressure_err"] == pytest.approx(pr.pressure.sem)
    assert df.loc[0, "seeds"] == "1,2,3,4" and "seed" not in df.columns
    assert df.loc[0, "phi"] == BASE.phi
    with pytest.raises(KeyError, match="valid"):
        pr["viscosity"]
    assert "M=4" in pr.summary()


# ----------------------------------------------------------------------- statistics
@pytest.mark.parametrize("m", [3, 4, 8])
def test_recovers_known_between_seed_variance(m):
    """Synthetic replicas with a known packing variance sb^2 on top of the time noise sw^2
    (sb/sw = 0.8, about the quasistatic N = 500 p at 10 strains: 1 % vs 1.3 %)."""
    rng = np.random.default_rng(12345 + m)
    mu, sb, sw = 1.0, 0.008, 0.010
    k = 3000
    sem2, ex_raw, cover, cover_within, means = [], [], [], [], []
    for _ in range(k):
        pr = pool_replicas(draw(rng, m, mu, sb, sw))
        q = pr.pressure
        sem2.append(q.sem**2)
        ex_raw.append(q.excess_var_raw)
        cover.append(abs(q.mean - mu) <= q.ci95)
        cover_within.append(abs(q.mean - mu) <= 1.96 * q.within_sem)
        means.append(q.mean)
    sem2, ex_raw = np.array(sem2), np.array(ex_raw)
    true_var_mean = (sb**2 + sw**2) / m
    # E[sem^2] = Var(mean) exactly; Monte-Carlo uncertainty of the average over k draws:
    # Var(s^2) = 2 sigma^4 / (m - 1)
    tol = 4.0 * true_var_mean * math.sqrt(2.0 / (m - 1)) / math.sqrt(k)
    assert abs(sem2.mean() - true_var_mean) < tol
    assert abs(np.var(means, ddof=1) - true_var_mean) < 4.0 * true_var_mean * math.sqrt(2.0 / k)
    # the unfloored excess recovers sb^2 (unbiased)
    tol_ex = 4.0 * (sb**2 + sw**2) * math.sqrt(2.0 / (m - 1)) / math.sqrt(k)
    assert abs(ex_raw.mean() - sb**2) < tol_ex
    # Student-t 95 % intervals cover at 95 % (binomial 4-sigma band); the runs' own errors
    # would cover only at 2 Phi(1.96 sw / sqrt(sb^2 + sw^2)) - 1 = 0.875
    c = float(np.mean(cover))
    assert abs(c - 0.95) < 4.0 * math.sqrt(0.95 * 0.05 / k)
    cw = float(np.mean(cover_within))
    assert cw < 0.90
    from scipy.stats import norm

    expect_w = 2.0 * norm.cdf(1.96 * sw / math.hypot(sb, sw)) - 1.0
    assert abs(cw - expect_w) < 4.0 * math.sqrt(expect_w * (1 - expect_w) / k)


def test_no_excess_when_runs_are_complete():
    """sb = 0: the scatter is all time noise, the ratio scatter/within is 1 on average."""
    rng = np.random.default_rng(7)
    m, k = 6, 2000
    ex = [pool_replicas(draw(rng, m, 1.0, 0.0, 0.01)).pressure.excess_var_raw for _ in range(k)]
    tol = 4.0 * 1e-4 * math.sqrt(2.0 / (m - 1)) / math.sqrt(k)
    assert abs(np.mean(ex)) < tol


def test_t_quantile_used():
    assert student_t.ppf(0.975, 3) == pytest.approx(3.1824, rel=1e-4)
    rs = [fake(BASE.replace(seed=s), 1.0 + 0.01 * s, 0.01, 0.3, 0.003) for s in range(4)]
    q = pool_replicas(rs).pressure
    assert q.ci95 / q.sem == pytest.approx(3.1824, rel=1e-4)


# ----------------------------------------------------------------------- refusals
@pytest.mark.parametrize("field,value", [("phi", 0.63), ("gamma_hat", 2e-3), ("mu", 0.3),
                                         ("contact", "hertz"), ("n_particles", 1000),
                                         ("dt_fraction", 0.01)])
def test_refuses_scenes_differing_in_more_than_the_seed(field, value):
    a = fake(BASE, 1.0, 0.01, 0.3, 0.003)
    b = fake(BASE.replace(seed=2, **{field: value}), 1.0, 0.01, 0.3, 0.003)
    with pytest.raises(ValueError, match=rf"results\[1\].*{field}.*only in the seed"):
        pool_replicas([a, b])


def test_refusals():
    a = fake(BASE, 1.0, 0.01, 0.3, 0.003)
    with pytest.raises(ValueError, match="at least 2"):
        pool_replicas([a])
    with pytest.raises(ValueError, match="same seed 1"):
        pool_replicas([a, fake(BASE, 1.1, 0.01, 0.3, 0.003)])
    with pytest.raises(ValueError, match="engine"):
        pool_replicas([a, fake(BASE.replace(seed=2), 1.0, 0.01, 0.3, 0.003, engine="lammps")])
    with pytest.raises(ValueError, match="not a ShearResult"):
        pool_replicas([a, object()])
    with pytest.raises(ValueError, match="on_bad"):
        pool_replicas([a, a], on_bad="ignore")
    bad = fake(BASE.replace(seed=3), math.nan, math.nan, 0.3, 0.003)
    with pytest.raises(ValueError, match=r"seed 3.*failed run"):
        pool_replicas([a, fake(BASE.replace(seed=2), 1.0, 0.01, 0.3, 0.003), bad])
    band = fake(BASE.replace(seed=4), 1.0, 0.01, 0.3, 0.003, homogeneous=False)
    with pytest.raises(ValueError, match=r"seed 4.*inhomogeneous"):
        pool_replicas([a, band])


def test_exclude_keeps_bad_runs_out_and_says_so():
    good = [fake(BASE.replace(seed=s), 1.0 + 0.01 * s, 0.01, 0.3, 0.003) for s in (1, 2, 3)]
    bad = fake(BASE.replace(seed=9), math.nan, math.nan, 0.3, 0.003)
    band = fake(BASE.replace(seed=8), 5.0, 0.01, 0.3, 0.003, homogeneous=False)
    with pytest.warns(UserWarning, match="kept out 2"):
        pr = pool_replicas(good + [bad, band], on_bad="exclude")
    assert pr.seeds == (1, 2, 3)
    assert [s for s, _ in pr.excluded] == [9, 8]
    assert pr.pressure.mean == pytest.approx(1.02)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ValueError, match="at least 2 usable"):
            pool_replicas([good[0], bad], on_bad="exclude")


def test_excluded_first_result_does_not_name_the_pooled_scene():
    # the pooled scene carries the seed of the first replica actually pooled
    bad = fake(BASE.replace(seed=9), math.nan, math.nan, 0.3, 0.003)
    good = [fake(BASE.replace(seed=s), 1.0 + 0.01 * s, 0.01, 0.3, 0.003) for s in (1, 2)]
    with pytest.warns(UserWarning, match="kept out 1"):
        pr = pool_replicas([bad] + good, on_bad="exclude")
    assert pr.scene.seed == pr.seeds[0] == 1


def test_homogeneous_none_is_accepted():
    rs = [fake(BASE.replace(seed=s), 1.0 + 0.01 * s, 0.01, 0.3, 0.003, homogeneous=None)
          for s in (1, 2)]
    assert pool_replicas(rs).n_replicas == 2


# ----------------------------------------------------------------------- end to end
def test_end_to_end_tiny_dem():
    """Three seeds of a 200-particle scene, 0.6 strain (about a second each)."""
    base = Scene(phi=0.58, gamma_hat=1e-2, mu=0.1, n_particles=200, seed=1)
    runs = [run(base.replace(seed=s), strain=0.6, average_strain=0.4, progress=False)
            for s in (1, 2, 3)]
    pr = pool_replicas(runs)
    p = np.array([r.pressure for r in runs])
    assert pr.seeds == (1, 2, 3)
    assert pr.pressure.mean == pytest.approx(p.mean())
    assert pr.pressure.sem == pytest.approx(p.std(ddof=1) / math.sqrt(3))
    assert pr.pressure.within_err == pytest.approx(
        math.sqrt(np.mean([r.pressure_err**2 for r in runs])))
    assert pr.pressure.mean > 0 and pr.shear_stress.mean > 0
    assert 0 < pr.stress_ratio.mean < 1
    assert pr.coordination.mean > 0 and math.isfinite(pr.coordination.sem)
    # trace of the pooled tensor / 3 is the pooled pressure (Eq. (5): p = tr(sigma)/3)
    assert np.trace(pr.stress) / 3.0 == pytest.approx(pr.pressure.mean, rel=1e-9)
    json.dumps(pr.to_dict())
    with pytest.raises(ValueError, match="phi"):
        pool_replicas([runs[0], run(base.replace(seed=4, phi=0.57), strain=0.6,
                                    average_strain=0.4, progress=False)])
