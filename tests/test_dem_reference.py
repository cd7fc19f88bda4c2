"""Bit-exact reference trajectories and a committed checkpoint of the built-in engine.

``tests/data/dem_reference.npz`` holds, for one cohesive Hookean and one cohesive Hertz scene,
the state (positions, peculiar velocities, angular velocities, forces, tangential springs) and
the sampled stress series after a few hundred shear steps; ``tests/data/dem_checkpoint_v3.npz``
is a format-3 checkpoint of the Hookean scene, interrupted part way.  The tests require exact
equality: the engine is compiled with ``fastmath={"contract"}`` only (no reassociation), so a
change of code layout that keeps the arithmetic gives the same bits on one machine.  A change
of the physics or of the order of floating-point operations fails them on purpose; then
regenerate with ``python tests/test_dem_reference.py`` and say why in the commit.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from cohesive_rheology.dem import Scene, run

DATA = Path(__file__).parent / "data"
REFERENCE = DATA / "dem_reference.npz"
CHECKPOINT = DATA / "dem_checkpoint_v3.npz"

#: the two scenes and their run lengths (about 300 steps each)
SCENES = {
    "hookean": (Scene(phi=0.6, gamma_hat=1e-2, n_particles=100, seed=5, contact="hookean",
                      cohesion="vdw", bond=1e-3, mu=0.3), 0.1),
    "hertz": (Scene(phi=0.6, gamma_hat=1e-2, n_particles=100, seed=5, contact="hertz",
                    cohesion="vdw", bond=1e-3, mu=0.1), 0.5),
}
#: arrays of a checkpoint compared bit for bit
STATE_KEYS = ("pos", "vel", "omega", "force", "torque", "hist", "nl_start", "nl_j", "fl_start",
              "fl_j", "sf", "sample_strain", "sample_stress", "sample_coordination")
#: strain at which the committed checkpoint was interrupted
INTERRUPT_STRAIN = 0.05


def _run_to_checkpoint(name: str, path: Path, **kw) -> object:
    scene, strain = SCENES[name]
    return run(scene, strain=strain, average_strain=strain / 2, progress=False, checkpoint=path,
               checkpoint_every=1e9, sample_every=25, **kw)


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in STATE_KEYS}


def write_reference() -> None:
    """Write both reference files with the code of this checkout."""
    import tempfile

    from cohesive_rheology.dem.builtin import RunInterrupted

    DATA.mkdir(exist_ok=True)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in SCENES:
            ck = Path(tmp) / f"{name}.npz"
            res = _run_to_checkpoint(name, ck)
            for k, v in _arrays(ck).items():
                out[f"{name}_{k}"] = v
            out[f"{name}_result"] = np.array([res.pressure, res.shear_stress, res.coordination,
                                              res.steps])
        ck = Path(tmp) / "interrupted.npz"
        with pytest.raises(RunInterrupted):
            _run_to_checkpoint("hookean", ck, _interrupt_at_strain=INTERRUPT_STRAIN)
        shutil.copy(ck, CHECKPOINT)
    np.savez_compressed(REFERENCE, **out)


@pytest.mark.parametrize("name", sorted(SCENES))
def test_trajectory_is_bit_identical_to_the_reference(name, tmp_path):
    ref = np.load(REFERENCE)
    ck = tmp_path / "run.npz"
    res = _run_to_checkpoint(name, ck)
    got = _arrays(ck)
    for k in STATE_KEYS:
        np.testing.assert_array_equal(got[k], ref[f"{name}_{k}"], err_msg=f"{name}: {k}")
    np.testing.assert_array_equal(
        [res.pressure, res.shear_stress, res.coordination, res.steps], ref[f"{name}_result"])


def test_committed_checkpoint_resumes_to_the_uninterrupted_run(tmp_path):
    with np.load(CHECKPOINT, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        assert meta["format"] == 3
        assert 0 < z["sf"][0] * SCENES["hookean"][0].shear_rate < SCENES["hookean"][1]
    ck = tmp_path / "resumed.npz"
    shutil.copy(CHECKPOINT, ck)
    res = _run_to_checkpoint("hookean", ck)
    ref_ck = tmp_path / "uninterrupted.npz"
    ref = _run_to_checkpoint("hookean", ref_ck)
    assert res.steps == ref.steps
    assert (res.pressure, res.shear_stress, res.coordination) == (
        ref.pressure, ref.shear_stress, ref.coordination)
    got, want = _arrays(ck), _arrays(ref_ck)
    for k in STATE_KEYS:
        np.testing.assert_array_equal(got[k], want[k], err_msg=k)


if __name__ == "__main__":
    write_reference()
