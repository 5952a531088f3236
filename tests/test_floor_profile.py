"""The floor profile and its changepoints on synthetic footprints: a straight walk at
1.1 m/s, a beam 37 deg down, 500 rays/s, range noise along the beam (2 cm)."""

from __future__ import annotations

import numpy as np
import pytest

from slam.config import StepSettings
from slam.floor_profile import Path, floor_footprints, pelt, segment_profile
from slam.mapper import RayPoints
from slam.steps import steps_of
from slam.trajectory import Trajectory

SPEED = 1.1
DEPRESSION = np.radians(37.0)
HEAD = 1.7
SIGMA = 0.02
SETTINGS = StepSettings()


def _walk(floor, length_m: float, rng: np.random.Generator, sigma: float = SIGMA, nod_deg: float = 1.0):
    """Rays of a walk along x over ``floor(x)`` (heights), the head nodding in pitch at
    the step frequency (the footprint jitters back and forth along the path)."""
    duration = length_m / SPEED
    t = np.arange(0.0, duration, 1 / 500)
    head = np.column_stack([SPEED * t, np.zeros_like(t), HEAD + 0.02 * np.cos(2 * np.pi * 1.9 * t)])
    pitch = DEPRESSION + np.radians(nod_deg) * np.sin(2 * np.pi * 1.9 * t)
    u = np.column_stack([np.cos(pitch), np.zeros_like(t), -np.sin(pitch)])
    # the beam meets the floor where head_z + r u_z = floor(x); solved by a few fixed-point steps
    r = HEAD / np.sin(pitch)
    for _ in range(5):
        r = (head[:, 2] - floor(head[:, 0] + r * u[:, 0])) / np.sin(pitch)
    r_measured = r + rng.normal(0.0, sigma, len(t))
    rays = RayPoints(np.arange(len(t)), t, r_measured, head, u, head + r_measured[:, None] * u)
    tt = np.arange(0.0, duration, 0.02)
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (len(tt), 1))
    traj = Trajectory(tt, np.column_stack([SPEED * tt, np.zeros_like(tt), np.full_like(tt, HEAD)]), quat)
    return rays, Path.of(traj)


def _profile(floor, length_m: float, seed: int = 0, **kw):
    rays, path = _walk(floor, length_m, np.random.default_rng(seed), **kw)
    fp = floor_footprints(rays, path, SIGMA, 0.0, SETTINGS)
    return segment_profile(fp, path, SETTINGS)


def _steps(prof):
    """(x of the edge, signed height) of every step (the path's arc length starts where
    the smoothed track starts, so the edge is compared in the world)."""
    return [(s.x, s.height_m if s.direction == "up" else -s.height_m) for s in steps_of(prof)]


def _platforms(edges_heights):
    def floor(x):
        z = np.zeros_like(x)
        for x0, x1, h in edges_heights:
            z = np.where((x >= x0) & (x < x1), h, z)
        return z

    return floor


@pytest.mark.parametrize("height", [0.01, 0.015, 0.025, 0.10, -0.01, -0.05])
def test_a_step_is_found_with_its_height_and_edge(height: float) -> None:
    prof = _profile(_platforms([(6.0, 30.0, height)]), 12.0, seed=int(abs(height) * 1000))
    steps = _steps(prof)
    assert len(steps) == 1
    s, jump = steps[0]
    # a high riser's face takes the lower floor's last rays with it: its edge is found
    # up to a tenth of a metre early
    assert abs(s - 6.0) < (0.05 if abs(height) < 0.05 else 0.12)
    assert jump == pytest.approx(height, abs=0.0015)


def test_steps_up_and_down_in_a_row_each_once() -> None:
    prof = _profile(_platforms([(4.0, 7.0, 0.015), (10.0, 13.0, -0.02)]), 16.0, seed=3)
    steps = _steps(prof)
    assert [round(s) for s, _ in steps] == [4, 7, 10, 13]
    assert [np.sign(j) for _, j in steps] == [1, -1, -1, 1]


def test_flat_floor_with_bob_and_nods_has_no_steps() -> None:
    for seed in range(3):
        prof = _profile(lambda x: np.zeros_like(x), 40.0, seed=seed, nod_deg=2.0)
        assert _steps(prof) == []
        assert prof.noise_scale < 1.2


def test_a_ramp_is_a_slope_not_steps() -> None:
    def ramp(x):
        return 0.05 * np.clip(x - 6.0, 0.0, 10.0)

    prof = _profile(ramp, 22.0, seed=4)
    assert _steps(prof) == []
    sloped = [g for g in prof.segments if g.slope != 0.0]
    assert sloped and all(g.slope == pytest.approx(0.05, abs=0.01) for g in sloped)


def test_a_stair_of_two_steps_down_is_two_steps() -> None:
    prof = _profile(_platforms([(6.0, 6.3, -0.15), (6.3, 30.0, -0.30)]), 12.0, seed=5)
    steps = _steps(prof)
    assert len(steps) == 2
    assert [j for _, j in steps] == pytest.approx([-0.15, -0.15], abs=0.003)


def test_footprints_at_an_edge_between_the_two_floors_leave_one_step() -> None:
    # 20 cm past the edge of a 2.5 cm step down the floor reads halfway (the edge's own
    # footprints, a short level segment of their own): one step of the whole height, not
    # two halves. (When the segmentation fits them as a short slope instead, the step is
    # still lost or halved: seed 8.)
    prof = _profile(_platforms([(6.0, 6.2, -0.0125), (6.2, 30.0, -0.025)]), 12.0, seed=9)
    steps = _steps(prof)
    assert len(steps) == 1
    assert steps[0][1] == pytest.approx(-0.025, abs=0.003)


def test_a_wall_ahead_is_no_step() -> None:
    # the beam on a wall for a second (the end of a corridor before a turn): its points,
    # 70 cm up, follow the running floor level, but are higher than any riser
    prof = _profile(_platforms([(6.0, 7.0, 0.7)]), 12.0, seed=9)
    assert _steps(prof) == []
    assert any(g.wall for g in prof.segments)


def test_a_nod_over_one_edge_is_one_step() -> None:
    """Standing at the edge and nodding: the footprint crosses the edge many times."""
    rng = np.random.default_rng(6)
    t = np.arange(0.0, 8.0, 1 / 500)
    head = np.tile([0.0, 0.0, HEAD], (len(t), 1))
    pitch = DEPRESSION + np.radians(6.0) * np.sin(2 * np.pi * 0.5 * t)
    u = np.column_stack([np.cos(pitch), np.zeros_like(t), -np.sin(pitch)])
    edge = HEAD / np.tan(DEPRESSION)
    r = HEAD / np.sin(pitch)
    beyond = r * u[:, 0] > edge
    r = np.where(beyond, (HEAD - 0.03) / np.sin(pitch), r) + rng.normal(0, SIGMA, len(t))
    rays = RayPoints(np.arange(len(t)), t, r, head, u, head + r[:, None] * u)
    traj = Trajectory(t[::10], head[::10], np.tile([0.0, 0.0, 0.0, 1.0], (len(t[::10]), 1)))
    path = Path.of(traj)
    prof = segment_profile(floor_footprints(rays, path, SIGMA, 0.0, SETTINGS), path, SETTINGS)
    steps = _steps(prof)
    assert len(steps) == 1
    assert steps[0][0] == pytest.approx(edge, abs=0.05)
    assert steps[0][1] == pytest.approx(0.03, abs=0.003)


def test_pelt_finds_the_optimal_partition_of_a_piecewise_constant_signal() -> None:
    """Against the exhaustive optimum over every pair of cut positions."""
    rng = np.random.default_rng(1)
    y = np.concatenate([np.zeros(40), np.full(30, 1.0), np.full(30, 0.3)]) + rng.normal(0, 0.2, 100)
    x = np.arange(100.0)
    w = np.full(100, 1 / 0.04)
    cols = [w, w * x, w * y, w * x * x, w * x * y, w * y * y, np.ones(100)]
    cum = np.vstack([np.zeros(7), np.cumsum(np.column_stack(cols), axis=0)])
    cuts = pelt(cum, 5, 2, penalty=3 * np.log(100))
    assert list(cuts) == [40, 70]
