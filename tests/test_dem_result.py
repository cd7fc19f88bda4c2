"""Block averaging (Flyvbjerg-Petersen / Jonsson) and ShearResult plumbing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cohesive_rheology.dem import Scene, block_average, ratio_average, result_from_samples
from cohesive_rheology.dem.result import homogeneity


def ar1(n: int, a: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = np.empty(n)
    x[0] = rng.normal() / math.sqrt(1 - a * a)
    e = rng.normal(size=n)
    for i in range(1, n):
        x[i] = a * x[i - 1] + e[i]
    return x


def test_block_average_recovers_ar1_standard_error():
    # AR(1): var = 1/(1-a^2), integrated correlation (1+a)/(1-a): sem = sqrt(var (1+a)/(1-a) / n)
    a, n = 0.9, 2**15
    exact = math.sqrt(1 / (1 - a * a) * (1 + a) / (1 - a) / n)
    sems = [block_average(ar1(n, a, s)).sem for s in range(6)]
    assert np.mean(sems) == pytest.approx(exact, rel=0.15)
    naive = ar1(n, a, 0).std() / math.sqrt(n)
    assert naive < 0.4 * exact  # the naive error would be far too small


def ar1_exact_sem(n: int, a: float) -> float:
    """Exact standard error of the mean of n samples of the unit-innovation AR(1) series."""
    var = 1.0 / (1.0 - a * a)
    t = np.arange(1, n)
    return math.sqrt(var / n * (1.0 + 2.0 * np.sum((1.0 - t / n) * a**t)))


@pytest.mark.parametrize("n, tau", [(128, 20.0), (500, 80.0), (512, 25.0), (64, 4.0)])
def test_block_average_short_series_unbiased(n, tau):
    # series only 6-20 integrated times long, like a 2-strain DEM average (n/tau = 6 in p):
    # plain blocking (the estimator before the model fit) reports 0.55-0.8 of the true error
    # here; the reported error must be right on average to 20 % (mean over 150 replicas,
    # whose own scatter is ~4 %), and the replica scatter must agree with the exact error
    a = (tau - 1.0) / (tau + 1.0)  # AR(1) integrated time (1 + a) / (1 - a)
    exact = ar1_exact_sem(n, a)
    res = [block_average(ar1(n, a, 1000 + s)) for s in range(150)]
    sems = np.array([r.sem for r in res])
    means = np.array([r.mean for r in res])
    assert means.std(ddof=1) == pytest.approx(exact, rel=0.2)  # the synthetic data are right
    assert np.mean(sems) == pytest.approx(exact, rel=0.2)
    assert not any(r.converged for r in res[:20]) or n / tau > 15


def test_block_average_smooth_short_series():
    # samples that are averages over a sampling interval of a faster process (as the DEM's
    # stresses are) are smoother at short lags than AR(1); the fitted stretched/compressed
    # exponential must still give the right error on average (to 25 %)
    rng = np.random.default_rng(5)
    k, a_f, n = 8, 0.99, 300  # fine steps per sample, fine AR(1) coefficient, samples
    sems, means = [], []
    for _ in range(120):
        e = rng.normal(size=k * n + 2000)
        f = np.empty_like(e)
        f[0] = e[0] / math.sqrt(1 - a_f**2)
        for i in range(1, f.size):
            f[i] = a_f * f[i - 1] + e[i]
        x = f[2000:].reshape(n, k).mean(axis=1)
        b = block_average(x)
        sems.append(b.sem)
        means.append(b.mean)
    # exact: fine-step AR(1) mean over k n steps
    exact = ar1_exact_sem(k * n, a_f)
    assert np.std(means, ddof=1) == pytest.approx(exact, rel=0.2)
    assert np.mean(sems) == pytest.approx(exact, rel=0.25)


def test_block_average_uncorrelated():
    x = np.random.default_rng(1).normal(size=3000)
    b = block_average(x)
    assert b.sem == pytest.approx(1 / math.sqrt(3000), rel=0.1)
    assert b.converged


def test_ratio_average_delta_method():
    rng = np.random.default_rng(2)
    den = 2.0 + 0.1 * rng.normal(size=4000)
    num = 0.5 * den + 0.01 * rng.normal(size=4000)  # ratio 0.5 with small independent noise
    r = ratio_average(num, den)
    assert r.mean == pytest.approx(0.5, abs=4 * r.sem)  # 4 sigma: a deterministic seed, no flakes
    assert r.sem == pytest.approx(0.01 / 2 / math.sqrt(4000), rel=0.15)


def ar2(n: int, r: float, theta: float, rng: np.random.Generator) -> np.ndarray:
    """Damped-oscillation AR(2): autocorrelation r^t cos(theta t + phase), with negative lobes."""
    a1, a2 = 2 * r * math.cos(theta), -r * r
    e = rng.normal(size=n + 500)
    x = np.zeros(n + 500)
    for i in range(2, n + 500):
        x[i] = a1 * x[i - 1] + a2 * x[i - 2] + e[i]
    return x[500:]


def test_ratio_average_anticorrelated_short_series():
    # the linearised ratio of the DEM stresses is anticorrelated at intermediate lags; the
    # error of a ratio whose numerator noise is a damped oscillation (AR(2)) must be right
    # on average to 25 % against the scatter of 150 replicas (~6 % uncertainty)
    rng = np.random.default_rng(3)
    means, sems = [], []
    for _ in range(150):
        den = 2.0 + 0.1 * ar2(300, 0.9, 0.25, rng)
        num = 0.5 * den + 0.01 * ar2(300, 0.9, 0.25, rng)
        b = ratio_average(num, den)
        means.append(b.mean)
        sems.append(b.sem)
    assert np.mean(sems) == pytest.approx(np.std(means, ddof=1), rel=0.25)


def test_homogeneity_flags_a_band():
    nb, n = 6, 200
    z = (np.arange(nb) + 0.5) / nb
    flat = np.zeros((n, nb))
    phi = np.full((n, nb), 0.55)
    assert homogeneity(flat, phi, 0.55)[0]
    band = np.tile(np.where(z > 0.5, 0.5, 0.0) - (z - 0.5), (n, 1))  # all shear in one layer
    ok, vm, _ = homogeneity(band, phi, 0.55)
    assert not ok and vm > 0.1
    clump = phi.copy()
    clump[:, :3] = 0.75
    clump[:, 3:] = 0.35
    assert not homogeneity(flat, clump, 0.55)[0]


def test_result_from_samples_and_rows():
    sc = Scene(phi=0.6, gamma_hat=1e-3, n_particles=100)
    n = 400
    rng = np.random.default_rng(3)
    stress = np.zeros((n, 3, 3))
    p = 1e-3 + 1e-5 * rng.normal(size=n)
    for i in range(3):
        stress[:, i, i] = p
    stress[:, 0, 2] = stress[:, 2, 0] = -0.35 * p  # compression-positive: tau = -sigma_xz
    samples = {"strain": np.linspace(0.01, 4.0, n), "stress": stress,
               "coordination": np.full(n, 4.5)}
    res = result_from_samples(sc, samples, average_strain=2.0, steps=1000, wall_time=2.0)
    assert res.pressure == pytest.approx(1e-3, rel=1e-3)
    assert res.stress_ratio == pytest.approx(0.35, rel=1e-6)
    assert res.shear_stress > 0
    assert 190 <= res.n_samples <= 202
    assert res.homogeneous is None  # no profiles given
    assert res.particle_steps_per_s == pytest.approx(100 * 1000 / 2.0)
    row = res.to_row()
    assert row["phi"] == 0.6 and row["pressure"] == res.pressure and "sigma_xz" in row
    import json

    json.dumps(res.to_dict())  # plain types only
    six = np.stack([stress[:, 0, 0], stress[:, 1, 1], stress[:, 2, 2], stress[:, 0, 1],
                    stress[:, 0, 2], stress[:, 1, 2]], axis=1)
    res6 = result_from_samples(sc, {**samples, "stress": six}, average_strain=2.0, steps=1000,
                               wall_time=2.0)
    assert res6.pressure == res.pressure and res6.shear_stress == res.shear_stress


def test_short_correlated_series_flagged_not_converged():
    # 250 samples of an AR(1) with integrated time 19 samples: the error cannot be pinned down;
    # the result must say so (converged False) rather than report a confident, too small error
    flags = [block_average(ar1(250, 0.95, s)).converged for s in range(20)]
    assert sum(flags) <= 2
    from cohesive_rheology.dem.statistics import integrated_time

    taus = [integrated_time(ar1(2**14, 0.9, s)) for s in range(4)]
    assert np.mean(taus) == pytest.approx((1 + 0.9) / (1 - 0.9), rel=0.15)
