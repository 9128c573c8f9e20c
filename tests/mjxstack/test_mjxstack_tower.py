"""Pure-numpy tests of the tower geometry and the lane status logic."""

import numpy as np
import pytest

from mjxstack.config import PhysicsConfig
from mjxstack.errors import ConfigError
from mjxstack.tower import Limits, Status, release_pose, standing, step_status, tilt_deg

P = PhysicsConfig()
H = P.cube_size


def pose(x, y, z, quat=(1.0, 0.0, 0.0, 0.0)):
    return np.array([x, y, z, *quat])


def test_standing_requires_height_face_and_upright():
    good = pose(0.01, -0.01, 1.5 * H)
    assert standing(good[None], 1, P).tolist() == [True]
    too_far = pose(0.026, 0.0, 1.5 * H)  # centre beyond the face of the cube below
    fallen = pose(0.04, 0.0, 0.5 * H)
    s = np.sin(np.radians(20) / 2)
    tilted = pose(0.0, 0.0, 1.5 * H, (np.cos(np.radians(20) / 2), s, 0.0, 0.0))
    quarter = pose(0.0, 0.0, 1.5 * H, (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0))
    got = standing(np.stack([too_far, fallen, tilted, quarter]), 1, P)
    # A cube lying on another face is upright too: any face may be down.
    assert got.tolist() == [False, False, False, True]


def test_standing_checks_every_cube_of_the_tower():
    c1 = pose(0.01, 0.0, 1.5 * H)
    c2_ok = pose(0.02, 0.0, 2.5 * H)  # 1 cm over cube 1: fine relative to it
    c2_bad = pose(0.04, 0.0, 2.5 * H)  # 3 cm over cube 1: off its face
    q = np.stack([np.concatenate([c1, c2_ok]), np.concatenate([c1, c2_bad])])
    assert standing(q, 2, P).tolist() == [True, False]
    assert standing(np.full((1, 14), np.nan), 2, P).tolist() == [False]


def test_release_pose_is_relative_to_the_settled_cube_below():
    below = pose(0.003, -0.002, 1.5 * H - 1e-4)
    got = release_pose(below, np.array([0.01, 0.02, 0.03]), P)
    np.testing.assert_allclose(got, [0.013, 0.018, 1.5 * H - 1e-4 + H + 0.03, 1, 0, 0, 0])


def _status(qpos, qvel=None, anchor=None, counter=0, steps=0, status=Status.RUNNING, physics=P):
    qpos = np.atleast_2d(qpos)
    a, c, s, st = step_status(
        np,
        qpos,
        np.zeros((1, 6)) if qvel is None else np.atleast_2d(qvel),
        qpos.copy() if anchor is None else np.atleast_2d(anchor),
        np.array([counter]),
        np.array([steps]),
        np.array([status], np.int8),
        1,
        physics.free_base,
        Limits.of(physics),
    )
    return int(c[0]), int(s[0]), int(st[0])


def test_step_status_transitions():
    rest = pose(0.0, 0.0, 1.5 * H)
    window = P.settle_window
    far = pose(0.0, 0.0, 1.5 * H + 1.01 * P.settle_lin * window)  # moved too far
    assert _status(rest, anchor=far) == (0, 1, Status.RUNNING)
    assert _status(rest, counter=P.window_steps - 2) == (P.window_steps - 1, 1, Status.RUNNING)
    assert _status(rest, counter=P.window_steps - 1)[2] == Status.SETTLED
    assert _status(pose(0.05, 0, 0.02))[2] == Status.FELL
    assert _status(np.full(7, np.nan))[2] == Status.NONFINITE
    assert _status(rest, anchor=far, steps=P.max_steps - 1)[2] == Status.TIMEOUT
    # Decided lanes never change again.
    assert _status(rest, anchor=far, counter=3, steps=7, status=Status.FELL) == (3, 7, Status.FELL)


def test_at_rest_is_the_pose_over_the_window_not_the_speed_of_a_step():
    rest = pose(0.0, 0.0, 1.5 * H)
    # a stack vibrating in its contacts (fast, tiny) is at rest: its pose stays put
    buzz = np.array([0.003, 0.0, 0.003, 0.1, 0.0, 0.0])
    near = pose(0.0, 0.0, 1.5 * H + 2e-5)
    assert _status(near, buzz, anchor=rest, counter=4)[0] == 5
    # a turn beyond settle_ang * window from the anchored pose restarts the run
    angle = 1.01 * P.settle_ang * P.settle_window
    turned = rest.copy()
    turned[3:] = [np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)]
    assert _status(turned, anchor=rest, counter=4)[:2] == (0, 1)
    slightly = rest.copy()
    slightly[3:] = [np.cos(0.45 * angle), 0.0, 0.0, np.sin(0.45 * angle)]
    assert _status(slightly, anchor=rest, counter=4)[0] == 5
    # a slow steady slide below settle_lin on average is at rest; above it, not
    slow = pose(0.99 * P.settle_lin * P.settle_window, 0.0, 1.5 * H)
    fast = pose(1.01 * P.settle_lin * P.settle_window, 0.0, 1.5 * H)
    assert _status(slow, anchor=rest, counter=P.window_steps - 1)[2] == Status.SETTLED
    assert _status(fast, anchor=rest, counter=P.window_steps - 1)[:2] == (0, 1)


def test_tilt_of_identity_is_zero():
    assert tilt_deg(np.array([1.0, 0, 0, 0])) == pytest.approx(0.0)


@pytest.mark.parametrize(
    "change",
    [
        {"timestep": 0},
        {"solver": "magic"},
        {"condim": 2},
        {"iterations": 0},
        {"friction": float("nan")},
        {"settle_window": 5.0},
    ],
)
def test_physics_config_rejects_bad_values(change):
    with pytest.raises(ConfigError, match=next(iter(change))):
        PhysicsConfig(**change)


def test_status_labels_are_the_data_set_names():
    assert [s.label for s in Status] == [
        "running",
        "settled",
        "fell",
        "nonfinite",
        "timeout",
        "idle",
        "interpenetrating",
    ]
