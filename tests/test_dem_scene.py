"""Scene validation and derived quantities (Sec. II definitions)."""

from __future__ import annotations

import math

import pytest

from cohesive_rheology.dem import Scene, run

GOOD = dict(phi=0.6, gamma_hat=1e-3)


@pytest.mark.parametrize(
    "bad, word",
    [
        (dict(phi=0.0), "phi"),
        (dict(phi=-0.1), "phi"),
        (dict(phi=0.71), "phi"),
        (dict(phi=float("nan")), "phi"),
        (dict(gamma_hat=0.0), "gamma_hat"),
        (dict(gamma_hat=-1e-3), "gamma_hat"),
        (dict(mu=-0.1), "mu"),
        (dict(contact="hooke"), "contact"),
        (dict(cohesion="jkr"), "cohesion"),
        (dict(cohesion="vdw", bond=-1e-4), "bond"),
        (dict(bond=1e-4), "cohesion='none'"),
        (dict(contact="hertz", cohesion="rognon", bond=1e-3), "rognon"),
        (dict(n_particles=49), "n_particles"),
        (dict(n_particles=100.5), "n_particles"),
        (dict(seed=-1), "seed"),
        (dict(restitution=0.0), "restitution"),
        (dict(restitution=1.2), "restitution"),
        (dict(dt_fraction=0.0), "dt_fraction"),
        (dict(dt_fraction=0.6), "dt_fraction"),
        (dict(theta=0.0), "theta"),
        (dict(cohesion="vdw", bond=1e-4, s_max=1e-6), "s_max"),
        (dict(kt_over_kn=0.0), "kt_over_kn"),
        (dict(phi=0.2, n_particles=50, cohesion="vdw", bond=1e-3, s_max=0.5, gamma_hat=1e-3), None),
    ],
)
def test_invalid_scenes_refused(bad, word):
    kw = dict(GOOD)
    kw.update(bad)
    if word is None:  # this one is valid: a small dilute box is big enough
        Scene(**kw)
        return
    with pytest.raises(ValueError, match=word.split("=")[0]):
        Scene(**kw)


def test_run_arguments_checked_before_work():
    sc = Scene(**GOOD, n_particles=100)
    for kw, word in [
        (dict(strain=0.0, average_strain=0.1), "strain"),
        (dict(strain=1.0, average_strain=2.0), "average_strain"),
        (dict(strain=1.0, average_strain=0.5, engine="gromacs"), "engine"),
        (dict(strain=1.0, average_strain=0.5, target_rel_err=-0.1), "target_rel_err"),
        (dict(strain=1.0, average_strain=0.5, max_strain=0.5, target_rel_err=0.1), "max_strain"),
    ]:
        with pytest.raises(ValueError, match=word):
            run(sc, **kw)


def test_derived_quantities():
    sc = Scene(**GOOD, n_particles=2000)
    assert sc.mass == pytest.approx(math.pi / 6)
    assert sc.box_length**3 * sc.phi == pytest.approx(2000 * math.pi / 6)
    assert sc.k_t == pytest.approx(2 / 7)  # Sec. II, k_t / k_n = 2/7
    w = math.sqrt(sc.k_n / sc.m_eff - sc.gamma_n**2 / 4)
    assert sc.t_c == pytest.approx(math.pi / w)
    assert sc.dt == pytest.approx(sc.t_c / 50)
    assert sc.shear_rate == sc.gamma_hat


def test_bond_number_definitions():
    # Sec. II: Hookean + vdW Bo* = A/(24 k theta^2 d^2); Hertz A/(24 k theta^2 d^3); Rognon N_A/(k d)
    for contact in ("hookean", "hertz"):
        sc = Scene(**GOOD, contact=contact, cohesion="vdw", bond=5e-4)
        assert sc.hamaker / (24 * sc.k_n * sc.theta**2) == pytest.approx(5e-4)
    sc = Scene(**GOOD, cohesion="rognon", bond=2e-3)
    assert sc.n_a == pytest.approx(2e-3)
    assert Scene(**GOOD).hamaker == 0.0
    assert Scene(**GOOD, cohesion="vdw", bond=1e-3).r_cut == pytest.approx(1.25)


def test_scene_round_trip_and_normalisation():
    sc = Scene(phi=0.58, gamma_hat=1e-3, contact="Hertz", cohesion="VDW", bond=1e-4)
    assert sc.contact == "hertz" and sc.cohesion == "vdw"
    assert Scene.from_dict(sc.to_dict()) == sc
    with pytest.raises(ValueError, match="unknown"):
        Scene.from_dict({**sc.to_dict(), "temperature": 1.0})
