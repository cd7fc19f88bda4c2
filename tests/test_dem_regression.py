"""Regression tests of the built-in DEM engine's memory safety.

The bug (issue 3 follow-up): the calibration sweep's worker died with glibc "double free" (also
seen as "corrupted size vs. prev_size") on the Hookean gamma_hat = 0.1 scenes of
``data/dem/inertial-mu0.1.toml`` (N = 500, seed 1, phi = 0.55, 0.59).  Those scenes resumed from
checkpoints written before the float state ``sf`` gained its 6th entry (the global step counter
that phases the stress sub-sampling, commit 9dd7a13); the checkpoint format number stayed 1, the
5-entry ``sf`` was loaded as it was, and ``run_steps`` (compiled without bounds checks) read and
wrote ``sf[5]``, 8 bytes past the array, at every step: heap corruption.  With
``NUMBA_BOUNDSCHECK=1`` the old code raises ``IndexError`` in ``run_steps``.

Now every checkpoint array is checked against the scene (a 5-entry ``sf`` is migrated), every
kernel that indexes with stored or computed indices validates its inputs before writing, a
position that is not finite or outside the box stops the run with a clear error instead of
giving a wild cell index, and a NaN velocity is a blow-up.  The end-to-end check runs in a
subprocess with the bounds-checked build (its own numba cache in a temporary folder).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from cohesive_rheology.dem.builtin import kernels as K
from cohesive_rheology.dem.builtin import (
    DEMBlowUpError,
    DEMState,
    RunInterrupted,
    advance,
    kernel_params,
    make_state,
    run_builtin,
)
from cohesive_rheology.dem.builtin.checkpoint import CHECKPOINT_FORMAT, load_checkpoint
from cohesive_rheology.dem.scene import Scene

#: small version of the crashing scene (Hookean, mu = 0.1, no cohesion, gamma_hat = 0.1)
SCENE = Scene(phi=0.58, gamma_hat=0.1, mu=0.1, contact="hookean", cohesion="none",
              n_particles=60, seed=1)
RUN = {"strain": 0.6, "average_strain": 0.3, "progress": False}


def _legacy_copy(src: Path, dst: Path) -> None:
    """Rewrite checkpoint ``src`` as the pre-9dd7a13 engine wrote it: format 1, 5-entry sf."""
    with np.load(src, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["meta"]))
    meta["format"] = 1
    arrays["meta"] = np.array(json.dumps(meta))
    arrays["sf"] = arrays["sf"][:5]
    np.savez(dst, **arrays)


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    """An interrupted run's checkpoint, its legacy (5-entry sf) copy and the uninterrupted run."""
    d = tmp_path_factory.mktemp("ckpt")
    ref = run_builtin(SCENE, **RUN)
    ck = d / "run.npz"
    with pytest.raises(RunInterrupted):
        run_builtin(SCENE, checkpoint=ck, checkpoint_every=1e9, _interrupt_at_strain=0.2, **RUN)
    legacy = d / "legacy.npz"
    _legacy_copy(ck, legacy)
    return ck, legacy, ref


def test_legacy_checkpoint_sf_is_migrated(checkpoints):
    ck, legacy, _ = checkpoints
    state, rows, _ = load_checkpoint(legacy, SCENE)
    assert state.sf.shape == (6,)  # old code: shape (5,), run_steps then writes sf[5]
    assert state.sf[5] == state.steps  # the step counter of the sub-sampling phase
    current, _, _ = load_checkpoint(ck, SCENE)
    np.testing.assert_array_equal(state.sf, current.sf)
    assert rows


def test_legacy_checkpoint_resumes_bit_for_bit(tmp_path, checkpoints):
    _, legacy, ref = checkpoints
    ck = tmp_path / "legacy.npz"
    ck.write_bytes(legacy.read_bytes())
    res = run_builtin(SCENE, checkpoint=ck, **RUN)
    assert res.steps == ref.steps
    assert res.pressure == ref.pressure
    assert res.shear_stress == ref.shear_stress
    # and what it writes now is the current format
    with np.load(ck, allow_pickle=False) as z:
        assert json.loads(str(z["meta"]))["format"] == CHECKPOINT_FORMAT == 3
        assert z["sf"].shape == (6,)
        assert "fl_start" in z.files and "fl_j" in z.files


def _corrupt(arrays: dict, name: str, value) -> dict:
    a = dict(arrays)
    a[name] = value
    return a


def test_inconsistent_checkpoint_arrays_are_refused(checkpoints):
    ck, _, _ = checkpoints
    with np.load(ck, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    n = SCENE.n_particles
    DEMState.from_arrays(SCENE, arrays)  # the genuine one loads
    nl_j = arrays["nl_j"].copy()
    nl_j[0] = n  # a partner index past the particle arrays
    start = arrays["nl_start"].copy()
    start[3] = start[-1] + 5  # rows pointing beyond the pair arrays
    pos = arrays["pos"].copy()
    pos[7, 2] = np.nan
    cases = {
        "sf": _corrupt(arrays, "sf", arrays["sf"][:4]),
        "nl_j": _corrupt(arrays, "nl_j", nl_j),
        "nl_start": _corrupt(arrays, "nl_start", start),
        "'pos'": _corrupt(arrays, "pos", pos),
        "'vel'": _corrupt(arrays, "vel", arrays["vel"][:-1]),
        "'hist'": _corrupt(arrays, "hist", arrays["hist"][:-1]),
        "ncell": _corrupt(arrays, "scalars", arrays["scalars"] * np.r_[1, 1, 1, 1, 50, 1, 1, 1]),
        "fl_j": _corrupt(arrays, "fl_j", np.r_[arrays["fl_j"], n]),
        "fl_start": _corrupt(arrays, "fl_start", arrays["fl_start"][:-1]),
    }
    for what, a in cases.items():
        with pytest.raises(ValueError, match=what):
            DEMState.from_arrays(SCENE, a)
    # a format-3 checkpoint without its far list is refused
    a = {k: v for k, v in arrays.items() if k not in ("fl_start", "fl_j")}
    with pytest.raises(ValueError, match="fl_start"):
        DEMState.from_arrays(SCENE, a, far_list_required=True)


def _one_list_copy(src: Path, dst: Path) -> None:
    """Rewrite checkpoint ``src`` as the engine before the near/far split wrote it: format 2,
    all pairs in one list (each row: its near pairs, then its far pairs, far springs zero)."""
    with np.load(src, allow_pickle=False) as z:
        a = {k: z[k] for k in z.files}
    n = a["nl_start"].shape[0] - 1
    start, js, hs = [0], [], []
    for i in range(n):
        p, q = a["nl_start"][i], a["nl_start"][i + 1]
        fp, fq = a["fl_start"][i], a["fl_start"][i + 1]
        js += list(a["nl_j"][p:q]) + list(a["fl_j"][fp:fq])
        hs += list(a["hist"][p:q]) + [np.zeros(3)] * int(fq - fp)
        start.append(len(js))
    a["nl_start"] = np.array(start, np.int64)
    a["nl_j"] = np.array(js, np.int64)
    a["hist"] = np.array(hs).reshape(-1, 3)
    a["capacity"] = np.array([len(js) + 100])
    for k in ("fl_start", "fl_j", "far_capacity"):
        del a[k]
    meta = json.loads(str(a["meta"]))
    meta["format"] = 2
    a["meta"] = np.array(json.dumps(meta))
    np.savez(dst, **a)


def test_one_list_checkpoint_of_a_vdw_scene_is_split_at_load(tmp_path):
    # a format-2 checkpoint (one pair list) of a vdW scene: the list is rebuilt into near and
    # far lists at load, the springs of the touching pairs carried over; the forces are those
    # of the state that was written, and the run resumes
    sc = SCENE.replace(cohesion="vdw", bond=1e-3)
    ck = tmp_path / "run.npz"
    with pytest.raises(RunInterrupted):
        run_builtin(sc, checkpoint=ck, checkpoint_every=1e9, _interrupt_at_strain=0.2, **RUN)
    old = tmp_path / "old.npz"
    _one_list_copy(ck, old)
    cur, _, _ = load_checkpoint(ck, sc)
    st, rows, _ = load_checkpoint(old, sc)
    assert rows and cur.n_far > 0 and st.n_far > 0
    prm = kernel_params(sc)
    out = []
    for s_ in (cur, st):
        f = np.zeros_like(s_.force)
        t = np.zeros_like(s_.torque)
        a = np.zeros(K.N_ACC)
        K.compute_forces(s_.pos, s_.vel, s_.omega, s_.nl_start, s_.nl_j, s_.hist, s_.fl_start,
                         s_.fl_j, s_.L, s_.sf[1], s_.gdot, prm, sc.dt, False, f, t, a, True)
        out.append((f, t, a))
    for x, y in zip(*out):
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-12 * np.abs(x).max())
    # the same touching pairs with the same springs (near lists of both hold all of them)
    def springs(s_):
        return {(i, int(s_.nl_j[k])): tuple(s_.hist[k]) for i in range(s_.n)
                for k in range(s_.nl_start[i], s_.nl_start[i + 1]) if np.any(s_.hist[k])}
    assert springs(st) == springs(cur) and springs(cur)
    res = run_builtin(sc, checkpoint=old, **RUN)
    ref = run_builtin(sc, checkpoint=ck, **RUN)
    assert res.steps == ref.steps  # (the list build at load changes the round-off only)
    assert np.isfinite(res.pressure) and res.pressure > 0.0


def test_one_list_checkpoint_without_vdw_resumes_bit_for_bit(tmp_path, checkpoints):
    # without vdW every pair is near: the one list of a format-2 checkpoint is used as it is
    ck, _, ref = checkpoints
    old = tmp_path / "old.npz"
    _one_list_copy(ck, old)
    res = run_builtin(SCENE, checkpoint=old, **RUN)
    assert res.steps == ref.steps
    assert res.pressure == ref.pressure
    assert res.shear_stress == ref.shear_stress


def _state(sc=SCENE):
    m = 4
    g = (np.arange(m) + 0.5) * sc.box_length / m
    pos = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T[: sc.n_particles]
    rng = np.random.default_rng(0)
    pos = pos + rng.normal(0.0, 0.02, pos.shape)
    return make_state(sc, pos, vel=rng.normal(0.0, 0.05, pos.shape))


def test_run_steps_refuses_a_short_float_state_before_writing():
    st = _state()
    st._ensure_scratch()
    s = st.scratch
    before = st.pos.copy()
    sf5 = st.sf[:5].copy()
    with pytest.raises(ValueError, match="sf must hold"):
        K.run_steps(st.pos, st.vel, st.omega, st.force, st.torque, st.disp, st.nl_start, st.nl_j,
                    st.hist, st.fl_start, st.fl_j, s["nb_start"], s["nb_j"], s["nb_hist"],
                    s["nbf_start"], s["nbf_j"], s["head"], s["nxt"], s["stamp"], st.L, st.ncell,
                    st.r_list, st.r_near, st.skin, st.gdot, kernel_params(SCENE), SCENE.dt, 10,
                    sf5, np.zeros(K.N_ACC), 0.25, 10.0, 1)
    np.testing.assert_array_equal(st.pos, before)


@pytest.mark.parametrize("cohesion", [{}, {"cohesion": "vdw", "bond": 1e-3}])
def test_tiny_capacity_grows_and_drops_no_pair(cohesion):
    # pair lists with room for 4 pairs must be grown (NEED_CAPACITY / NEED_FAR_CAPACITY, step
    # redone) and give exactly the trajectory of lists that were large enough from the start
    sc = SCENE.replace(**cohesion)
    prm = kernel_params(sc)
    a = _state(sc)
    b = _state(sc)
    b.nl_j = b.nl_j[:4].copy()
    b.hist = b.hist[:4].copy()
    b.fl_j = b.fl_j[:4].copy()
    b.nl_start[:] = 0  # empty, consistent lists: rebuilt at the first step
    b.fl_start[:] = 0
    b.sf[4] = 10.0  # force that rebuild
    b.scratch = {}
    a.sf[4] = 10.0
    for _ in range(5):
        advance(a, prm, sc.dt, 40, np.zeros(K.N_ACC))
        advance(b, prm, sc.dt, 40, np.zeros(K.N_ACC))
    assert b.nl_j.shape[0] >= b.n_near > 4
    assert b.fl_j.shape[0] >= b.n_far
    if cohesion:
        assert b.n_far > 4
    else:
        assert b.n_far == 0  # no vdW: r_list = d + skin, every pair is near
    assert (b.n_near, b.n_far) == (a.n_near, a.n_far)
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_array_equal(a.vel, b.vel)


def test_nan_velocity_is_a_blow_up_not_silent():
    # NaN fails every comparison, so the old speed check never saw it; the NaN positions then
    # gave a wild cell index (int(nan)) at the next list build
    st = _state()
    st.vel[11, 0] = np.nan
    with pytest.raises(DEMBlowUpError, match="infinite or NaN"):
        advance(st, kernel_params(SCENE), SCENE.dt, 50, np.zeros(K.N_ACC))


def test_position_outside_the_box_is_refused_at_the_build():
    st = _state()
    st.pos[5, 0] = np.nan
    with pytest.raises(DEMBlowUpError, match="particle 5"):
        st.rebuild()
    st = _state()
    st.pos[9, 2] = -3.0 * st.L
    m, _ = K.build_neighbor_list(st.pos, st.L, 0.0, st.r_list, st.r_near, st.ncell,
                                 st.scratch["head"], st.scratch["nxt"], st.scratch["stamp"],
                                 st.nl_start, st.nl_j, st.hist, st.scratch["nb_start"],
                                 st.scratch["nb_j"], st.scratch["nb_hist"],
                                 st.scratch["nbf_start"], st.scratch["nbf_j"])
    assert m == -1 - 9


BOUNDSCHECKED = textwrap.dedent(
    """
    import json, sys
    from pathlib import Path
    import numpy as np
    from numba.core import config
    assert config.BOUNDSCHECK, "bounds checking is not on"
    sys.path.insert(0, sys.argv[2])
    from test_dem_regression import SCENE, RUN, _legacy_copy
    from cohesive_rheology.dem.builtin import kernels as K
    from cohesive_rheology.dem.builtin import (DEMBlowUpError, RunInterrupted, run_builtin,
                                              make_state, kernel_params)
    d = Path(sys.argv[1])
    ck = d / "run.npz"
    try:
        run_builtin(SCENE, checkpoint=ck, checkpoint_every=1e9, _interrupt_at_strain=0.2, **RUN)
    except RunInterrupted:
        pass
    _legacy_copy(ck, ck)  # the sweep's crashing case: a format-1 checkpoint with a 5-entry sf
    r = run_builtin(SCENE, checkpoint=ck, **RUN)
    print("legacy resume", r.steps, r.pressure)
    # build arrays shorter than the pair list: the build must stop at their end
    st = make_state(SCENE, np.load(ck)["pos"])
    st._ensure_scratch()
    s = st.scratch
    sf = st.sf.copy()
    sf[4] = 10.0  # rebuild at once
    out = K.run_steps(st.pos, st.vel, st.omega, st.force, st.torque, st.disp, st.nl_start,
                      st.nl_j, st.hist, st.fl_start, st.fl_j, s["nb_start"], s["nb_j"][:3].copy(),
                      s["nb_hist"][:3].copy(), s["nbf_start"], s["nbf_j"], s["head"], s["nxt"],
                      s["stamp"], st.L, st.ncell, st.r_list, st.r_near, st.skin, st.gdot,
                      kernel_params(SCENE), SCENE.dt, 5, sf, np.zeros(K.N_ACC), 0.25, 10.0, 1)
    assert out[0] == K.NEED_CAPACITY and out[3] > 3, out
    # the same for the far list of a vdW scene
    sc = SCENE.replace(cohesion="vdw", bond=1e-3)
    st = make_state(sc, np.load(ck)["pos"])
    s = st.scratch
    sf = st.sf.copy()
    sf[4] = 10.0
    out = K.run_steps(st.pos, st.vel, st.omega, st.force, st.torque, st.disp, st.nl_start,
                      st.nl_j, st.hist, st.fl_start, st.fl_j, s["nb_start"], s["nb_j"],
                      s["nb_hist"], s["nbf_start"], s["nbf_j"][:3].copy(), s["head"], s["nxt"],
                      s["stamp"], st.L, st.ncell, st.r_list, st.r_near, st.skin, st.gdot,
                      kernel_params(sc), sc.dt, 5, sf, np.zeros(K.N_ACC), 0.25, 10.0, 1)
    assert out[0] == K.NEED_FAR_CAPACITY and out[3] > 3, out
    # extreme scenes, short: they may blow up (clear error) but never index out of bounds
    for kw in (dict(phi=0.64, gamma_hat=0.3, contact="hookean", cohesion="vdw", bond=1e-2),
               dict(phi=0.50, gamma_hat=0.3, contact="hertz", cohesion="vdw", bond=1e-2),
               dict(phi=0.66, gamma_hat=0.1, contact="hookean", cohesion="none", bond=0.0)):
        try:
            r = run_builtin(SCENE.replace(**kw), strain=0.4, average_strain=0.2, progress=False)
            print(kw, "ok", r.extra["max_overlap"])
        except DEMBlowUpError as e:
            print(kw, "blow-up:", str(e)[:80])
    print("BOUNDSCHECKED-OK")
    """
)


def test_sweep_crash_scene_under_bounds_checking(tmp_path):
    """The crashing case (legacy checkpoint of a gamma_hat = 0.1 Hookean scene resumed) plus
    short extreme scenes with the bounds-checked build: old code raises IndexError here."""
    env = dict(os.environ, NUMBA_BOUNDSCHECK="1", NUMBA_CACHE_DIR=str(tmp_path / "nbcache"))
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run(
        [sys.executable, "-c", BOUNDSCHECKED, str(tmp_path), str(Path(__file__).parent)],
        env=env, capture_output=True, text=True, timeout=600, check=False,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "BOUNDSCHECKED-OK" in out.stdout
