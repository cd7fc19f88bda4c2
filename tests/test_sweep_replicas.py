"""Seed replicas in sweeps (``replicas = n``): the points a calibration pools."""

from __future__ import annotations

import textwrap

import pytest

from cohesive_rheology.sweep import Sweep, grid, load_sweep, replicate


def _toml(tmp_path, body: str):
    p = tmp_path / "s.toml"
    p.write_text(textwrap.dedent(body))
    return p


def test_toml_replicas_top_level_and_override(tmp_path):
    p = _toml(tmp_path, """
        name = "r"
        replicas = 3
        [run]
        strain = 1.0
        average_strain = 0.5
        [scene]
        n_particles = 100
        seed = 10
        [[grid]]
        phi = [0.55, 0.58]
        gamma_hat = 1e-3
        [[points]]
        phi = 0.6
        gamma_hat = 1e-3
        replicas = 2
        seed = 40
    """)
    sw = load_sweep(p, output=tmp_path / "r.csv")
    got = [(pt.scene.phi, pt.scene.seed) for pt in sw.points]
    assert got == [(0.55, 10), (0.55, 11), (0.55, 12), (0.58, 10), (0.58, 11), (0.58, 12),
                   (0.6, 40), (0.6, 41)]
    # replicas differ in the seed only: same scene otherwise, distinct keys
    a, b = sw.points[0], sw.points[1]
    da, db = a.scene.to_dict(), b.scene.to_dict()
    assert {k for k in da if da[k] != db[k]} == {"seed"}
    assert a.key != b.key


def test_replicas_default_is_one_point(tmp_path):
    p = _toml(tmp_path, """
        [[grid]]
        phi = [0.55]
        gamma_hat = 1e-3
    """)
    assert len(load_sweep(p).points) == 1


@pytest.mark.parametrize("bad", [0, -1, 2.5, True, "3"])
def test_bad_replicas_refused(tmp_path, bad):
    val = f'"{bad}"' if isinstance(bad, str) else str(bad).lower()
    p = _toml(tmp_path, f"""
        replicas = {val}
        [[grid]]
        phi = 0.55
        gamma_hat = 1e-3
    """)
    with pytest.raises(ValueError, match="replicas must be an integer >= 1"):
        load_sweep(p)
    with pytest.raises(ValueError, match="replicas must be an integer >= 1"):
        grid({"phi": [0.55]}, gamma_hat=1e-3, replicas=bad)


def test_replicas_colliding_with_a_seed_axis_are_refused(tmp_path):
    pts = grid({"phi": [0.55], "seed": [1, 2]}, gamma_hat=1e-3, replicas=2)  # seeds 1,2,2,3
    assert sorted(p.scene.seed for p in pts) == [1, 2, 2, 3]
    with pytest.raises(ValueError, match="same scene twice"):
        Sweep("dup", pts, tmp_path / "d.csv")


def test_replicate_python_api():
    pts = replicate(grid({"phi": [0.58, 0.60]}, gamma_hat=1e-3, seed=1), 3)
    assert [(p.scene.phi, p.scene.seed) for p in pts] == [
        (0.58, 1), (0.58, 2), (0.58, 3), (0.6, 1), (0.6, 2), (0.6, 3)]
    assert replicate(pts, 1) == pts
    # a numpy integer count is an integer (as for Scene.n_particles / seed)
    import numpy as np

    assert replicate(pts[:1], np.int64(2)) == replicate(pts[:1], 2)
