"""Online floors that are not level (slam.online.floor_slope): the foot of a ramp is
found from the floor ahead rising against the floor under the head, a step or a bobbing
walk on level floor is not a ramp, and a ramp walk replayed through the live session
follows the ramp up. Its own seed: the head 0.445 m up at the end of the 0.507 m rise, its
height 4.4 cm off on average (c946904); with the gait held in turns and from 1 s into a
walk (8416b21) 0.17 m up, 19.4 cm off (the ramp's slope found at 6 % relaxed to 2.4 %);
at 7804aa5, level floors only, the head stayed level (0.47 m low at the end on seed 3)."""

from __future__ import annotations

import numpy as np
import pytest
from online_replays import height_errors, replayed

from slam.factors.walking import gait_residuals
from slam.online.floor_slope import FloorSlope

LEVEL = np.array([0.0, 0.0, 1.0, 0.0])  # the floor under the beam: z = 0


def _walk(floor, seconds: float, chase=lambda t: 0.0, seed: int = 0) -> FloorSlope:
    """A head walking along x at 1.1 m/s with the beam 2.25 m ahead, 10 rays per 20 ms
    keyframe interval on ``floor(x)`` (2 cm of noise), the head ``chase(t)`` off its eye
    height over the floor under it (the estimate's, lowered to keep the rays on a level
    floor), bobbing 2 cm."""
    rng = np.random.default_rng(seed)
    watch = FloorSlope()
    for t in np.arange(0.0, seconds, 0.02):
        head = np.array([1.1 * t, 0.0, 1.7])
        x = head[0] + 2.25 + rng.normal(0.0, 0.1, 10)
        points = np.column_stack([x, rng.normal(0.0, 0.05, 10), floor(x) + rng.normal(0.0, 0.02, 10)])
        watch.add(float(t), head, points, 0, LEVEL, chase(t) + 0.02 * np.sin(2 * np.pi * 2.0 * t))
    return watch


def test_the_foot_of_a_five_percent_ramp_is_a_new_sloped_floor_where_it_begins() -> None:
    ramp = _walk(lambda x: 0.05 * np.maximum(x - 4.0, 0.0), 2.6)
    ahead = ramp.change(LEVEL)
    assert ahead is not None and ahead.ramp
    slope = -ahead.model[0] / ahead.model[2]
    assert 0.04 < slope < 0.06, slope
    assert np.allclose(ahead.direction, [1.0, 0.0], atol=0.01)
    assert 4.0 < ahead.start < 5.3, ahead.start
    # through the footprints as they are, not below them
    assert abs(ahead.model[:3] @ [ahead.start, 0.0, 0.05 * (ahead.start - 4.0)] + ahead.model[3]) < 0.02


def test_a_ramp_the_estimate_has_followed_down_is_found_all_the_same() -> None:
    # the rays sit on the level floor (placed from a head lowered by the same amount)
    rise = lambda t: 0.05 * max(1.1 * t + 2.25 - 4.0, 0.0)  # noqa: E731
    ahead = _walk(lambda x: 0.0 * x, 2.6, chase=lambda t: -rise(t)).change(LEVEL)
    assert ahead is not None and ahead.ramp
    assert 0.04 < -ahead.model[0] / ahead.model[2] < 0.06


def test_level_floor_with_the_bob_and_a_step_up_are_no_ramp() -> None:
    assert _walk(lambda x: 0.0 * x, 3.0).change(LEVEL) is None
    step = _walk(lambda x: np.where(x > 4.5, 0.06, 0.0), 2.6)
    assert step.change(LEVEL) is None


def test_the_gait_on_a_ramp_holds_the_vertical_velocity_to_the_grade_with_its_jacobian() -> None:
    R = np.eye(3)[None]
    grade = np.array([[0.05, -0.02]])
    v = np.array([[1.1, 0.2, 1.1 * 0.05 - 0.2 * 0.02]])
    r, _, J_v, _ = gait_residuals(R, v, np.array([1.1]), True, grade)
    assert abs(r[0, 2]) < 1e-12
    eps = 1e-6
    numerical = [
        (gait_residuals(R, v + eps * np.eye(3)[j], np.array([1.1]), True, grade)[0] - r)[0] / eps
        for j in range(3)
    ]
    np.testing.assert_allclose(J_v[0], np.column_stack(numerical), atol=1e-6)


@pytest.mark.slow
def test_walking_up_a_ramp_online_the_head_follows_it_up() -> None:
    sim, session = replayed("walk_ramp")
    height = height_errors(sim, session)
    traj = session.result().trajectory
    _, truth = sim.truth.at(traj.t)
    # at 0c7aca2 (the first floor held level at once): mean 3.2 cm, max 8.2 cm, the head
    # 0.47 m up at the end; before it, on the wrong place on the ramp, 25-36 cm off
    assert height.mean() < 0.08, height.mean()
    assert traj.position[-1, 2] > truth[0, 2] + 0.40  # the ramp rises 0.5 m
    assert any(tr.ramp for tr in session.estimator.planes.tracks)
