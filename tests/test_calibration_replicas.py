"""Seed replicas and the seed-to-seed error in the calibration (calibration.replica_errors).

One run's blocking error misses the packing-to-packing part of the scatter
(docs/validation/dem.md).  The
calibration pools runs that differ only in the seed (error from their scatter) and adds the
measured seed-to-seed part to single runs.  These tests pin what is merged, what is refused and
how the weights change.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("lmfit")

import cohesive_rheology as cr
from cohesive_rheology import calibration as cal
from cohesive_rheology import closures as cl
from cohesive_rheology.dem import Scene
from dry_run_data import as_dem_rows  # noqa: E402

BASE = cr.parameter_set("hookean-vdw", 0.1)
ALL_ZERO = {r: (0.0, 0.0) for r in cal.SEED_REGIMES}


def row(seed=1, phi=0.64, gamma_hat=1e-3, bond=0.0, p=0.012, pe=2e-4, eta=0.26, ee=3e-3,
        engine="builtin", **scene):
    sc = Scene(phi=phi, gamma_hat=gamma_hat, bond=bond, cohesion="vdw" if bond else "none",
               n_particles=500, seed=seed, **scene).to_dict()
    return {**sc, "engine": engine, "status": "ok", "homogeneous": True, "pressure": p,
            "pressure_err": pe, "shear_stress": eta * p, "shear_stress_err": eta * pe,
            "stress_ratio": eta, "stress_ratio_err": ee, "inertial_number": gamma_hat / p**0.5,
            "source_file": f"f{seed}.csv"}


def frame(rows):
    return pd.DataFrame(rows, index=[10 * (i + 1) for i in range(len(rows))])


def test_pools_exactly_the_seed_replicas():
    ps = [0.0118, 0.0121, 0.0124, 0.0117]
    rows = [row(seed=s, p=p) for s, p in zip((1, 2, 3, 4), ps)]
    rows += [row(seed=1, theta=5e-5),              # other theta: another scene
             row(seed=2, engine="lammps"),         # other engine
             row(seed=1, phi=0.63)]                # other phi
    d = cal.replica_errors(frame(rows), BASE, seed_error=None, min_scatter_replicas=4)
    assert len(d) == 4
    pooled = d[d["n_replicas"] > 1]
    assert len(pooled) == 1
    r = pooled.iloc[0]
    assert r.name == 10                          # index of the group's first row
    assert r["seeds"] == "1,2,3,4" and r["pooled_index"] == "10;20;30;40"
    assert r["pressure"] == pytest.approx(np.mean(ps))
    # M = 4 = min_scatter_replicas: the error is the scatter's, std(ddof=1)/sqrt(M)
    assert r["pressure_err"] == pytest.approx(np.std(ps, ddof=1) / 2)
    assert r["pressure_err_run"] == pytest.approx(2e-4 / 2)
    assert r["source_file"] == "f1.csv + f2.csv + f3.csv + f4.csv"
    single = d[d["n_replicas"] == 1]
    assert sorted(single.index) == [50, 60, 70]
    assert (single["pressure_err"] == 2e-4).all()


def test_repeated_seed_in_a_group_is_refused():
    rows = [row(seed=1), row(seed=2), row(seed=2, p=0.013)]
    with pytest.raises(ValueError, match=r"repeated seed\(s\) \[2\].*same packing"):
        cal.replica_errors(frame(rows), BASE)


def test_repeated_row_labels_are_refused():
    """Row labels name the pooled rows (pooled_index); frames concatenated without
    ignore_index repeat them, which used to end in a wrong 'repeated seed' message."""
    rows = [row(seed=1), row(seed=2), row(seed=1, phi=0.63), row(seed=3)]
    df = pd.concat([pd.DataFrame(rows[:2]), pd.DataFrame(rows[2:])])   # labels 0, 1, 0, 1
    with pytest.raises(ValueError, match=r"row labels must be unique.*\[0, 1\]"):
        cal.replica_errors(df, BASE, seed_error=None)
    d = cal.replica_errors(df.reset_index(drop=True), BASE, seed_error=None,
                           min_scatter_replicas=2)
    assert sorted(d["seeds"]) == ["1", "1,2,3"]


def test_pooling_can_be_switched_off():
    rows = [row(seed=s, p=p) for s, p in zip((1, 2, 3, 4), [0.0118, 0.0121, 0.0124, 0.0117])]
    d = cal.replica_errors(frame(rows), BASE, pool_seeds=False, seed_error=None)
    assert len(d) == 4 and (d["n_replicas"] == 1).all()


def test_few_replicas_keep_at_least_the_model_error():
    """M = 2 with nearly equal values: the scatter error (one dof) would be tiny; the error is
    the model sqrt(mean(e^2) + (s p)^2) / sqrt(M) instead."""
    rows = [row(seed=1, p=0.01200), row(seed=2, p=0.01201)]
    s_p = 0.011
    d = cal.replica_errors(frame(rows), BASE, seed_error={r: (s_p, 0.004) for r in
                                                          cal.SEED_REGIMES})
    r = d.iloc[0]
    model = math.sqrt(2e-4**2 + (s_p * r["pressure"]) ** 2) / math.sqrt(2)
    assert r["pressure_err"] == pytest.approx(model)
    # with min_scatter_replicas = 2 the scatter alone
    d2 = cal.replica_errors(frame(rows), BASE, seed_error=None, min_scatter_replicas=2)
    assert d2.iloc[0]["pressure_err"] == pytest.approx(np.std([0.012, 0.01201], ddof=1) / 2**0.5)
    with pytest.raises(ValueError, match="min_scatter_replicas"):
        cal.replica_errors(frame(rows), BASE, min_scatter_replicas=1)


def test_seed_error_adds_in_quadrature_to_single_runs_and_changes_the_weights():
    rows = [row(seed=1, phi=0.64, p=0.012, pe=2e-4, eta=0.26, ee=3e-3),          # quasistatic
            row(seed=1, phi=0.55, gamma_hat=1e-2, p=5e-4, pe=1e-5, eta=0.47, ee=4e-3)]  # inertial
    se = {"quasistatic": (0.011, 0.004), "inertial": (0.02, 0.0),
          "intermediate": (0.011, 0.004), "cohesive": (0.03, 0.01)}
    d = cal.replica_errors(frame(rows), BASE, seed_error=se)
    assert list(d["seed_regime"]) == ["quasistatic", "inertial"]
    assert d.iloc[0]["pressure_err"] == pytest.approx(math.hypot(2e-4, 0.011 * 0.012))
    assert d.iloc[0]["stress_ratio_err"] == pytest.approx(math.hypot(3e-3, 0.004 * 0.26))
    assert d.iloc[1]["pressure_err"] == pytest.approx(math.hypot(1e-5, 0.02 * 5e-4))
    assert d.iloc[1]["stress_ratio_err"] == pytest.approx(4e-3)
    assert d.iloc[0]["pressure_err_run"] == 2e-4
    # the documented log-p weight: 1 / sqrt((e/p)^2 + s_p^2 + rel_floor^2)
    sig = cal.log_pressure_sigma(d, 0.02)
    assert sig[0] == pytest.approx(math.sqrt((2e-4 / 0.012) ** 2 + 0.011**2 + 0.02**2))
    off = cal.replica_errors(frame(rows), BASE, seed_error=None)
    assert list(off["pressure_err"]) == [2e-4, 1e-5]
    assert cal.log_pressure_sigma(off, 0.02)[0] == pytest.approx(math.hypot(2e-4 / 0.012, 0.02))


def test_pooled_rows_get_no_extra_seed_error():
    ps = [0.0118, 0.0121, 0.0124, 0.0117, 0.0122]
    rows = [row(seed=s, p=p) for s, p in zip(range(1, 6), ps)]
    d = cal.replica_errors(frame(rows), BASE, seed_error={r: (0.05, 0.05) for r in
                                                          cal.SEED_REGIMES},
                           min_scatter_replicas=5)
    assert d.iloc[0]["pressure_err"] == pytest.approx(np.std(ps, ddof=1) / 5**0.5)


def test_measured_table_is_read_and_looked_up_by_regime():
    t = cal.load_seed_scatter()
    assert {"quasistatic", "inertial", "intermediate", "cohesive"} <= set(t["regime"])
    assert {"measured"} <= set(t["status"])
    assert set(t["errors"]) == set(cal.ERROR_ESTIMATORS)

    def want(errors):
        qs = t[(t.contact == "hookean") & (t.cohesion == "none") & (t.regime == "quasistatic")
               & (t.quantity == "pressure") & (t.errors == errors)]
        return math.sqrt(max(qs["rel_var"].astype(float).mean(), 0.0))

    d = frame([row(phi=0.64), row(phi=0.64, seed=2)])
    d["error_estimator"] = ["current", "v0"]
    reg, sp, _ = cal.seed_scatter(d, BASE)
    assert list(reg) == ["quasistatic"] * 2
    assert sp[0] == pytest.approx(want("current")) and sp[1] == pytest.approx(want("v0"))
    assert 0.003 < want("current") < 0.03      # ~1 % at N = 500 (docs/validation/dem.md)
    # the old estimator's errors miss more than the seed part (1.3-1.6x short,
    # docs/validation/dem.md)
    assert want("v0") > want("current")
    d["error_estimator"] = ["current", "v1"]
    with pytest.raises(ValueError, match="unknown values"):
        cal.seed_scatter(d, BASE)
    reg, sp, se = cal.seed_scatter(frame([row(phi=0.59, bond=1e-3)]), BASE)
    assert reg[0] == "cohesive" and np.isfinite(sp[0]) and np.isfinite(se[0])


def test_table_lookup_by_contact_and_cohesion_with_fallbacks():
    """The documented lookup (seed_scatter): a row's own (contact, cohesion) entries, cohesion
    "none" outside the cohesive regime, then the Hookean entries of the same cohesion, then
    Hookean + vdW; the values are sqrt(max(mean rel_var, 0)) of the table's rows."""
    t = cal.load_seed_scatter()

    def want(contact, cohesion, regime, q):
        r = t[(t.contact == contact) & (t.cohesion == cohesion) & (t.regime == regime)
              & (t.quantity == q) & (t.errors == "current")]
        assert len(r), (contact, cohesion, regime, q)
        return math.sqrt(max(r["rel_var"].astype(float).mean(), 0.0))

    cases = [  # (row, contact, cohesion, regime expected, table entry expected)
        (row(phi=0.64), "hertz", "none", "quasistatic", ("hertz", "none")),        # its own
        (row(phi=0.60, gamma_hat=1e-2), "hertz", "none", "intermediate",
         ("hookean", "none")),                                       # no Hertz intermediate row
        (row(phi=0.59, bond=1e-2), "hookean", "rognon", "cohesive", ("hookean", "rognon")),
        (row(phi=0.59, bond=1e-3), "hertz", "vdw", "cohesive", ("hookean", "vdw")),  # no Hertz vdW
        (row(phi=0.55, gamma_hat=1e-2, bond=1e-6), "hookean", "vdw", "inertial",
         ("hookean", "none")),                                       # not cohesive: "none"
    ]
    d = frame([c[0] for c in cases])
    d["contact"] = [c[1] for c in cases]
    d["cohesion"] = [c[2] for c in cases]
    reg, sp, se = cal.seed_scatter(d, BASE)
    assert list(reg) == [c[3] for c in cases]
    for i, (_, _, _, regime, (contact, cohesion)) in enumerate(cases):
        assert sp[i] == pytest.approx(want(contact, cohesion, regime, "pressure")), i
        assert se[i] == pytest.approx(want(contact, cohesion, regime, "stress_ratio")), i
    # the own entries differ from the fallbacks, so the cases above tell them apart
    assert want("hertz", "none", "quasistatic", "pressure") != pytest.approx(
        want("hookean", "none", "quasistatic", "pressure"))
    assert want("hookean", "rognon", "cohesive", "pressure") != pytest.approx(
        want("hookean", "vdw", "cohesive", "pressure"))


def test_bad_seed_error_inputs():
    d = frame([row(phi=0.64)])
    with pytest.raises(ValueError, match="no entry for regime 'quasistatic'"):
        cal.seed_scatter(d, BASE, {"inertial": (0.01, 0.0)})
    with pytest.raises(ValueError, match=">= 0"):
        cal.seed_scatter(d, BASE, {r: (-0.01, 0.0) for r in cal.SEED_REGIMES})
    with pytest.raises(FileNotFoundError, match="seed_error=None"):
        cal.seed_scatter(d, BASE, "/nonexistent/seed.csv")


def test_calibrate_records_pooling_and_seed_option():
    """A quasistatic fit on synthetic replicas: the pooled groups and the seed values used
    are in the options; switching both off is recorded too."""
    true = dataclasses.replace(BASE.published(), alpha_inert=0.05, alpha_coh2=0.02)
    rng = np.random.default_rng(3)
    rows = []
    for phi in (0.62, 0.63, 0.64, 0.65):
        p0 = float(cl.pressure(phi, 1e-5, 0.0, true))
        for s in range(1, 5):
            rows.append(row(seed=s, phi=phi, gamma_hat=1e-5,
                            p=p0 * (1 + 0.02 * rng.standard_normal()), pe=0.01 * p0))
    fit = cal.calibrate(frame(rows), true, steps=("quasistatic",), fixed=("phi_c",))
    assert len(fit.options["pooled"]) == 4
    assert all(g["n_replicas"] == 4 for g in fit.options["pooled"])
    assert fit.steps["quasistatic"].n_points == 4
    assert fit.options["seed_error"] == "measured" and fit.options["pool_seeds"] is True
    # M = 4 < 8: the model error uses the quasistatic seed part, recorded as used
    s_qs = cal.seed_scatter(frame(rows[:1]), true)
    assert fit.options["seed_rel_by_regime"] == {
        "quasistatic": [pytest.approx(s_qs[1][0]), pytest.approx(s_qs[2][0])]}
    # M = 4 >= min_scatter_replicas: the scatter alone, no seed part used anywhere
    scat = cal.calibrate(frame(rows), true, steps=("quasistatic",), fixed=("phi_c",),
                         min_scatter_replicas=4)
    assert len(scat.options["pooled"]) == 4 and scat.options["seed_rel_by_regime"] == {}
    off = cal.calibrate(frame(rows), true, steps=("quasistatic",), pool_seeds=False,
                        seed_error=None)
    assert off.steps["quasistatic"].n_points == 16
    assert off.options["pooled"] == [] and off.options["seed_error"] is None


@pytest.mark.parametrize("m, kw", [
    (10, {"seed_error": None}),                                          # scatter error alone
    (3, {"seed_error": {r: (0.02, 0.0) for r in cal.SEED_REGIMES}}),      # M < 8: max with model
])
def test_synthetic_seed_scatter_coverage(m, kw):
    """Runs whose reported errors (0.5 %) miss a seed-to-seed scatter of 2 %: pooled replicas
    give fit errors that cover the true eps at about the nominal rate.  lmfit scales the
    covariance by the reduced chi-square, so the nominal 1-sigma rate is Student-t's with
    n - 2 = 6 degrees of freedom, P(|t| < 1) = 0.64.  Single runs with their own errors give a
    reduced chi-square ~17 ((0.02^2 + 0.005^2) / 0.005^2); with the seed part added, ~1."""
    from scipy import stats

    true = dataclasses.replace(BASE.published(), alpha_inert=0.05, alpha_coh2=0.02)
    rng = np.random.default_rng(11)
    phis = (0.62, 0.625, 0.63, 0.635, 0.64, 0.645, 0.65, 0.66)
    nominal = 2 * stats.t.cdf(1.0, len(phis) - 2) - 1
    inside, redchi = 0, []
    trials = 50
    for _ in range(trials):
        rows = []
        for phi in phis:
            p0 = float(cl.pressure(phi, 1e-5, 0.0, true))
            for s in range(1, m + 1):
                f = 1 + 0.02 * rng.standard_normal() + 0.005 * rng.standard_normal()
                rows.append(row(seed=s, phi=phi, gamma_hat=1e-5, p=p0 * f, pe=0.005 * p0))
        df = frame(rows)
        st = cal.calibrate(df, true, steps=("quasistatic",), rel_floor=0.0,
                           **kw).steps["quasistatic"]
        assert st.n_points == len(phis)
        inside += abs(st.values["eps"] - true.eps) <= st.stderr["eps"]
        redchi.append(st.redchi)
    frac = inside / trials
    assert abs(frac - nominal) < 0.15, (frac, nominal)   # binomial sd ~0.07 at 50 trials
    assert 0.5 < np.median(redchi) < 1.6
    # single runs (seed 1 of each phi): own errors only vs with the seed part
    one = df[df["seed"] == 1]
    kw1 = {"steps": ("quasistatic",), "rel_floor": 0.0}
    r_own = cal.calibrate(one, true, seed_error=None, **kw1).steps["quasistatic"].redchi
    r_seed = cal.calibrate(one, true, seed_error={r: (0.02, 0.0) for r in cal.SEED_REGIMES},
                           **kw1).steps["quasistatic"].redchi
    assert r_own > 4 * r_seed


def test_cli_sweep_replicas_then_calibrate_pools_them(tmp_path, capsys):
    """`replicas = 3` in a sweep TOML (dry run) -> `calibrate` pools the three seeds of each
    point; `--no-pool-seeds --seed-error off` fits every run on its own errors."""
    import json

    from cohesive_rheology.cli import build_parser

    out = tmp_path / "s.csv"
    toml = tmp_path / "s.toml"
    toml.write_text(f"""
name = "rep"
output = "{out}"
replicas = 3
[run]
strain = 2.0
average_strain = 1.0
[scene]
mu = 0.1
n_particles = 500
seed = 1
[[grid]]
phi = [0.54, 0.56, 0.58, 0.60, 0.605]
gamma_hat = [1e-5, 3e-5, 1e-4]
""")
    p = build_parser()
    args = p.parse_args(["sweep", str(toml), "--dry-run", "--workers", "0", "--no-progress",
                         "--output", str(out)])
    assert args.func(args) == 0
    assert "45 run (45 ok, 0 failed)" in capsys.readouterr().out
    fits = {}
    for tag, extra in (("pooled", []), ("single", ["--no-pool-seeds", "--seed-error", "off"])):
        f = tmp_path / f"{tag}.json"
        args = p.parse_args(["calibrate", str(as_dem_rows(out)),
                         "--steps", "inertial", "--out", str(f),
                             *extra])
        assert args.func(args) == 0
        fits[tag] = json.loads(f.read_text())
    assert len(fits["pooled"]["options"]["pooled"]) == 15
    assert {g["seeds"] for g in fits["pooled"]["options"]["pooled"]} == {"1,2,3"}
    assert fits["single"]["options"]["pooled"] == []
    assert fits["single"]["options"]["seed_error"] is None
    n_pooled = fits["pooled"]["steps"]["inertial"]["n_points"]
    assert fits["single"]["steps"]["inertial"]["n_points"] == 3 * n_pooled
    # the 1/N scaling of the seed part is on by default and can be switched off
    assert fits["pooled"]["options"]["seed_scale_with_n"] is True
    f = tmp_path / "unscaled.json"
    args = p.parse_args(["calibrate", str(as_dem_rows(out)),
                         "--steps", "inertial", "--out", str(f),
                         "--no-seed-scale-with-n"])
    assert args.func(args) == 0
    assert json.loads(f.read_text())["options"]["seed_scale_with_n"] is False


def test_seed_part_scales_as_one_over_n():
    """The table (N = 500) scaled to a run's N as variance / N (seed_scatter, scale_with_n):
    an N = 2000 run gets half the relative sd, the v0 entries (estimator deficit mixed in)
    are not scaled, and scale_with_n=False restores the table's value."""
    t = cal.load_seed_scatter()
    assert set(t["n_particles"].astype(int)) == {500}
    rows = [row(phi=0.64), row(phi=0.64, seed=2), row(phi=0.64, seed=3)]
    d = frame(rows)
    d["n_particles"] = [500, 2000, 2000]
    d["error_estimator"] = ["current", "current", "v0"]
    _, sp, se = cal.seed_scatter(d, BASE)
    assert sp[0] > 0 and se[0] > 0
    assert sp[1] == pytest.approx(sp[0] / 2) and se[1] == pytest.approx(se[0] / 2)
    _, sp_off, _ = cal.seed_scatter(d, BASE, scale_with_n=False)
    assert sp_off[1] == pytest.approx(sp[0]) and sp_off[0] == pytest.approx(sp[0])
    assert sp[2] == pytest.approx(sp_off[2])          # v0: never scaled
    # replica_errors passes it on: the N = 2000 single run gets the smaller seed error
    e = cal.replica_errors(d.iloc[:2], BASE, pool_seeds=False)
    p, pe = d["pressure"].to_numpy(float), d["pressure_err"].to_numpy(float)
    assert e["pressure_err"].iloc[1] == pytest.approx(math.hypot(pe[1], sp[0] / 2 * p[1]))
    e_off = cal.replica_errors(d.iloc[:2], BASE, pool_seeds=False, seed_scale_with_n=False)
    assert e_off["pressure_err"].iloc[1] > e["pressure_err"].iloc[1]


def test_seed_part_scaling_edge_cases(tmp_path):
    """_table_rel_sd / seed_scatter with N: states of different N_t in one table entry are
    averaged as N_t s_t^2 (the constant of s^2 = c / N), an entry with a state lacking N_t is
    not scaled, a negative mean variance gives 0, a row without N is not scaled, and an
    n_particles <= 0 (row or table) is refused."""
    t = cal.load_seed_scatter()
    cur = (t["errors"] == "current") & (t["contact"] == "hookean") & (t["cohesion"] == "none")
    qs = t[cur & (t["regime"] == "quasistatic")]
    rest = t[~(cur & (t["regime"] == "quasistatic"))]
    p0 = qs[qs.quantity == "pressure"].iloc[0].copy()
    p1 = p0.copy()
    p0["rel_var"], p0["n_particles"] = 4e-4, 500      # c = 0.2
    p1["rel_var"], p1["n_particles"] = 2e-4, 2000     # c = 0.4 -> <c> = 0.3
    r0 = qs[qs.quantity == "stress_ratio"].iloc[0].copy()
    r1 = r0.copy()
    r0["rel_var"], r0["n_particles"] = 1e-4, 500
    r1["rel_var"], r1["n_particles"] = -3e-4, math.nan   # no N_t: the entry is not scaled
    path = tmp_path / "seed.csv"
    pd.concat([rest, pd.DataFrame([p0, p1, r0, r1])]).to_csv(path, index=False)
    d = frame([row(phi=0.64), row(phi=0.64, seed=2), row(phi=0.64, seed=3)])
    d["n_particles"] = [500, 2000, math.nan]
    reg, sp, se = cal.seed_scatter(d, BASE, str(path))
    assert list(reg) == ["quasistatic"] * 3
    assert sp[0] == pytest.approx(math.sqrt(0.3 / 500))
    assert sp[1] == pytest.approx(math.sqrt(0.3 / 2000))
    assert sp[2] == pytest.approx(math.sqrt(3e-4))        # no N: the plain mean of rel_var
    assert list(se) == [0.0, 0.0, 0.0]                    # mean rel_var -1e-4 < 0, unscaled
    # without the column in the table nothing is scaled
    pd.concat([rest, pd.DataFrame([p0, p1, r0, r1])]).drop(columns="n_particles").to_csv(
        path, index=False)
    _, sp2, _ = cal.seed_scatter(d, BASE, str(path))
    assert sp2 == pytest.approx([math.sqrt(3e-4)] * 3)
    d["n_particles"] = [500, 0, 2000]
    with pytest.raises(ValueError, match="n_particles must be > 0"):
        cal.seed_scatter(d, BASE)
    p1["n_particles"] = -5
    pd.concat([rest, pd.DataFrame([p0, p1, r0, r1])]).to_csv(path, index=False)
    d["n_particles"] = [500, 2000, 2000]
    with pytest.raises(ValueError, match="n_particles must be > 0"):
        cal.seed_scatter(d, BASE, str(path))


def test_good_points_keeps_the_longest_of_one_trajectory():
    """Rows of one scene, seed and engine are one trajectory run to different lengths (the
    engine is deterministic), e.g. a fixed-transient run and its transient='auto' rerun: the
    longest is kept and the others are dropped with their reason, so calibrate does not meet
    them as repeated seeds (pool_seed_replicas refuses those)."""
    rows = [row(seed=1), row(seed=1, p=0.013), row(seed=2), row(seed=1, phi=0.63)]
    d = frame(rows)
    d["strain"] = [4.0, 9.0, 4.0, 4.0]
    d["transient"] = ["fixed", "auto", "fixed", "fixed"]
    g = cal.good_points(d)
    assert list(g.index) == [20, 30, 40]
    assert sum(v for k, v in g.attrs["excluded"].items() if "longer" in k) == 1
    r = cal.replica_errors(g, BASE, min_scatter_replicas=2)   # pools seeds 1 (long) and 2
    pooled = r[r["n_replicas"] == 2]
    assert len(pooled) == 1 and pooled.iloc[0]["pooled_index"] == "20;30"
    # a tie keeps the later row; rows of other engines are other trajectories
    d["strain"] = 4.0
    assert list(cal.good_points(d).index) == [20, 30, 40]
    d.loc[10, "engine"] = "lammps"
    assert list(cal.good_points(d).index) == [10, 20, 30, 40]


def test_seed_table_written_by_the_package_is_read_back(tmp_path):
    """write_seed_scatter writes what load_seed_scatter and seed_scatter read: rel_var is the
    excess variance over mean^2, and the unmeasured intermediate regime takes the quasistatic
    state's entries."""
    a = dict(mean=0.012, excess_var_raw=(0.011 * 0.012) ** 2, excess_var_err=1e-8, excess=1.32e-4,
             excess_rel=0.011, ratio=1.25, ratio_err=0.18, n_replicas=24)
    sc = dict(phi=0.64, gamma_hat=1e-3, bond=0.0, mu=0.1, n_particles=500)
    rows = [cal.seed_table_row(a, contact="hookean", cohesion=coh, regime=reg, quantity=q,
                               state=st, scene=sc, run_length="x", status="measured",
                               source="test", code_version="0")
            for st, reg, coh in (("quasistatic", "quasistatic", "none"),
                                 ("inertial", "inertial", "none"),
                                 ("vdw", "cohesive", "vdw"))
            for q in ("pressure", "stress_ratio")]
    path = tmp_path / "seed.csv"
    written = cal.write_seed_scatter(rows, path)
    assert len(written) == len(rows) + 2
    t = cal.load_seed_scatter(path)
    assert set(t["regime"]) == set(cal.SEED_REGIMES)
    inter = t[t["regime"] == "intermediate"]
    assert set(inter["status"]) == {"assumed: equal to the quasistatic state (not measured)"}
    df = pd.DataFrame([row(phi=0.64, gamma_hat=1e-5)])   # quasistatic under Table I
    reg, sp, _ = cal.seed_scatter(df, BASE, path, scale_with_n=False)
    assert reg[0] == "quasistatic" and sp[0] == pytest.approx(0.011, rel=1e-3)
    with pytest.raises(ValueError, match="lack columns"):
        cal.write_seed_scatter([{"contact": "hookean"}], path)
    with pytest.raises(ValueError, match="regime"):
        cal.seed_table_row(a, contact="hookean", cohesion="none", regime="viscous",
                           quantity="pressure", state="x", scene=sc)
