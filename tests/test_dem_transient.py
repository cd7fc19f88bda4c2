"""Averages after a transient (issue 3): the stationarity test, the MSER truncation, the
``transient="auto"`` window, and the stop-rule schedule both engines share.

Synthetic series with known answers: stationary AR(1) (the drift test's false-alarm rate and the
exact variance of its difference of means) and an exponential decay on top of AR(1) noise (it
must be flagged, and the MSER rule must truncate near the minimum-mean-squared-error point,
which is computable for the known decay).  Then real DEM runs averaged from the start of shear,
far from steady state, which must be flagged.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.signal import lfilter

from cohesive_rheology.dem import Scene, run
from cohesive_rheology.dem.stationarity import (
    _pair_sums,
    check_due,
    choose_window,
    drift_test,
    mser_truncation,
    stop_check,
)
from cohesive_rheology.dem.statistics import kww_var_of_means


def ar1(n: int, tau_int: float, rng: np.random.Generator) -> np.ndarray:
    """Stationary AR(1) series of unit variance with integrated time ``tau_int`` samples
    (``a = (tau - 1)/(tau + 1)``), started from its stationary distribution (burn-in)."""
    a = (tau_int - 1.0) / (tau_int + 1.0)
    e = rng.standard_normal(n + 2000) * math.sqrt(1.0 - a * a)
    return lfilter([1.0], [1.0, -a], e)[2000:]


def _exact_delta_sd(n: int, tau: float, sd: float) -> float:
    """Exact sd of drift_test's delta (mean of the last 50 % minus the first 10 %) for an
    AR(1) series of n samples, integrated time tau and marginal sd ``sd``
    (rho(t) = a^t = exp(-t/T)), from the pair sums S(m) of :func:`_pair_sums`."""
    a_ = (tau - 1.0) / (tau + 1.0)
    na, nb = round(0.1 * n), round(0.5 * n)
    sm = _pair_sums((-1.0 / math.log(a_), 1.0, 0.0),
                    np.array([n, na, nb, n - nb, n - na, n - nb - na]), n)
    return sd * math.sqrt(sm[1] / na**2 + sm[2] / nb**2
                          - (sm[0] - sm[3] - sm[4] + sm[5]) / (na * nb))


# ----------------------------------------------------------------------------- the statistic
def test_pair_sums_give_the_exact_covariance_of_two_segment_means():
    # Cov(sum_A, sum_B) = [S(n) - S(b) - S(n - a) + S(b - a)] / 2 for A = [0, a), B = [b, n),
    # against the brute-force double sum of rho(j - i) (exact identity, any correlation)
    corr = (7.3, 1.4, 0.6)
    n, a, b = 120, 13, 61
    t = np.arange(n, dtype=float)
    rho = np.exp(-((t / corr[0]) ** corr[1])) * np.cos(corr[2] * t / corr[0])
    brute = sum(rho[j - i] for i in range(a) for j in range(b, n))
    s = _pair_sums(corr, np.array([n, b, n - a, b - a]), n)
    assert 0.5 * (s[0] - s[1] - s[2] + s[3]) == pytest.approx(brute, rel=1e-10)
    # S(m) = m^2 Var(mean of m) / sigma^2
    m = 37
    assert _pair_sums(corr, np.array([m]), n)[0] == pytest.approx(
        sum(rho[abs(i - j)] for i in range(m) for j in range(m)), rel=1e-10)
    assert _pair_sums(corr, np.array([m]), n)[0] == pytest.approx(
        m**2 * kww_var_of_means(*corr[:2], np.array([m]), n, corr[2])[0], rel=1e-12)


@pytest.mark.parametrize("n, tau, max_rate", [(300, 20.0, 0.012), (1000, 10.0, 0.012)])
def test_false_alarm_rate_on_stationary_ar1(n, tau, max_rate):
    # 15 and 100 correlation times.  Nominal rate 0.27 % (3 sigma, Student's t with
    # nu = max(n_eff / 6, 4) degrees of freedom, for the scatter of the fitted error; with
    # nu = n_eff - 1 these seeds gave 1.6 % and 0.4 %, data/dem_transient.json 2.7 % at 15
    # correlation times); now 0 of 250 in both (0.3 % at 15 in data/dem_transient.json).
    # The bound, 3 of 250, is 2x nominal (1.35 expected) plus 1.5 binomial sd.  A naive error (no
    # correlation) would give sd(z) ~ sqrt(tau) ~ 3-4.5 and false alarms of ~40 %.
    rng = np.random.default_rng(11)
    tests = [drift_test(1.0 + 0.05 * ar1(n, tau, rng)) for _ in range(250)]
    z = np.array([t.z for t in tests])
    rate = float(np.mean([t.stationary is False for t in tests]))
    assert rate <= max_rate, rate
    assert all((abs(t.z) <= t.z_crit) == t.stationary for t in tests)
    assert all(t.z_crit >= 3.0 and t.dof >= 4 for t in tests)  # t quantile >= Gaussian
    robust_sd = float(np.median(np.abs(z)) / 0.6745)  # measured 1.07 and 1.02
    assert 0.85 < robust_sd < 1.25, robust_sd
    # the exact sd of delta for AR(1) (rho(t) = a^t = exp(-t/T)) from the same pair sums:
    # the scatter of delta must match it, and the typical reported error too (measured
    # median err / exact 0.87 and 0.97; without the detrended expectation 0.8 at 15 times)
    exact = _exact_delta_sd(n, tau, 0.05)
    delta = np.array([t.delta for t in tests])
    err = np.array([t.delta_err for t in tests])
    assert 0.85 < delta.std() / exact < 1.15
    assert 0.8 < np.median(err) / exact < 1.15


def test_exponential_decay_is_flagged_and_truncated_near_the_mse_optimum():
    # x = 1 + A exp(-t/T) + sigma AR(1): (nearly) every seed must be flagged, and the MSER-5 cut
    # must lie near d_opt, the truncation minimising bias^2 + variance of the remaining mean
    # (known here).  Since the degrees of freedom reflect the scatter of the fitted error
    # (nu = n_eff / 6, not n_eff - 1), 39 of these 40 seeds are flagged (z = -4.1 against a
    # critical 4.4 in the other; 100 of 100 in data/dem_transient.json); all have z < -3.
    n, tau, sig, amp, t_dec = 1000, 10.0, 0.05, 0.3, 50.0
    d = np.arange(n // 2)
    m = n - d
    bias = amp * t_dec * np.exp(-d / t_dec) * (1.0 - np.exp(-m / t_dec)) / m
    d_opt = int(d[np.argmin(bias**2 + sig**2 * tau / m)])  # 146 samples
    rng = np.random.default_rng(5)
    strain = np.arange(n) * 0.01
    cuts, z_after, dev, flagged = [], [], [], []  # z_after: stationary after the cut
    for _ in range(40):
        x = 1.0 + amp * np.exp(-np.arange(n) / t_dec) + sig * ar1(n, tau, rng)
        fixed = choose_window(strain, x, x, transient_strain=0.0, transient="fixed")
        assert fixed.drift_pressure.z < -3.0
        assert fixed.start == 0 and not fixed.truncated
        flagged.append(fixed.drift_pressure.stationary is False)
        if not flagged[-1]:
            continue
        assert fixed.drift_pressure.z < -fixed.drift_pressure.z_crit
        auto = choose_window(strain, x, x, transient_strain=0.0, transient="auto")
        assert auto.truncated and auto.start == mser_truncation(x)
        assert auto.transient_strain == pytest.approx(strain[auto.start - 1])
        cuts.append(auto.start)
        z_after.append(auto.drift_pressure.stationary)
        dev.append((auto.pressure.mean - 1.0) / auto.pressure.sem)
    assert np.mean(flagged) >= 0.95, np.mean(flagged)
    cuts = np.array(cuts)
    # MSER stops where the remaining bias is about one noise sd per batch: mostly 0.3-1.5 d_opt
    # (median 0.6 d_opt), never beyond 0.2-2.5 d_opt
    assert np.mean((cuts >= 0.3 * d_opt) & (cuts <= 1.5 * d_opt)) >= 0.9, (d_opt, cuts)
    assert np.all((cuts >= 0.2 * d_opt) & (cuts <= 2.5 * d_opt)), (d_opt, cuts)
    # MSER leaves a residual bias of ~0.3-0.4 error (it truncates before d_opt), which the
    # drift test still sees in a few seeds (2 of these 40; 1 % of 100 in data/dem_transient.json;
    # then a run with transient="auto" goes on)
    assert np.mean(z_after) >= 0.8
    # the fixed window is biased by ~2 of its (drift-inflated) errors; after the cut < 1.5
    assert abs(np.mean(dev)) < 1.5 and np.mean(np.abs(np.array(dev)) < 3.0) >= 0.85


def test_mser_truncation_finds_a_step_and_validates_inputs():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(600) * 0.1
    x[:150] += 1.0  # a 10-sigma offset over the first 150 samples
    assert mser_truncation(x) == 150
    assert mser_truncation(x[:12]) == 0  # fewer than 4 batches
    assert mser_truncation(x, batch=1) == 150
    with pytest.raises(ValueError, match="batch"):
        mser_truncation(x, batch=0)
    with pytest.raises(ValueError, match="max_frac"):
        mser_truncation(x, max_frac=1.0)
    with pytest.raises(ValueError, match="first and last"):
        drift_test(x, first=0.6, last=0.6)
    with pytest.raises(ValueError, match="transient must be one of"):
        choose_window(np.arange(600.0), x, x, transient_strain=0.0, transient="magic")


def test_stationary_series_keeps_the_fixed_window_under_auto():
    rng = np.random.default_rng(8)
    x = 2.0 + 0.1 * ar1(800, 12.0, rng)
    s = np.linspace(0.0, 8.0, 800)
    fixed = choose_window(s, x, x, transient_strain=2.0)
    auto = choose_window(s, x, x, transient_strain=2.0, transient="auto")
    assert fixed.stationary and auto.stationary and not auto.truncated
    assert auto.start == fixed.start == int(np.argmax(s >= 2.0))
    assert auto.pressure.mean == fixed.pressure.mean
    assert auto.transient_strain == 2.0
    # too short to test: None, not a verdict
    short = choose_window(s[:10], x[:10], x[:10], transient_strain=0.0)
    assert short.stationary is None


def test_a_non_finite_window_is_untested_not_a_drift():
    # a nan sample is no evidence of a drift: no verdict (it used to give z = inf, p-value 0,
    # stationary False); and an untestable tau does not hide a drifting p
    rng = np.random.default_rng(4)
    x = 1.0 + 0.05 * ar1(400, 10.0, rng)
    x[200] = np.nan
    t = drift_test(x)
    assert t.stationary is None and math.isnan(t.z) and math.isnan(t.p_value)
    s = np.arange(400) * 0.01
    ramp = 1.0 + 0.5 * np.arange(400) / 400 + 0.01 * ar1(400, 10.0, rng)
    w = choose_window(s, ramp, x, transient_strain=0.0)
    assert w.drift_pressure.stationary is False and w.drift_shear_stress.stationary is None
    assert w.stationary is False


def test_stop_rule_needs_a_stationary_window_in_auto_mode():
    rng = np.random.default_rng(9)
    n = 1000
    s = np.arange(n) * 0.01
    # drifts throughout, by 20 % over 100 correlation times on 1 % noise (z = -10 after the
    # MSER cut; on 2 % noise, as before the degrees of freedom reflected the scatter of the
    # fitted error, the cut window gives z = -5.1, within the critical 6.6 of its 4 dof)
    x = 1.0 + 0.2 * (1.0 - np.arange(n) / n) + 0.01 * ar1(n, 10.0, rng)
    stop, why, w = stop_check(s, x, x, transient_strain=0.0, target_rel_err=0.5)
    assert stop and why == "target_rel_err"  # fixed: the error target alone
    stop, why, w = stop_check(s, x, x, transient_strain=0.0, target_rel_err=0.5, transient="auto")
    assert not stop and w.stationary is False
    y = 1.0 + 0.02 * ar1(n, 10.0, rng)
    stop, why, _ = stop_check(s, y, y, transient_strain=0.0, target_rel_err=None, transient="auto")
    assert stop and why == "stationary"


def test_auto_run_does_not_stop_on_an_untested_cut_window():
    """A window that drifts, cut by MSER to fewer samples than the test needs (16), has no
    verdict (stationary None): an auto run must go on, not stop on it as if it had passed (the
    LAMMPS auto run of a 0.3-strain window from the start of shear did)."""
    n = 30
    i = np.arange(n)
    x = 1.0 + 0.5 * np.exp(-i / 3.0) + 0.01 * np.random.default_rng(1).standard_normal(n)
    s = i * 0.01
    assert drift_test(x).stationary is False
    w = choose_window(s, x, x, transient_strain=0.0, transient="auto")
    assert w.truncated and n - w.start < 16 and w.stationary is None
    stop, why, _ = stop_check(s, x, x, transient_strain=0.0, target_rel_err=None,
                              transient="auto")
    assert not stop and why == ""
    # an untested window that was not cut (too short from the start) still stops as before
    y = 1.0 + 0.01 * np.random.default_rng(2).standard_normal(12)
    stop, why, w = stop_check(s[:12], y, y, transient_strain=0.0, target_rel_err=None,
                              transient="auto")
    assert w.stationary is None and not w.truncated and stop


# ----------------------------------------------------------------------------- schedule
def test_check_schedule_per_sample_and_per_chunk():
    # per sample (built-in engine): every 10 samples up to 200, then every 5-10 %
    due = [n for n in range(1, 20001) if check_due(n)]
    assert due[:3] == [10, 20, 30] and len(due) < 120
    # per chunk of c samples (LAMMPS driver): due when a multiple of the interval was passed,
    # i.e. the same schedule to within one chunk: every per-sample check is followed by a chunk
    # check within c samples, and every chunk check has a per-sample check in its chunk
    for c in (7, 20, 64):
        ns = list(range(1, 20001, c))
        chunk_due = [b for a, b in itertools.pairwise(ns) if check_due(b, a)]
        assert len(chunk_due) <= len(due)
        for b in chunk_due:
            assert any(b - c < n <= b for n in due)
        for n in due:
            if ns[0] < n <= ns[-1]:
                assert any(n <= b < n + c for b in chunk_due), (c, n)
    assert not check_due(100, 100) and not check_due(5, 0)


# ----------------------------------------------------------------------------- real DEM
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_dem_run_averaged_from_the_start_is_flagged(seed):
    # Inertial state (phi 0.55, gamma_hat 1e-2), N = 400, averaged over the whole 0.5 strain from
    # the start of shear (linear profile at rest): tau falls by 35-105 % over the window (the
    # relaxation of the initial affine state); the window must not be called stationary
    sc = Scene(phi=0.55, gamma_hat=1e-2, n_particles=400, seed=seed)
    r = run(sc, strain=0.5, average_strain=0.5, progress=False)
    assert r.stationary is False
    assert max(abs(r.drift_pressure_z), abs(r.drift_shear_stress_z)) > 3.0
    assert r.drift_shear_stress < 0  # it relaxes downwards
    row = r.to_row()
    for k in ("stationary", "drift_pressure", "drift_pressure_z", "drift_shear_stress",
              "drift_shear_stress_z", "transient", "transient_strain"):
        assert k in row
    from cohesive_rheology.sweep import classify

    status, why = classify(row)
    assert status == "nonstationary" and "drift" in why


def test_dem_auto_transient_discards_the_start_and_reports_it():
    sc = Scene(phi=0.55, gamma_hat=1e-2, n_particles=400, seed=2)
    r = run(sc, strain=0.5, average_strain=0.5, progress=False, transient="auto",
            max_strain=1.5)
    assert r.transient == "auto"
    assert r.transient_strain > 0.0  # more than the (zero) minimum transient was discarded
    assert r.average_strain < r.strain - r.transient_strain + 1e-9
    assert r.extra["stop_reason"] in ("stationary", "max_strain")
    if r.extra["stop_reason"] == "stationary":
        assert r.stationary is not False
    else:
        assert r.strain == pytest.approx(1.5, abs=0.02)
    with pytest.raises(ValueError, match="transient"):
        run(sc, strain=0.5, average_strain=0.5, progress=False, transient="sometimes")


def test_dem_fixed_transient_is_unchanged_by_the_test():
    # the drift test only reports: the fixed window's averages are those of the last
    # average_strain, as before
    sc = Scene(phi=0.55, gamma_hat=1e-2, n_particles=100, seed=2)
    r = run(sc, strain=0.6, average_strain=0.3, progress=False)
    assert r.transient == "fixed" and r.transient_strain == pytest.approx(0.3)
    assert r.extra["stop_reason"] == "strain"
    spacing = r.extra["sample_every"] / sc.steps_per_strain
    assert r.average_strain == pytest.approx(0.3, abs=spacing)  # the last 0.3, to a sample
    # the window (20 samples) is tested, not skipped as the fixed-window stop check does
    assert r.stationary is not None and math.isfinite(r.drift_pressure_z)


# ----------------------------------------------------------------------------- LAMMPS driver
def _lammps_ok() -> bool:
    from cohesive_rheology.dem.lammps import lib

    try:
        lib.load_lammps()
        return True
    except lib.LammpsMissingError:  # pragma: no cover - depends on the environment
        return False


@pytest.mark.skipif(not _lammps_ok(), reason='needs pip install "cohesive-rheology[lammps]"')
def test_lammps_driver_checks_the_stop_rule_on_the_shared_schedule(tmp_path):
    # an unreachable target: the run goes to max_strain, checking after the first chunk past
    # `strain` and then only when check_due says so (not after every chunk, as before)
    sc = Scene(phi=0.60, gamma_hat=2e-2, n_particles=200, seed=2)
    res = run(sc, strain=0.3, average_strain=0.2, engine="lammps", target_rel_err=1e-9,
              max_strain=1.5, chunk_strain=0.01, workdir=tmp_path, progress=False)
    assert res.extra["stopped_by"] == "max_strain"
    ns = res.extra["sample_every"]
    chunk_steps = np.loadtxt(tmp_path / "fabric.0.dat", ndmin=2)[:, 0].astype(int)
    min_steps = math.ceil(0.3 * sc.steps_per_strain)
    transient_steps = int(0.1 * sc.steps_per_strain)
    expected, prev = 0, None
    past = [st for st in chunk_steps if st >= min_steps]
    for st in past:
        n_rows = st // ns + 1
        due = prev is None or check_due(n_rows, prev)
        prev = n_rows
        if due and (st - transient_steps) // ns + 1 >= 16:
            expected += 1
    assert res.extra["stop_checks"] == expected
    assert 3 <= expected < len(past) / 2, (expected, len(past))
    assert res.transient == "fixed" and res.stationary is not None  # the result's window is tested


@pytest.mark.skipif(not _lammps_ok(), reason='needs pip install "cohesive-rheology[lammps]"')
def test_lammps_auto_transient_reports_like_the_builtin_engine(tmp_path):
    # averaged from the start of shear, with the automatic transient: the same window rule and
    # the same report as the built-in engine (transient, transient_strain, stationary)
    sc = Scene(phi=0.60, gamma_hat=2e-2, n_particles=200, seed=2)
    res = run(sc, strain=0.3, average_strain=0.3, engine="lammps", transient="auto",
              max_strain=0.9, workdir=tmp_path, progress=False)
    assert res.transient == "auto"
    assert res.extra["stopped_by"] in ("stationary", "max_strain")
    if res.extra["stopped_by"] == "stationary":
        assert res.stationary is not False
    assert 0.0 <= res.transient_strain < res.strain and res.strain <= 0.9 + 1e-6
    assert np.isfinite(res.z_ext)
    # the 0.3-strain window from the start of shear drifts (z = 11.9 for p: it passed before
    # the degrees of freedom reflected the scatter of the fitted error, at 1-2 dof); while its
    # MSER cut leaves fewer than 16 samples (untested: stationary None, z nan) the run goes on
    # (stop_check); such a window can only be the last one, at max_strain
    if res.stationary is None:
        assert res.extra["stopped_by"] == "max_strain"
        assert res.transient_strain > 0.0 and math.isnan(res.drift_pressure_z)
    else:
        assert np.isfinite(res.drift_pressure_z)


def test_short_windows_can_always_fail():
    """The degrees of freedom come from the fitted model, n_eff = (n - a)^2 / S(n - a): with the
    sample variance of the detrended reference over sem^2 (biased low) a third of stationary
    25-sample windows (integrated time 5 samples) sat at the floor of 1 degree of freedom,
    critical z ~ 236, and could not fail whatever their drift.  Now nu = max(n_eff / 6, 4):
    these windows sit at the floor of 4 (critical z 6.6); false alarms 1 of 600 (0.17 %, was
    3.5 % with nu = n_eff - 1)."""
    dofs = []
    for seed in range(200):
        t = drift_test(1.0 + 0.05 * ar1(25, 5.0, np.random.default_rng(seed)))
        dofs.append(t.dof)
        assert t.z_crit < 6.7  # t_{1 - 0.00135}(4) = 6.62
    assert min(dofs) >= 4.0


def test_false_alarm_rate_of_short_windows_is_near_nominal():
    """Windows 8 correlation times long (AR(1), 240 samples, integrated time 30): with
    ``nu = n_eff - 1`` degrees of freedom 3.2 % of them failed (data/dem_transient.json before
    the change; 5 of these 300 seeds), against the nominal 0.27 %.  The cause: the fitted error
    itself scatters by a factor ~1.7 (sd of ln(err / exact) 0.5, as from n_eff / 6 independent
    samples, not n_eff); the alarms are windows whose error came out 0.3-0.6 of the exact one
    (fitted correlation time 3-6 samples against 15, compressed beta ~ 2), not large drifts
    (|delta| 1.3-2.7 exact sd).  Now nu = max(n_eff / (2 DRIFT_ERR_LOGVAR), 4): 0.5 % in
    data/dem_transient.json; here 1 of 300, at most 2 allowed (2x nominal plus 1.3 binomial sd)."""
    from cohesive_rheology.dem.stationarity import DRIFT_ERR_LOGVAR

    n, tau = 240, 30.0
    rng = np.random.default_rng(240)
    tests = [drift_test(1.0 + 0.05 * ar1(n, tau, rng)) for _ in range(300)]
    fired = sum(t.stationary is False for t in tests)
    assert fired <= 2, fired
    # the error's scatter sets the degrees of freedom: n_eff Var(ln(err / exact)) is
    # DRIFT_ERR_LOGVAR (3; measured 3.0 on 1000 seeds), the exact sd of delta from the pair
    # sums of rho(t) = a^t
    exact = _exact_delta_sd(n, tau, 0.05)
    ln_ratio = np.log([t.delta_err / exact for t in tests])
    n_eff = np.median([t.n_eff for t in tests])
    assert 0.5 * DRIFT_ERR_LOGVAR < n_eff * ln_ratio.var() < 1.5 * DRIFT_ERR_LOGVAR
    assert all(t.dof == pytest.approx(max(t.n_eff / (2 * DRIFT_ERR_LOGVAR), 4.0)) for t in tests)


def test_short_windows_still_flag_a_large_drift():
    """Power where the error is least certain (8 correlation times, critical z up to 6.6): a
    decay by 50 % of the mean over 40 samples (1.3 correlation times) on 5 % noise is flagged
    in most seeds (measured 26 of 40; 25 of 40 with nu = n_eff - 1), and a step of 1 (20 noise
    sd) over the first 10 % in every seed (|z| >= 8.6; with nu = n_eff - 1 only 17 of 20: the
    windows whose fit read the step as a long correlation had 1-2 dof, critical z up to 33)."""
    n, tau = 240, 30.0
    rng = np.random.default_rng(21)
    t = np.arange(n)
    decay = [drift_test(1.0 + 0.5 * np.exp(-t / 40.0) + 0.05 * ar1(n, tau, rng))
             for _ in range(40)]
    assert np.mean([d.stationary is False for d in decay]) >= 0.5
    assert np.median([d.z for d in decay]) < -6.0
    step = [drift_test(1.0 + (t < 24) * 1.0 + 0.05 * ar1(n, tau, rng)) for _ in range(20)]
    assert all(d.stationary is False and d.z < -d.z_crit for d in step)
