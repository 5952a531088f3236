"""A ramp's foot told from a step (slam.online.floor_slope): a floor profile that keeps
rising past its kink is a ramp, a jump between two level floors is not, nor the estimate's
own slopes (a step's edge taken in over a fraction of a metre, a floor landmark turning
under the footprints); on the simulator's step corridor replayed online no ramp is made
(main at 334a7e2 made four at its seed: 1.8, -4.0, -3.6 and 7.7 % along the path), and the ramp walk's
is found at its foot with its slope."""

from __future__ import annotations

import numpy as np
import pytest
from online_replays import replayed

from slam.config import load_config
from slam.online.floor_slope import FloorAhead, FloorSlope, kink
from slam.online.session import LiveSession
from slam.online.sources import ReplaySource
from slam.sim.run import simulate
from slam.sim.scenario import load_scenario


def _profile(height, length: float = 1.65, n: int = 75, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A window's footprints along the path (1.5 s at 1.1 m/s) on ``height(along)``, with
    the 5 mm scatter of the simulated walks' per-keyframe medians."""
    rng = np.random.default_rng(seed)
    along = np.sort(rng.uniform(0.0, length, n))
    return along, height(along) + rng.normal(0.0, 0.005, n)


def test_a_five_percent_ramps_foot_is_a_kink_where_it_begins_with_its_slope() -> None:
    found = kink(*_profile(lambda x: 0.05 * np.maximum(x - 0.4, 0.0)))
    assert found is not None
    start, slope, level = found
    assert abs(start - 0.4) < 0.1, start
    assert abs(level) < 0.005, level
    assert 0.045 < slope < 0.055, slope


def test_a_step_up_or_down_and_level_floor_are_no_kink() -> None:
    for h in (0.025, 0.05, -0.05, 0.10):
        assert kink(*_profile(lambda x, h=h: np.where(x > 0.6, h, 0.0))) is None, h
    assert kink(*_profile(lambda x: 0.0 * x)) is None


def test_a_steps_edge_taken_in_by_the_estimate_over_half_a_metre_is_no_kink() -> None:
    # walk_steps' false ramps: a few cm over 0.2-0.8 m (5-20 %), then level: main at
    # 334a7e2 took each of these for a ramp's foot (slopes 7-17 %)
    for start, rise, over in ((0.9, 0.05, 0.35), (0.9, 0.03, 0.5), (0.9, 0.08, 0.5), (1.1, 0.05, 0.5)):
        profile = _profile(lambda x, a=start, r=rise, o=over: r * np.clip((x - a) / o, 0.0, 1.0))
        assert kink(*profile) is None, (start, rise, over)


def test_a_ramp_too_short_in_the_window_is_not_yet_a_kink() -> None:
    # 0.5 m of a 5 % ramp beyond its foot: 2.5 cm, as much as a step
    assert kink(*_profile(lambda x: 0.05 * np.maximum(x - 1.15, 0.0))) is None
    assert kink(*_profile(lambda x: 0.05 * np.maximum(x - 0.6, 0.0))) is not None


def test_level_footprints_under_a_floor_landmark_still_turning_are_no_ramp() -> None:
    """walk_steps seed 5 at the walk's start: the floor's estimate tilted by up to 9 deg
    in 1.5 s (14 % across the path, 5 % along it), the footprints' heights over it rising
    as it turned."""
    rng = np.random.default_rng(0)
    watch = FloorSlope()
    end = 2.6
    for t in np.arange(0.0, end, 0.02):
        head = np.array([1.1 * t, 0.0, 1.7])
        x = head[0] + 2.25 + rng.normal(0.0, 0.1, 10)
        points = np.column_stack([x, rng.normal(0.0, 0.05, 10), rng.normal(0.0, 0.02, 10)])
        turned = np.clip((t - 0.8) / (end - 0.8), 0.0, 1.0)  # about the newest head
        slope, across = -0.05 * turned, 0.14 * turned
        model = np.array([-slope, -across, 1.0, slope * 1.1 * end]) / np.linalg.norm([slope, across, 1.0])
        watch.add(float(t), head, points, 0, model, 0.02 * np.sin(2 * np.pi * 2.0 * t))
    ahead = watch.change(model)
    assert ahead is None or not ahead.ramp


@pytest.mark.slow
def test_the_step_corridor_online_makes_no_ramp_and_the_ramp_walk_finds_its_foot() -> None:
    _, session = replayed("walk_steps")
    made = [np.round(tr.model, 3).tolist() for tr in session.estimator.planes.tracks if tr.ramp]
    assert not made, made

    ramp = simulate(load_scenario("walk_ramp"), seed=3)
    found: list[tuple[float, float]] = []
    original = FloorSlope.change

    def change(self: FloorSlope, floor: np.ndarray) -> FloorAhead | None:
        t = self._samples[-1].t if self._samples else 0.0
        ahead = original(self, floor)
        if ahead is not None and ahead.ramp:
            found.append((t, float(-ahead.model[:2] @ ahead.direction / ahead.model[2])))
        return ahead

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(FloorSlope, "change", change)
        LiveSession(ReplaySource(ramp.walk, None), load_config()).run()
    assert found, "no ramp"
    t, slope = found[0]
    assert t < 8.5, t  # main at 334a7e2: 8.11 s
    assert 0.03 < slope < 0.07, slope  # the ramp: 5 %


def _ramp_to(x: np.ndarray, top: float, beyond: float) -> np.ndarray:
    """A 5 % ramp from x = 4 m to ``top``, sloped by ``beyond`` past it."""
    return 0.05 * np.clip(x - 4.0, 0.0, top - 4.0) + beyond * np.maximum(x - top, 0.0)


def test_past_a_ramps_top_the_floor_ahead_is_level() -> None:
    """Up a 5 % ramp from x = 4 m to its top: the ramp's foot, then a level floor, also
    when the floor past the top reads 2 % down against the ramp as found (walk_ramp's
    tops read -1.7 to -3.7 % after ramps read 4-5 %)."""
    for beyond in (0.0, -0.02):
        rng = np.random.default_rng(0)
        watch = FloorSlope()
        top = 7.0
        floor = np.array([0.0, 0.0, 1.0, 0.0])
        found = []
        for t in np.arange(0.0, 8.0, 0.02):
            head = np.array([1.1 * t, 0.0, 1.7 + _ramp_to(1.1 * t, top, beyond)])
            x = head[0] + 2.25 + rng.normal(0.0, 0.1, 10)
            z = _ramp_to(x, top, beyond) + rng.normal(0.0, 0.02, 10)
            points = np.column_stack([x, rng.normal(0.0, 0.05, 10), z])
            watch.add(float(t), head, points, len(found), floor, 0.0)
            if (ahead := watch.change(floor)) is not None:
                found.append(ahead)
                floor = ahead.model
        slopes = [-a.model[:2] @ a.direction / a.model[2] for a in found]
        level = next(i for i, a in enumerate(found) if not a.ramp)
        assert level > 0 and 0.04 < slopes[0] < 0.07 and min(slopes[:level]) > 0.012, slopes
        # (a floor that does go on down 2 % is found so from the level one later)
        plane = found[level].model
        assert abs(plane[:3] @ [top + 0.5, 0.0, 0.15 + 0.5 * beyond] + plane[3]) < 0.02
