"""The online step test (slam.online.floor_edge) on synthetic rays, fed as the step watch
feeds it: every 0.04 s, the floor footprints of the last 1.5 s. The head's motion is
known exactly here, but the test still allows for the drift and tilt of the IMU's
track that real walks have (its priors): a 1.5 cm step is at its limit (found in the
simulated walks mostly, not here). A straight walk at
1.1 m/s, the beam 37 deg down, 500 rays/s, 2 cm range noise, the head bobbing 4 cm and
nodding 1.4 deg at the step frequency (the footprint runs back over an edge at times),
and turning its head 2 deg from side to side at the stride frequency."""

from __future__ import annotations

import numpy as np
import pytest
from online_replays import replayed

from slam.config import load_config
from slam.evaluate import step_errors
from slam.floor_profile import Footprints, Path
from slam.mapper import RayPoints
from slam.online.floor_edge import (
    Edge,
    EdgeSettings,
    _prior,
    _scattered,
    _split,
    find_edge,
    floor_ahead,
    kink_margin,
    measure_step,
)
from slam.online.stepwatch import StepWatch, Warning, _front_jump
from slam.result import Step
from slam.trajectory import Trajectory
from slam.walk import Calibration

SPEED = 1.1
DEPRESSION = np.radians(37.0)
HEAD = 1.7
RATE = 500.0
EVERY_S = 0.04
WINDOW_S = 1.5
EDGE_X = 6.0
CONFIG = load_config()


def _walk(floor, length_m: float, seed: int) -> tuple[RayPoints, Trajectory]:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, length_m / SPEED, 1 / RATE)
    step = 2 * np.pi * 1.9 * t
    head = np.column_stack([SPEED * t, 0.015 * np.sin(step / 2), HEAD + 0.02 * np.cos(step)])
    pitch = DEPRESSION + np.radians(1.4) * np.sin(step + 0.5)
    yaw = np.radians(2.0) * np.sin(step / 2 + 1.2)
    u = np.column_stack([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), -np.sin(pitch)])
    r = HEAD / np.sin(pitch)
    for _ in range(6):  # where the beam meets the floor: a few fixed-point steps
        r = (head[:, 2] - floor(head[:, 0] + r * u[:, 0])) / np.sin(pitch)
    r = r + rng.normal(0.0, CONFIG.lidar_profile.sigma, len(t))
    rays = RayPoints(np.arange(len(t)), t, r, head, u, head + r[:, None] * u)
    tk = np.arange(0.0, t[-1], 0.02)
    position = np.column_stack([SPEED * tk, np.zeros_like(tk), np.full_like(tk, HEAD)])
    return rays, Trajectory(tk, position, np.tile([0.0, 0.0, 0.0, 1.0], (len(tk), 1)))


def _first_edge(
    floor, length_m: float, seed: int = 0, settings: EdgeSettings | None = None
) -> tuple[float, Edge | None]:
    """The first edge found and the time it was (the newest ray's), scanning as the
    watch does; (inf, None) if none."""
    rays, traj = _walk(floor, length_m, seed)
    settings = EdgeSettings() if settings is None else settings
    for now in np.arange(WINDOW_S + 0.5, rays.t[-1], EVERY_S):
        m = (rays.t > now - WINDOW_S) & (rays.t <= now)
        part = RayPoints(
            *(a[m] for a in (rays.index, rays.t, rays.range, rays.origin, rays.direction, rays.point))
        )
        fp, side = floor_ahead(part, Path.of(traj), CONFIG.lidar_profile, CONFIG.steps)
        edge = find_edge(fp, side, -np.inf, settings)
        if edge is not None:
            return float(now), edge
    return np.inf, None


def _edges(floor, length_m: float, seed: int = 0) -> list[Edge]:
    """Every edge found, scanning as the watch does: past an edge found, the floor
    before the next starts where the floor beyond it does (``clear_m``), and the next
    edge lies at least 0.15 m on (the head's motion is exact here: an edge's last
    footprint keeps its place along the path)."""
    rays, traj = _walk(floor, length_m, seed)
    found: list[Edge] = []
    last, clear = -np.inf, 0.0
    for now in np.arange(WINDOW_S + 0.5, rays.t[-1], EVERY_S):
        m = (rays.t > now - WINDOW_S) & (rays.t <= now)
        part = RayPoints(
            *(a[m] for a in (rays.index, rays.t, rays.range, rays.origin, rays.direction, rays.point))
        )
        fp, side = floor_ahead(part, Path.of(traj), CONFIG.lidar_profile, CONFIG.steps)
        edge = find_edge(fp, side, last + clear, EdgeSettings(), last + 0.15)
        if edge is not None:
            found.append(edge)
            last, clear = float(fp.s[edge.last]), edge.clear_m
    return found


def _crossing(rays: RayPoints) -> float:
    """The first time a footprint lies past the edge."""
    return float(rays.t[np.argmax(rays.point[:, 0] >= EDGE_X)])


@pytest.mark.parametrize("height", [0.025, 0.05, -0.025, -0.05, -0.15])
def test_a_step_is_found_within_a_quarter_second_of_the_beam_crossing_it(height: float) -> None:
    def floor(x):
        return np.where(x >= EDGE_X, height, 0.0)

    found_at, edge = _first_edge(floor, 12.0)
    assert edge is not None
    crossing = _crossing(_walk(floor, 12.0, 0)[0])
    assert found_at - crossing <= 0.25, found_at - crossing
    assert np.sign(edge.jump) == np.sign(height)
    assert abs(edge.jump - height) < 0.004 + 0.05 * abs(height), edge.jump
    assert abs(edge.xy[0] - EDGE_X) < 0.1, edge.xy


@pytest.mark.parametrize("seed", [3, 4])
def test_a_small_step_down_from_a_level_floor_is_measured_from_more_of_it(seed: int) -> None:
    """1.75 cm down: with 1.0 m of the floor before it, found at seeds 0, 1, 2 and 5 of
    0-5 (1.7-2.1 cm), not at these two; with 1.3 m of it (level here), at all six (1.5-2.0
    cm; 1.5 cm steps: at two of six, none before)."""

    def floor(x):
        return np.where(x >= EDGE_X, -0.0175, 0.0)

    found_at, edge = _first_edge(floor, 9.0, seed)
    assert edge is not None
    assert found_at - _crossing(_walk(floor, 9.0, seed)[0]) <= 0.3
    assert -0.024 < edge.jump < -0.013, edge.jump


@pytest.mark.parametrize(("height", "seed"), [(-0.015, 2), (-0.015, 10), (0.015, 14)])
def test_a_smallest_step_is_measured_over_the_level_floor_the_window_holds(height: float, seed: int) -> None:
    """1.5 cm down and up from a level floor: with 1.5 m of it (the window's footprints
    span 1.7-1.9 m), found at 25 and 26 of seeds 0-29, 1.35-2.4 cm, within 0.17 s of the
    crossing; with 1.3 m at 21 and 23, none that 1.5 m misses (these three among them)."""

    def floor(x):
        return np.where(x >= EDGE_X, height, 0.0)

    found_at, edge = _first_edge(floor, 9.0, seed)
    assert edge is not None
    assert found_at - _crossing(_walk(floor, 9.0, seed)[0]) <= 0.3
    assert 0.0125 < edge.jump * np.sign(height) < 0.02, edge.jump
    assert _first_edge(floor, 9.0, seed, EdgeSettings(level_before_m=1.3))[1] is None


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_small_step_up_from_a_level_floor_is_found_with_the_floor_held_level(seed: int) -> None:
    """1.5 cm up: the floor before level on its own, its slope held level and the drift
    held to what the walks show, the jump's standard error halves. Measured at seeds
    0-5: found at 1-5 (1.5-1.9 cm, 0.08-0.16 s past the crossing); with the free fit
    (flat_slope 0) at seed 4 only."""

    def floor(x):
        return np.where(x >= EDGE_X, 0.015, 0.0)

    found_at, edge = _first_edge(floor, 9.0, seed)
    assert edge is not None
    assert found_at - _crossing(_walk(floor, 9.0, seed)[0]) <= 0.3
    assert 0.013 < edge.jump < 0.02, edge.jump
    assert _first_edge(floor, 9.0, seed, EdgeSettings(flat_slope=0.0))[1] is None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_flat_floor_with_bob_nods_and_head_turns_has_no_edge(seed: int) -> None:
    found_at, edge = _first_edge(lambda x: np.zeros_like(x), 40.0, seed)
    assert edge is None, (found_at, edge)


def test_a_ramp_is_no_step() -> None:
    def ramp(x):
        return np.clip(0.05 * (x - EDGE_X), 0.0, 0.3)

    found_at, edge = _first_edge(ramp, 20.0)
    assert edge is None, (found_at, edge)


@pytest.mark.parametrize(
    ("where", "slope", "seed"),
    [
        ("foot", 0.08, 0),
        ("foot", 0.08, 2),
        ("top", 0.08, 0),
        ("top", 0.08, 2),
        ("top", 0.05, 0),
        ("foot", 0.05, 6),
        ("top", 0.05, 3),
        ("top", 0.05, 6),
    ],
)
def test_a_ramps_foot_and_top_are_kinks_not_steps(where: str, slope: float, seed: int) -> None:
    """Once the floor before a candidate takes in part of the ramp, one slope and a jump
    fit its foot or top with 1.5-2 cm of jump at 5-8 sigma (measured here without the
    kink test: each of these found); a kink, the floor continuous and its slope
    changing, fits better. At the last two tops a kink fits better by under 2.5 (chi²):
    each was found (1.7, 1.4 cm) while a jump had only to be no more than 2.5 worse.
    Not all feet pass since the level floor's fit (a small step up's standard error
    halved): at seeds 0-7, an 8 % foot is found as a 1.6-1.9 cm step up at seeds 1, 4, 5
    and 7, a 5 % foot at seed 4 (1.5 cm), none before it; their footprints past the foot
    lie 1.2-2 cm up over its first 0.15 m, as a step's would."""

    def floor(x):
        if where == "foot":
            return np.clip(slope * (x - EDGE_X), 0.0, 0.3)
        return np.clip(slope * (x - 2.0), 0.0, slope * (EDGE_X - 2.0))

    found_at, edge = _first_edge(floor, 8.0, seed)
    assert edge is None, (found_at, edge)


def _kink_margins(floor, seed: int) -> tuple[float, float]:
    """kink_margin at a candidate edge at s = 0 over a level floor's 1.3 m before it and
    its floor beyond from 5 to 17 cm past it (a step up's riser left out; walk_steps
    seed 5's 1.5 cm up had 500 and 70 footprints), 2 cm noise: with the jump at the
    candidate, and free to move back by up to ``kink_jump_back_m``."""
    st = EdgeSettings()
    rng = np.random.default_rng(seed)
    s = np.sort(np.concatenate([rng.uniform(-1.3, -0.03, 500), rng.uniform(0.05, 0.17, 70)]))
    X = np.column_stack([np.ones_like(s), s, s / SPEED, rng.normal(0.0, 0.05, len(s))])
    z = floor(s) + rng.normal(0.0, 0.02, len(s))
    w = np.full(len(s), 0.02**-2)
    prior = _prior(st, level=True)
    return tuple(kink_margin(X, z, w, s, 0.0, 1.3, st, prior, back) for back in (0.0, st.kink_jump_back_m))


def test_a_step_up_found_late_is_a_jump_and_a_ramps_foot_still_a_kink() -> None:
    """The most significant candidate can lie past a step up's edge (walk_steps seed 5's
    1.5 cm up: its footprints up to 8 cm before the candidate lay on the floor beyond);
    there a kink fits better than a jump at the candidate, and the step was refused.
    Measured at seeds 0-19: a 1.5 cm up 8 cm before the candidate is taken for a jump
    (margin > 0) 3 times with the jump at the candidate, 18 moved; a 5 % ramp's foot
    0.3 m before it once and twice."""
    late = np.array([_kink_margins(lambda x: np.where(x > -0.08, 0.015, 0.0), seed) for seed in range(20)])
    foot = np.array(
        [_kink_margins(lambda x: np.clip(0.05 * (x + 0.3), 0.0, None), seed) for seed in range(20)]
    )
    assert np.count_nonzero(late[:, 0] > 0) <= 5
    assert np.count_nonzero(late[:, 1] > 0) >= 16
    assert np.count_nonzero(foot[:, 1] > 0) <= 3


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_down_a_stair_the_next_tread_is_the_floor_before_the_next_step(seed: int) -> None:
    """Two 15 cm steps down 0.3 m apart: the next tread is seen over 0.15 m only, from
    0.07 m past the first edge, within its 0.2 m shadow. Measured: both steps found
    (14-15.3 cm) 0.04 s apart; with the floor before the second taken from past the
    shadow, only the first (and a 7-10 cm step up on the lower tread)."""

    def stair(x):
        return np.where(x >= EDGE_X, -0.15, 0.0) + np.where(x >= EDGE_X + 0.3, -0.15, 0.0)

    found = _edges(stair, 9.0, seed)
    assert len(found) == 2, found
    assert all(abs(e.jump + 0.15) < 0.015 for e in found), [e.jump for e in found]
    assert abs(found[0].xy[0] - EDGE_X) < 0.1 and abs(found[1].xy[0] - EDGE_X - 0.3) < 0.1, found


def test_a_high_step_up_is_warned_of_once_the_floor_beyond_its_riser_is_seen() -> None:
    """Its riser's face, seen past the edge, climbs as fast as a wall ahead would: the
    warning waits for the level floor beyond it (0.44 s past the crossing for 10 cm
    here, measured), and the height comes from that floor."""

    def floor(x):
        return np.where(x >= EDGE_X, 0.10, 0.0)

    found_at, edge = _first_edge(floor, 12.0)
    assert edge is not None
    assert abs(edge.jump - 0.10) < 0.02, edge.jump
    assert found_at - _crossing(_walk(floor, 12.0, 0)[0]) <= 0.5


def _footprints_at(floor, late_s: float, seed: int = 0) -> tuple[Footprints, np.ndarray, float]:
    """The footprints of the window ``late_s`` after the beam crossed the edge, their
    reach to the side, and the edge's place along the path."""
    rays, traj = _walk(floor, 12.0, seed)
    now = _crossing(rays) + late_s
    m = (rays.t > now - WINDOW_S) & (rays.t <= now)
    fields = (rays.index, rays.t, rays.range, rays.origin, rays.direction, rays.point)
    part = RayPoints(*(a[m] for a in fields))
    fp, side = floor_ahead(part, Path.of(traj), CONFIG.lidar_profile, CONFIG.steps)
    return fp, side, EDGE_X - float(np.median(fp.xy[:, 0] - fp.s))  # the path's s is x shifted


@pytest.mark.parametrize(
    ("height", "known", "within"), [(0.10, 0.05, 0.008), (0.025, 0.02, 0.003), (-0.05, -0.04, 0.004)]
)
def test_a_step_measured_again_over_the_floor_beyond_has_its_height(
    height: float, known: float, within: float
) -> None:
    """Found, a step's height comes from the floor just past its edge (walk_steps' 10
    cm steps up were found on their risers' feet at 5.2 and 4.8 cm). 0.8 s on, the floor
    beyond is seen over 0.8 m; measured again from the edge as found (2 cm off) and the
    height known then, the step has its height. Measured: 6.5, 1.0 and 2.4 mm off here
    (seeds 1-2: 1.9/5.3, 0.2, 1.9/3.2 mm), on 240-330 footprints a side."""
    fp, side, edge_s = _footprints_at(lambda x: np.where(x >= EDGE_X, height, 0.0), 0.8)
    measured = measure_step(fp, side, edge_s - 0.02, known, -np.inf, np.inf, EdgeSettings())
    assert measured is not None
    jump, (weaker, _) = measured
    assert abs(jump - height) < within, jump
    assert weaker > 200, weaker


def test_a_stair_step_down_measured_again_over_two_treads_keeps_its_height() -> None:
    """Two 15 cm steps down 0.3 m apart and only the first found, its next tread in
    the shadow (walk_stair_down seed 3): measured again, the floor beyond is the one
    past both (30 cm down), and the watch keeps the height found; a lone 15 cm step
    down is measured again."""

    def stair(x):
        return np.where(x >= EDGE_X, -0.15, 0.0) + np.where(x >= EDGE_X + 0.3, -0.15, 0.0)

    for floor, kept in ((stair, True), (lambda x: np.where(x >= EDGE_X, -0.15, 0.0), False)):
        fp, side, edge_s = _footprints_at(floor, 0.8)
        watch = StepWatch(CONFIG, Calibration(), lambda: 0.0)
        watch.warnings.append(Warning(Step(0.0, EDGE_X, 0.0, 0.0, 0.14, "down"), 0.1))
        watch._edges.append((0.0, 0.15))
        watch._measured_on.append((0, 0))
        watch._first_height.append(0.14)
        watch._measure_again(fp, side, [(0, edge_s - 0.02, 0.15)])
        height = watch.warnings[0].step.height_m
        assert (height == 0.14) is kept and (kept or abs(height - 0.15) < 0.005), height


def test_a_warned_edge_whose_ray_left_the_window_still_bounds_the_floor_before() -> None:
    """walk_steps seed 2: the footprint of the floor before a 10 cm step up, the ray the
    watch knows the edge by, left the window (1.5 s old) while the riser and the floor
    below were still in it; they were taken for the floor before a 3.8 cm step down.
    The edge is found again by its place: here 0.8 s past the crossing, its ray 2 s old."""
    fp, _, edge_s = _footprints_at(lambda x: np.where(x >= EDGE_X, 0.10, 0.0), 0.8)
    watch = StepWatch(CONFIG, Calibration(), lambda: 0.0)
    watch.warnings.append(Warning(Step(0.0, EDGE_X, 0.0, 0.1, 0.1, "up"), 0.1))
    watch._edges.append((float(fp.t.min()) - 0.5, 0.15))
    warned = watch._warned_edges(fp, float(fp.t.min()))
    assert len(warned) == 1 and abs(warned[0][1] - edge_s) < 0.02, (warned, edge_s)


@pytest.mark.slow
def test_a_step_ups_riser_is_neither_a_step_down_nor_the_floor_before_it() -> None:
    """walk_steps seed 5 replayed through the live session: the 10 cm step up found at
    32.64 s (+9.2 cm) was rejected, the newest rays on the floor beyond lying 4-7 cm
    above the floor before as the footprints nearest the edge (its riser's) had it, not
    9.2; at 32.77 s the riser was read as a 6.8 cm step down. With the floor before
    taken from the fit: both 10 cm steps warned of, no warning false."""
    sim, session = replayed("walk_steps", 5, CONFIG, sample_clock=True)
    figures = step_errors([w.step for w in session.watch.warnings], sim.steps, sim.truth)
    assert figures["false_alarms"] == 0, figures
    assert 0.1 not in figures["missed_heights_m"], figures["missed_heights_m"]


def test_a_centimetre_is_under_the_smallest_step() -> None:
    found_at, edge = _first_edge(lambda x: np.where(x >= EDGE_X, 0.006, 0.0), 12.0)
    assert edge is None, (found_at, edge)


@pytest.mark.slow
def test_the_step_corridor_walked_online_is_warned_of_in_time() -> None:
    """walk_steps (seed 1) replayed through the live session: every step of 1.5 cm or
    more warned of, within 0.40 s in sample time of the beam crossing its edge, and at
    most one warning of no step (the walk ends facing a wall, which gave one). Measured:
    11 of 12 (a 1 cm step missed), none false, height error 3.6 mm, warning p95 0.35 s
    in sample time (the same on any machine; with the processing counted, at full speed
    on a loaded machine, it was 0.41 s against a bound of 0.45)."""
    sim, session = replayed("walk_steps", 1, CONFIG, sample_clock=True)
    warned = [w.step for w in session.watch.warnings]
    figures = step_errors(warned, sim.steps, sim.truth)
    assert [h for h in figures["missed_heights_m"] if h >= 0.015] == [], figures["missed_heights_m"]
    assert figures["false_alarms"] <= 1, figures
    assert figures["height_error_mean_mm"] < 6.0, figures
    late = []
    for w in session.watch.warnings:
        near = [s for s in sim.steps if s.direction == w.step.direction and abs(s.t - w.step.t) < 0.5]
        if near:
            late.append(w.step.t + w.latency_s - min(near, key=lambda s: abs(s.t - w.step.t)).t)
    assert len(late) >= 10 and np.percentile(late, 95) <= 0.40, late


@pytest.mark.slow
def test_a_stair_of_two_steps_down_is_warned_of_as_two_and_its_end_wall_as_none() -> None:
    """walk_stair_down (seed 1): two 15 cm steps down 0.3 m apart, a pause at the top
    and the walk's end 2 m before a wall, the beam resting on its foot (a step up that
    never ends) as the wearer stops. Measured: both warned of, 15.2 and 13.6 cm, none
    false (the second step was taken for the first found again, and the wall for a
    step up, before the watch told the edge past a warned one apart and walking from
    the accelerometer's gait)."""
    sim, session = replayed("walk_stair_down", 1, CONFIG)
    warned = [w.step for w in session.watch.warnings]
    figures = step_errors(warned, sim.steps, sim.truth)
    assert figures["matched"] == 2 and figures["false_alarms"] == 0, figures
    assert [s.direction for s in warned] == ["down", "down"], warned
    assert all(abs(s.height_m - 0.15) < 0.025 for s in warned), warned


def _imu(watch: StepWatch, seconds: float, vertical_m_s2: float, seed: int) -> None:
    """IMU samples at 500 Hz: gravity, the steps' vertical bounce at 1.9 Hz and 0.05 m/s²
    of noise."""
    rng = np.random.default_rng(seed)
    for t in np.arange(0.0, seconds, 1 / RATE):
        accel = np.array([0.0, 0.0, 9.81 + vertical_m_s2 * np.sin(2 * np.pi * 1.9 * t)])
        watch.add_imu(float(t), (0.0, 0.0, 0.0, *(accel + rng.normal(0.0, 0.05, 3))))


@pytest.mark.parametrize(("vertical_m_s2", "walking"), [(2.85, True), (0.5, False), (0.0, False)])
def test_walking_is_told_by_the_gait_in_the_accelerometer(vertical_m_s2: float, walking: bool) -> None:
    """A 4 cm bob at 1.9 Hz is 2.85 m/s² of vertical acceleration; slowing to a stop
    fades it (0.4-0.5 m/s² a second before), standing leaves the noise."""
    watch = StepWatch(CONFIG, Calibration(), lambda: 0.0)
    _imu(watch, 2.0, vertical_m_s2, 0)
    assert watch._walking(2.0) is walking


@pytest.mark.parametrize(
    ("tread_m", "expected"), [(-0.15, -0.15), (-0.30, -0.30), (0.0, -0.30), (-0.5, None)]
)
def test_down_a_stair_the_newest_rays_on_a_tread_give_the_step_to_it(
    tread_m: float, expected: float | None
) -> None:
    """The fit's floor beyond mixed two treads of a stair (30 cm down for two 15 cm
    steps): the newest rays lying together on the first tread are the step down to it;
    on the floor before or the fit's floor beyond, the fit's own step; below both, none."""
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 1.0, 1 / RATE)
    sigma = np.full(len(t), 0.014)
    z = np.where(t > 0.9, tread_m, 0.0) + rng.normal(0.0, 0.014, len(t))
    fp = Footprints(
        np.arange(len(t)), t, np.zeros((len(t), 3)), np.zeros((len(t), 3)), np.zeros((len(t), 2)), z, t, sigma
    )
    rays = RayPoints(
        np.arange(len(t)),
        t,
        np.ones(len(t)),
        np.zeros((len(t), 3)),
        np.zeros((len(t), 3)),
        np.zeros((len(t), 3)),
    )
    edge = Edge(0.9, -0.30, 0.005, 0.0, np.zeros(2), 0, 0, 0.4)
    jump = _front_jump(rays, fp, edge, float(t[-1]))
    if expected is None:
        assert jump is None
    else:
        assert jump is not None and abs(jump - expected) < 0.01, jump


@pytest.mark.parametrize(("step_at", "two"), [(None, False), (0.5, True), (0.8, True), (0.15, True)])
def test_a_floor_before_with_a_step_in_it_is_two_floors(step_at: float | None, two: bool) -> None:
    """The residuals of one line fitted through 1.3 m of floor (500 footprints, 1.45 cm
    of noise) with a 10 cm step up ``step_at`` of the way along (walk_steps seed 5: a
    step up not warned of, in the floor before a candidate down at the front, warned of
    as 4.9 cm down): two floors; a level floor, one."""
    rng = np.random.default_rng(0)
    s = np.linspace(-1.3, 0.0, 500)
    z = rng.normal(0.0, 0.0145, len(s))
    if step_at is not None:
        z += np.where(s > -1.3 * (1 - step_at), 0.10, 0.0)
    X = np.column_stack([np.ones_like(s), s])
    r = z - X @ np.linalg.lstsq(X, z, rcond=None)[0]
    assert _split(r, 0.02, EdgeSettings()) is two


def test_a_step_down_from_a_level_floor_is_measured_again_with_the_floor_held_level() -> None:
    """5 cm down, measured again 0.8 s on: on a level floor the fit holds its slope and
    the drift as the edge test does. Measured, seeds 0-3: 1.9, 1.1, 2.4, 6.8 mm off
    (mean 3.05); with the free fit 2.4, 1.9, 3.2, 7.7 (3.8)."""

    def floor(x):
        return np.where(x >= EDGE_X, -0.05, 0.0)

    errors = []
    for seed in range(4):
        fp, side, edge_s = _footprints_at(floor, 0.8, seed)
        measured = measure_step(fp, side, edge_s - 0.02, -0.04, -np.inf, np.inf, EdgeSettings())
        assert measured is not None
        errors.append(abs(measured[0] + 0.05))
    assert np.mean(errors) < 0.0033, errors


def _wall_foot(held: bool, seed: int) -> tuple[Footprints, np.ndarray]:
    """The window's footprints as walk_flat_100m seed 6 had them at 76.35 s, heading into
    a corner (the edge at s = 0, the floor at z = 0, the newest ray at t = 0): a few past
    the edge 0.35 s ago, 3.4 cm up; then the beam held at a wall's foot, its hits placed
    on the floor before the edge for 0.28 s, and for the last 0.066 s 8 cm past it, 3.4
    cm up, at one place. Not ``held``: those last footprints advance as the head does, a
    step up crossed 0.066 s ago."""
    rng = np.random.default_rng(seed)
    t_before = np.arange(-1.5, -0.36, 1 / RATE)
    t_newest = np.arange(-0.066, 1e-9, 1 / RATE)
    if held:
        t_early, t_gap = np.arange(-0.36, -0.34, 1 / RATE), np.arange(-0.34, -0.068, 1 / RATE)
        s_parts = [
            SPEED * (t_before + 0.36) - 0.04,
            np.where(np.arange(len(t_early)) % 2 == 0, 0.08, 0.02) + rng.uniform(-0.01, 0.01, len(t_early)),
            rng.uniform(-0.14, -0.04, len(t_gap)),
            0.08 + rng.uniform(-0.005, 0.005, len(t_newest)),
        ]
        t_parts, up = [t_before, t_early, t_gap, t_newest], [0.0, 0.034, 0.0, 0.034]
    else:
        t_before = np.arange(-1.5, -0.066, 1 / RATE)
        s_parts = [SPEED * (t_before + 0.066) - 0.01, 0.07 + SPEED * (t_newest + 0.066)]
        t_parts, up = [t_before, t_newest], [0.0, 0.034]
    z = np.concatenate([np.full(len(p), h) for p, h in zip(t_parts, up, strict=True)])
    return _noisy_footprints(np.concatenate(t_parts), np.concatenate(s_parts), z, rng)


def _noisy_footprints(
    t: np.ndarray, s: np.ndarray, z: np.ndarray, rng: np.random.Generator
) -> tuple[Footprints, np.ndarray]:
    """Footprints at times ``t``, ``s`` along the path, on the floor's heights ``z`` with
    range noise added, in path order, and their offsets to the side."""
    sigma = np.full(len(t), (CONFIG.lidar_profile.sigma + 2.8 * CONFIG.lidar_profile.sigma_per_m) * 0.6)
    z = z + rng.normal(0.0, sigma)
    direction = np.tile([np.cos(DEPRESSION), 0.0, -np.sin(DEPRESSION)], (len(t), 1))
    xy = np.column_stack([s, np.zeros(len(t))])
    origin = np.column_stack([s - HEAD / np.tan(DEPRESSION), np.zeros(len(t)), np.full(len(t), HEAD)])
    order = np.argsort(s, kind="stable")
    fp = Footprints(np.arange(len(t)), t, origin, direction, xy, z, s, sigma).subset(order)
    return fp, rng.normal(0.0, 0.05, len(t))[order]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_footprints_held_at_a_walls_foot_are_no_floor_beyond_a_step_up(seed: int) -> None:
    """walk_flat_100m seed 6's false 3.4 cm step up at 76 s (a corner's wall ahead): the
    footprints past the edge, 0.35 s apart in time, lay within 2 cm along the path. The
    same step with its floor beyond coming in as the head moves on is one."""
    fp, side = _wall_foot(held=True, seed=seed)
    assert find_edge(fp, side, -np.inf, EdgeSettings(min_advance=0.0)) is not None  # the rule's case
    assert find_edge(fp, side, -np.inf, EdgeSettings()) is None
    fp, side = _wall_foot(held=False, seed=seed)
    edge = find_edge(fp, side, -np.inf, EdgeSettings())
    assert edge is not None and abs(edge.jump - 0.034) < 0.01, edge  # 2.7-3.4 cm, se 3.4 mm


def test_a_dozen_footprints_of_a_floor_beyond_are_no_scatter_and_two_floors_are() -> None:
    """The floor beyond a stair's first step down is its tread, seen on a dozen
    footprints at first (walk_stair_down seed 3: 11, their MAD 1.55 sigmas, the step
    refused and then never found). Of 2000 such floors (normal residuals), a fixed 1.5
    refused 6 % (measured); with the MAD's standard error counted, under 1 %. Half of
    them on a floor 5 sigmas off is still scattered, a dozen or a hundred."""
    rng = np.random.default_rng(0)
    st = EdgeSettings()
    floors = rng.normal(size=(2000, 11))
    assert np.mean([_scattered(r, st) for r in floors]) < 0.01
    assert np.mean([_scattered(r, EdgeSettings(scatter_sigmas=0.0)) for r in floors]) > 0.04
    for n in (12, 100):
        two = rng.normal(size=(200, n)) + np.where(np.arange(n) < n // 2, 0.0, 5.0)
        assert all(_scattered(r, st) for r in two)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_stairs_second_step_is_measured_again_on_the_most_of_the_floor_beyond(seed: int) -> None:
    """Its floor before, the tread, is the same 20-25 footprints in every window (the
    first step's shadow before them): measured again 0.2 s and 0.8 s past the first
    edge, the later measurement (5x the floor beyond) is kept. Kept the first of equal
    tread counts, walk_stair_down seed 2's second step stayed at 13.98 cm for 15
    (measured again at 14.7-15.0 on 20 and 100-400 footprints)."""

    def stair(x):
        return np.where(x >= EDGE_X, -0.15, 0.0) + np.where(x >= EDGE_X + 0.3, -0.15, 0.0)

    watch = StepWatch(CONFIG, Calibration(), lambda: 0.0)
    for x in (EDGE_X, EDGE_X + 0.3):
        watch.warnings.append(Warning(Step(0.0, x, 0.0, 0.0, 0.14, "down"), 0.1))
        watch._edges.append((0.0, 0.15))
        watch._measured_on.append((0, 0))
        watch._first_height.append(0.14)
    heights = []
    for late in (0.2, 0.8):
        fp, side, edge_s = _footprints_at(stair, late, seed)
        known = -watch.warnings[1].step.height_m
        later = measure_step(fp, side, edge_s + 0.28, known, edge_s + 0.13, np.inf, EdgeSettings())
        watch._measure_again(fp, side, [(0, edge_s - 0.02, 0.15), (1, edge_s + 0.28, 0.15)])
        heights.append(watch.warnings[1].step.height_m)
    assert later is not None and heights[1] == pytest.approx(-later[0]), (heights, later)
    assert later[1][0] == watch._measured_on[1][0] and heights[0] != heights[1], watch._measured_on


@pytest.mark.parametrize(("tread", "same"), [(0.0, True), (0.05, False)])
def test_a_step_up_found_on_its_risers_foot_takes_its_top_found_next(tread: float, same: bool) -> None:
    """walk_steps seed 6: the beam held on a 10 cm riser's foot, the step was warned of at
    2.0 cm there (measured again 8.2), then again at 9.5 cm at its top, 0.3 m on along
    the path as the check placed them. A step up found past a warned one measured again
    at twice its first height, from the floor before the warned one, is its top: no
    warning, the warned step takes its height. From a tread 5 cm up (a stair up), it is
    the next step."""

    def floor(x):
        return np.where(x >= EDGE_X - 0.3, tread, 0.0) + np.where(x >= EDGE_X, 0.10 - tread, 0.0)

    fp, _, edge_s = _footprints_at(floor, 0.5)
    foot = edge_s - 0.3
    last = int(np.searchsorted(fp.s, edge_s)) - 1
    edge = Edge(edge_s, 0.10 - tread, 0.005, tread, fp.xy[last], last + 1, last, 0.16)
    watch = StepWatch(CONFIG, Calibration(), lambda: 0.0)
    watch.warnings.append(Warning(Step(0.0, EDGE_X - 0.3, 0.0, 0.08, 0.08, "up"), 0.1))
    watch._edges.append((0.0, 0.06))
    watch._measured_on.append((100, 100))
    watch._first_height.append(0.02)
    assert watch._riser_top(fp, (0, foot, 0.06), edge, edge.jump) is same
    assert watch.warnings[0].step.height_m == (edge.jump if same else 0.08)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [4, 6])
def test_a_step_up_warned_of_on_its_risers_foot_is_warned_of_once(seed: int) -> None:
    """walk_steps replayed through the live session, its 10 cm step up warned of with
    the beam held on the riser's foot: seed 6 at 2.0 cm (32.2 s), then again at 9.5 cm
    from its top (32.5 s), one of the two false; seed 4 at 1.6 cm, then its riser and
    top read as a 4.6 cm step down (32.7 s). Taken as its top, and its riser cleared
    once measured again: one warning each, at the step's height."""
    sim, session = replayed("walk_steps", seed, CONFIG, sample_clock=True)
    figures = step_errors([w.step for w in session.watch.warnings], sim.steps, sim.truth)
    assert figures["false_alarms"] == 0, figures
    assert 0.1 not in figures["missed_heights_m"], figures["missed_heights_m"]
    high = [w.step.height_m for w in session.watch.warnings if w.step.height_m > 0.06]
    assert len(high) == 2 and all(abs(h - 0.1) < 0.01 for h in high), high


@pytest.mark.parametrize(("first", "grown"), [(0.02, True), (0.08, False)])
def test_a_step_up_found_on_its_risers_foot_clears_its_riser_once_measured_again(
    first: float, grown: bool
) -> None:
    """walk_steps seed 4: its 10 cm step up found at 1.6 cm on the riser's foot, the floor
    before the next edge started 5 cm past it (the clearance of a 1.6 cm riser): the riser
    and the floor beyond were read as a 4.6 cm step down. Measured again at twice its
    first height or more, the step clears a riser of the height measured (0.03 + 0.1 /
    0.75 = 0.16 m here); found at 8 cm, it keeps its clearance."""
    fp, side, edge_s = _footprints_at(lambda x: np.where(x >= EDGE_X, 0.10, 0.0), 0.8)
    watch = StepWatch(CONFIG, Calibration(), lambda: 0.0)
    watch.warnings.append(Warning(Step(0.0, EDGE_X, 0.0, first, first, "up"), 0.1))
    watch._edges.append((0.0, 0.05))
    watch._measured_on.append((0, 0))
    watch._first_height.append(first)
    warned = [(0, edge_s - 0.05, 0.05)]
    watch._measure_again(fp, side, warned)
    assert abs(watch.warnings[0].step.height_m - 0.1) < 0.008, watch.warnings[0].step
    clear = warned[0][2]
    assert watch._edges[0][1] == clear and (abs(clear - 0.16) < 0.02 if grown else clear == 0.05), clear


def _nod_back(top_s: float, seed: int) -> tuple[Footprints, np.ndarray]:
    """The window's footprints as walk_steps seed 5 had them at 16.0 s, past its 2 cm step
    up (the edge at s = 0, the floor before at z = 0, the newest ray at t = 0): the beam
    climbed the riser for 0.03 s, its hits at the edge, then lay on the top within 2 cm
    past it for the last ``top_s``, the nod turning it back before it was clear of the
    riser's footprints."""
    rng = np.random.default_rng(seed)
    t_before = np.arange(-1.5, -top_s - 0.03, 1 / RATE)
    t_riser = np.arange(-top_s - 0.03, -top_s, 1 / RATE)
    t_top = np.arange(-top_s, 1e-9, 1 / RATE)
    t = np.concatenate([t_before, t_riser, t_top])
    s = np.concatenate(
        [
            SPEED * (t_before + top_s + 0.03) - 0.005,
            rng.uniform(-0.005, 0.005, len(t_riser)),
            rng.uniform(0.0, 0.02, len(t_top)),
        ]
    )
    z = np.concatenate(
        [np.zeros(len(t_before)), np.linspace(0.0, 0.02, len(t_riser)), np.full(len(t_top), 0.02)]
    )
    return _noisy_footprints(t, s, z, rng)


def test_a_small_step_ups_top_seen_only_beside_its_riser_is_told_in_time() -> None:
    """walk_steps seed 5's 2 cm step up, missed: the beam on its top only 0-2 cm past the
    edge for 0.1 s, among the riser's footprints (the floor beyond the riser never came
    in before the nod turned it back). Its top, told from the riser in time, is found
    (8 of 10 seeds here, 1.7-2.6 cm; none without)."""
    found = []
    for seed in range(10):
        fp, side = _nod_back(0.1, seed)
        assert find_edge(fp, side, -np.inf, EdgeSettings(top_rays=len(fp))) is None  # along the path alone
        edge = find_edge(fp, side, -np.inf, EdgeSettings())
        if edge is not None:
            found.append(edge.jump)
    assert len(found) >= 7 and all(abs(j - 0.02) < 0.007 for j in found), found


@pytest.mark.slow
def test_a_small_step_up_whose_top_the_beam_leaves_early_is_warned_of() -> None:
    """walk_steps seed 5 replayed through the live session: its 2 cm step up (15.89 s),
    the beam on its top for 0.1 s beside the riser, then back on the riser, is warned of
    within 0.3 s (0.15 s, at 1.7 cm; missed without its top told in time)."""
    sim, session = replayed("walk_steps", 5, CONFIG, sample_clock=True)
    figures = step_errors([w.step for w in session.watch.warnings], sim.steps, sim.truth)
    assert figures["false_alarms"] == 0, figures
    assert 0.02 not in figures["missed_heights_m"], figures["missed_heights_m"]
    up = [w for w in session.watch.warnings if w.step.direction == "up" and 15.7 < w.step.t < 16.1]
    assert len(up) == 1 and up[0].latency_s < 0.3 and abs(up[0].step.height_m - 0.02) < 0.005, up
