"""Physics tests: MJX against itself (batching, batch size, compilation) and against native.

Compilation dominates here (tens of seconds per distinct shape on a 2-core CPU), so the module
uses few shapes: batch 64 for one and two cubes, and batch 16 for one cube.  JAX's persistent
cache (``mjxstack.jaxsetup``) makes later runs load them instead.
"""

import importlib

import numpy as np
import pandas as pd
import pytest

from mjxstack import mjx_backend
from mjxstack.config import PhysicsConfig
from mjxstack.experiments import experiment
from mjxstack.simulate import simulate
from mjxstack.tower import Status

P = PhysicsConfig()
BATCH = 64


@pytest.fixture(scope="module")
def e1_params():
    return experiment("e1").sample(11, 0, 160)


@pytest.fixture(scope="module")
def e1_mjx(e1_params):
    return simulate(e1_params, P, backend="mjx", batch=BATCH)


@pytest.fixture(scope="module")
def towers():
    params = experiment("e2", n_cubes=2).sample(5, 0, 96)
    return params, simulate(params, P, backend="mjx", batch=BATCH)


def outcome_columns(frame, n):
    return frame[[f"onTop_{i}" for i in range(1, n + 1)]].astype(int)


def test_one_tower_alone_equals_it_in_a_full_batch(e1_params, e1_mjx):
    # Each lane is independent of the others sharing its batch: simulate a few towers one at a
    # time (the other lanes idle) and compare with the full-batch run.
    for k in (0, 17, 101):
        alone = simulate(e1_params[k : k + 1], P, backend="mjx", batch=BATCH)
        pd.testing.assert_frame_equal(
            alone.reset_index(drop=True), e1_mjx.iloc[k : k + 1].reset_index(drop=True)
        )


def test_results_do_not_depend_on_the_batch_size(e1_params, e1_mjx):
    small = simulate(e1_params, P, backend="mjx", batch=16)
    pd.testing.assert_frame_equal(small, e1_mjx)


@pytest.mark.slow
def test_other_physics_numbers_do_not_retrace(monkeypatch, e1_params, e1_mjx):
    # Count traces where they happen: the chunk calls mjx.step once per trace of its scan body.
    import jax

    real_step = mjx_backend.mjx.step
    traces = []

    def counting_step(m, d):
        traces.append(1)
        return real_step(m, d)

    monkeypatch.setattr(mjx_backend.mjx, "step", counting_step)
    jax.clear_caches()  # the first call below must trace, or the test proves nothing
    first = simulate(e1_params[::-1].copy(), P, backend="mjx", batch=BATCH)
    assert len(traces) >= 1
    pd.testing.assert_frame_equal(first.iloc[::-1].reset_index(drop=True), e1_mjx)
    n = len(traces)
    other = P.replace(friction=0.9, timestep=0.004, settle_lin=4e-3, time_limit=2.0)
    changed = simulate(e1_params, other, backend="mjx", batch=BATCH)
    assert len(traces) == n, "friction, timestep and thresholds must be traced values"
    # ... and they are used: another friction and timestep give other settled poses.
    assert not np.allclose(changed["x_1"].to_numpy(), e1_mjx["x_1"].to_numpy(), equal_nan=True)


def test_an_exception_mid_run_leaves_the_next_run_correct(e1_params, e1_mjx):
    def fail_on_first_decision(done, added):
        if done:
            raise RuntimeError("progress callback failed")

    with pytest.raises(RuntimeError, match="progress callback failed"):
        simulate(e1_params, P, backend="mjx", batch=BATCH, progress=fail_on_first_decision)
    pd.testing.assert_frame_equal(simulate(e1_params, P, backend="mjx", batch=BATCH), e1_mjx)


def test_mjx_agrees_with_native_mujoco(e1_params, e1_mjx, towers):
    native = simulate(e1_params, P, backend="native", batch=BATCH)
    agree = (native["onTop_1"] == e1_mjx["onTop_1"]).mean()
    assert agree >= 0.97, f"onTop agreement {agree:.3f}"
    both = (native["onTop_1"] == 1) & (e1_mjx["onTop_1"] == 1)
    dx = np.abs(
        native.loc[both, ["x_1", "y_1", "z_1"]].to_numpy()
        - e1_mjx.loc[both, ["x_1", "y_1", "z_1"]].to_numpy()
    )
    assert np.median(dx) < 1e-3
    params, mjx_towers = towers
    native_towers = simulate(params, P, backend="native", batch=BATCH)
    tower_agree = (
        (outcome_columns(native_towers, 2) == outcome_columns(mjx_towers, 2)).all(1).mean()
    )
    assert tower_agree >= 0.95, f"tower outcome agreement {tower_agree:.3f}"


def test_a_failed_stage_stops_the_tower(towers):
    params, frame = towers
    top = outcome_columns(frame, 2).to_numpy()
    assert ((top[:, 0] == 0) <= (top[:, 1] == 0)).all()
    assert 0 < top[:, 0].mean() < 1 and 0 < top[:, 1].mean() < 1
    stopped = top[:, 0] == 0
    assert frame.loc[stopped, "status_2"].isna().all()
    assert frame.loc[~stopped, "status_2"].notna().all()
    # Offsets are relative to the settled centre of the cube below.
    standing_ = top[:, 1] == 1
    rel = frame.loc[standing_, "x_2"] - frame.loc[standing_, "x_1"]
    np.testing.assert_allclose(rel, params[standing_, 1, 0], atol=4e-3)


def test_failures_rise_with_offset_beyond_the_half_size():
    xs = np.array([0.0, 0.01, 0.02, 0.0285, 0.035, 0.045])
    params = np.stack([xs, np.zeros_like(xs), np.full_like(xs, 0.01)], axis=1)[:, None, :]
    out = simulate(params, P, backend="mjx", batch=BATCH)
    assert out["onTop_1"].astype(int).tolist() == [1, 1, 1, 0, 0, 0]


def test_failure_rate_grows_with_offset_in_random_drops(e1_params, e1_mjx):
    r = np.max(np.abs(e1_params[:, 0, :2]), axis=1)
    top = e1_mjx["onTop_1"].astype(int).to_numpy()
    inner, outer = top[r < 0.02].mean(), top[r > 0.027].mean()
    assert inner > 0.9 and outer < 0.2


class _NanRunner:
    n_upper = 1

    def run(self, qpos0, qvel0, progress=None):
        from mjxstack.stage import StageResult

        n = len(qpos0)
        return StageResult(
            qpos=np.full_like(qpos0, np.nan),
            qvel=np.full_like(qvel0, np.nan),
            status=np.full(n, Status.NONFINITE, np.int8),
            steps=np.ones(n, np.int32),
            rest_steps=np.zeros(n, np.int32),
        )


def test_a_nonfinite_state_is_never_a_silent_outcome(monkeypatch):
    sim_mod = importlib.import_module("mjxstack.simulate")

    monkeypatch.setattr(sim_mod, "runner", lambda *a, **k: _NanRunner())
    out = sim_mod.simulate(np.array([[[0.0, 0.0, 0.01], [0.0, 0.0, 0.01]]]), P, backend="mjx")
    assert out["onTop_1"].isna().all() and out["onTop_2"].isna().all()
    assert out["nonfinite_1"].all() and out["status_1"].tolist() == ["nonfinite"]


def test_native_physics_that_blow_up_are_nonfinite_not_reset(tmp_path, monkeypatch):
    # MuJoCo resets an unstable lane to the model's initial pose and goes on with finite
    # numbers (here: a cube at rest above the base, which would score as standing); the
    # backend must see the reset and record the lane as non-finite, as MJX does.
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT here
    params = np.array([[[0.0, 0.0, 0.01]], [[0.01, -0.01, 0.05]]])
    out = simulate(params, PhysicsConfig(friction=1e300), backend="native", batch=2)
    assert out["onTop_1"].isna().all(), out[["onTop_1", "status_1"]]
    assert out["nonfinite_1"].all() and set(out["status_1"]) == {"nonfinite"}
    # stable physics are untouched by the check
    fine = simulate(params, P, backend="native", batch=2)
    assert fine["onTop_1"].tolist() == [1, 1] and not fine["nonfinite_1"].any()


def test_cubes_inside_each_other_are_their_own_status_never_an_outcome(tmp_path, monkeypatch):
    from mjxstack.tower import interpenetrating

    half = P.half
    stacked = np.array([0.0, 0.0, 3 * half, 1, 0, 0, 0])  # on the base: fine
    inside = np.array([0.002, 0.0, 1.2 * half, 1, 0, 0, 0])  # in the base
    beside = np.array([0.08, 0.0, half, 1, 0, 0, 0])  # on the table next to it: fine
    sunk = np.array([0.08, 0.0, 0.3 * half, 1, 0, 0, 0])  # fell through the table: no contact
    got = interpenetrating(np.stack([stacked, inside, beside, sunk]), 1, P)
    assert got.tolist() == [False, True, False, False]
    # a free base has a contact with the table: sunk into it is impossible
    free = P.replace(free_base=True)
    base_sunk = np.concatenate([[0.0, 0.0, 0.3 * half, 1, 0, 0, 0], stacked])
    base_ok = np.concatenate([[0.0, 0.0, half, 1, 0, 0, 0], stacked])
    assert interpenetrating(np.stack([base_sunk, base_ok]), 1, free).tolist() == [True, False]
    # cube 2 fell through cube 0 (no contact pair between them): a failure, not impossible
    cube1 = np.array([0.0, 0.0, 3 * half, 1, 0, 0, 0])
    through = np.array([0.001, 0.0, 1.1 * half, 1, 0, 0, 0])
    assert not interpenetrating(np.concatenate([cube1, through])[None], 2, P)[0]
    # extreme friction leaves cubes inside the base: recorded as such, no outcome
    monkeypatch.chdir(tmp_path)
    params = np.array([[[0.0, 0.0, 0.01]], [[0.005, -0.005, 0.05]]])
    out = simulate(params, PhysicsConfig(friction=10.0), backend="native", batch=2)
    assert set(out["status_1"]) == {"interpenetrating"}, out[["status_1", "z_1"]]
    assert out["onTop_1"].isna().all() and not out["nonfinite_1"].any()


def test_centred_towers_of_the_tallest_supported_height_stand():
    from mjxstack.experiments import MAX_CUBES

    rng = np.random.default_rng(7)
    n = 12
    params = np.empty((n, MAX_CUBES, 3))
    params[:, :, :2] = rng.uniform(-0.001, 0.001, (n, MAX_CUBES, 2))  # centred within 1 mm
    params[:, :, 2] = rng.uniform(0.005, 0.006, (n, MAX_CUBES))
    out = simulate(params, P, backend="native", batch=n)
    assert (out[f"onTop_{MAX_CUBES}"] == 1).all(), out.filter(like="onTop").sum().tolist()


def test_taller_towers_are_refused_naming_the_limit():
    from mjxstack.errors import ConfigError, ParamsError
    from mjxstack.experiments import MAX_CUBES
    from mjxstack.params import check_params

    with pytest.raises(ConfigError, match=rf"\[1, {MAX_CUBES}\]"):
        experiment("e2", n_cubes=MAX_CUBES + 1)
    with pytest.raises(ParamsError, match=f"at most {MAX_CUBES}"):
        check_params(np.zeros((1, MAX_CUBES + 1, 3)) + [0, 0, 0.01])
