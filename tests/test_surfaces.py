"""Planes found in a cloud of rays, and rays tied to them."""

from __future__ import annotations

import numpy as np
import pytest

from slam.result import Label
from slam.surfaces import (
    associate,
    classify,
    expected_ranges,
    find_planes,
    merge_planes,
    ransac_plane,
    refit_plane,
    tilt_deg,
)

# A 4 x 3 m room, floor 1.7 m below the sensor, ceiling 0.9 m above: n.x + d = 0 rows.
ROOM = np.array(
    [
        [1.0, 0.0, 0.0, -2.5],
        [-1.0, 0.0, 0.0, -1.5],
        [0.0, 1.0, 0.0, -1.2],
        [0.0, -1.0, 0.0, -1.8],
        [0.0, 0.0, 1.0, 1.7],
        [0.0, 0.0, -1.0, 0.9],
    ]
)


def _rays(n: int, seed: int = 0, sigma: float = 0.02):
    rng = np.random.default_rng(seed)
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    origin = rng.normal(0, 0.05, (n, 3))
    r, _ = expected_ranges(origin, direction, ROOM)
    r[r <= 0] = np.inf
    hit = np.argmin(r, axis=1)
    ranges = r[np.arange(n), hit] + rng.normal(0, sigma, n)
    return origin, direction, ranges, hit


def _matches(found: np.ndarray, truth: np.ndarray) -> bool:
    """Whether ``truth`` (a plane row) is among ``found`` within 1 deg and 2 cm."""
    dot = found[:, :3] @ truth[:3]
    return bool(
        np.any(
            (np.abs(dot) > np.cos(np.radians(1.0))) & (np.abs(found[:, 3] - np.sign(dot) * truth[3]) < 0.02)
        )
    )


def test_find_planes_recovers_the_room() -> None:
    origin, direction, ranges, _ = _rays(20000)
    planes = find_planes(origin, direction, ranges, 0.05, 150)
    assert all(_matches(planes, wall) for wall in ROOM)
    assert np.all(tilt_deg(planes) < 2.0)


def test_a_single_sweep_line_is_no_plane() -> None:
    # One horizontal sweep across a wall: a line, on which any plane could lie.
    yaw = np.linspace(-0.6, 0.6, 2000)
    direction = np.column_stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)])
    origin = np.zeros((len(yaw), 3))
    ranges = 2.5 / direction[:, 0]
    assert len(find_planes(origin, direction, ranges, 0.05, 150)) == 0


def test_wall_rays_ending_near_the_floor_stay_off_it() -> None:
    # A nearly level beam ends at the foot of a wall, 1 cm above the floor plane: its
    # point lies near the floor, but its range says wall.
    floor, wall = ROOM[4], ROOM[0]
    origin = np.zeros((1, 3))
    direction = np.array([[2.5, 0.0, -1.69]])
    direction /= np.linalg.norm(direction)
    r_wall, _ = expected_ranges(origin, direction, wall[None])
    plane, residual = associate(origin, direction, r_wall[:, 0], np.vstack([floor, wall]), 0.10)
    assert plane[0] == 1 and abs(residual[0]) < 1e-9


def test_outliers_belong_to_no_plane_and_duplicates_merge() -> None:
    origin, direction, ranges, hit = _rays(5000, seed=1)
    ranges[:50] *= 0.5  # outliers, far short of any surface
    plane, _ = associate(origin, direction, ranges, ROOM, 0.10)
    assert np.all(plane[:50] == -1)
    assert np.mean(plane[50:] == hit[50:]) > 0.99
    twin = ROOM[0] + np.array([0.0, 0.0, 0.0, 0.03])  # the first wall again, 3 cm off
    planes = np.vstack([ROOM, twin])
    plane, _ = associate(origin, direction, ranges, planes, 0.10)
    keep_of = merge_planes(origin, direction, ranges, planes, plane, 0.10)
    assert keep_of[6] == 0 or keep_of[0] == 6
    assert np.all(keep_of[1:6] == np.arange(1, 6))


def test_classify_by_normal_and_height() -> None:
    heights = np.array([0.0, 0.0, 0.0, 0.0, -1.7, 0.9])
    labels = classify(ROOM, heights, eye_z=0.0)
    assert labels.tolist() == [Label.WALL] * 4 + [Label.FLOOR, Label.CEILING]


def test_a_run_of_rays_off_their_plane_leaves_it_and_noise_does_not():
    from slam.landmarks import OFF_SURFACE_RUN, off_surface_runs

    rng = np.random.default_rng(4)
    whitened = rng.standard_normal(2000)  # rays on their plane: noise alone
    whitened[1000:1060] += 2.5  # a jamb 5 cm in front of the wall (sigma 2 cm)
    plane_of = np.zeros(2000, dtype=np.int64)
    plane_of[::7] = 1  # another plane's rays interleaved
    plane_of[5] = -1
    out = off_surface_runs(plane_of, whitened)
    run = np.zeros(2000, dtype=bool)
    run[1000 + OFF_SURFACE_RUN // 2 : 1060 - OFF_SURFACE_RUN // 2] = True
    assert np.all(out[run & (plane_of == 0)] == -1)
    kept = ~run & (np.abs(np.arange(2000) - 1030) > 60)
    assert np.mean(out[kept] == plane_of[kept]) > 0.995
    assert out[5] == -1


def _pillar_corner(seed: int) -> np.ndarray:
    """Two faces of a pillar meeting at a corner: x = 0 (0.4 m wide) and y = 0 (half
    as many points), 1.5 cm of noise."""
    rng = np.random.default_rng(seed)
    a = np.column_stack([rng.normal(0, 0.015, 1500), rng.uniform(0, 0.4, 1500), rng.uniform(0, 1.5, 1500)])
    b = np.column_stack([rng.uniform(0, 0.4, 700), rng.normal(0, 0.015, 700), rng.uniform(0, 1.5, 700)])
    return np.vstack([a, b])


@pytest.mark.parametrize("seed", range(4))
def test_a_face_drawn_leaning_is_refitted_onto_it(seed: int) -> None:
    points = _pillar_corner(seed)
    lean = np.radians(6.0)
    normal = np.array([np.cos(lean), np.sin(lean), 0.0])
    start = np.append(normal, -normal @ np.array([0.0, 0.2, 0.75]))
    # One least-squares fit to the leaning plane's inliers keeps about 2 deg of the lean.
    for model in (
        refit_plane(points, start, 0.05),
        ransac_plane(points, 0.05, 200, np.random.default_rng(seed)),
    ):
        assert model is not None
        assert np.degrees(np.arccos(abs(model[0]))) < 1.6


def _face_rays(
    width: float, behind: bool, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rays from near the origin onto the face x = 2 between y = 0 and ``width``, 0.2 to
    1.8 m up, 2 cm of range noise; with ``behind``, also rays past its ends onto a wall
    at x = 3 (y from -1.5 to 1.5 + ``width``). Returns the rays and the face's plane."""
    rng = np.random.default_rng(seed)
    n = 3000
    y = rng.uniform(-1.5, 1.5 + width, 2 * n) if behind else rng.uniform(0, width, n)
    on_face = (y >= 0) & (y <= width)
    x = np.where(on_face, 2.0, 3.0)
    target = np.column_stack([x, y * x / 2.0, rng.uniform(0.2, 1.8, len(y)) * x / 2.0])
    origin = rng.normal(0, 0.05, (len(y), 3))
    ranges = np.linalg.norm(target - origin, axis=1)
    direction = (target - origin) / ranges[:, None]
    return origin, direction, ranges + rng.normal(0, 0.02, len(y)), on_face


@pytest.mark.parametrize(
    ("width", "behind", "kept"),
    [(0.4, True, False), (0.8, True, False), (0.4, False, True), (0.8, False, True), (1.3, True, True)],
)
def test_a_narrow_wall_is_a_landmark_only_where_it_spans_what_was_seen(
    width: float, behind: bool, kept: bool
) -> None:
    # A pillar's 0.4 m face, with the room seen past its ends, held its azimuth only
    # through rays strayed from the faces beside it (sweep_office seed 1: 5.4 deg off);
    # a far wall seen through a narrow nod spans all the beams that reach it
    # (sweep_pitch_stair seed 6: 0.95 m), and a wall 1.3 m wide is a landmark anyway.
    from slam.landmarks import refine_association

    origin, direction, ranges, on_face = _face_rays(width, behind, seed=int(width * 10))
    planes = (
        np.array([[1.0, 0.0, 0.0, -2.0], [1.0, 0.0, 0.0, -3.0]])
        if behind
        else np.array([[1.0, 0.0, 0.0, -2.0]])
    )
    for check_fit in (False, True):
        plane_of, found = refine_association(
            origin, direction, ranges, np.full(len(ranges), 0.02), planes, 0.10, check_fit
        )
        face = np.flatnonzero(np.abs(found[:, 3] + 2.0) < 0.05)
        assert len(face) == int(kept)
        if kept:
            assert np.mean(plane_of[on_face] == face[0]) > 0.98
        else:
            assert np.all(plane_of[on_face] == -1) and np.all(np.abs(found[:, 3] + 3.0) < 0.05)


def test_a_ray_far_out_on_a_planes_extension_leaves_it() -> None:
    # An outlier's random range that falls within the gate of a wall's extension, metres
    # beyond the room, is no evidence of the wall (sweep_office_clutter seed 21 kept six
    # as wall, 1.5 to 22 m off).
    from slam.landmarks import refine_association

    origin, direction, ranges, hit = _rays(5000, seed=2)
    far = np.array([[2.5, 15.0, 0.3], [2.5, -9.0, -0.2], [2.5, 6.0, 0.0]])  # on x = 2.5, outside the room
    direction = np.vstack([direction, far / np.linalg.norm(far, axis=1, keepdims=True)])
    origin = np.vstack([origin, np.zeros((3, 3))])
    ranges = np.append(ranges, np.linalg.norm(far, axis=1))
    for check_fit in (False, True):
        plane_of, planes = refine_association(
            origin, direction, ranges, np.full(len(ranges), 0.02), ROOM, 0.10, check_fit
        )
        assert len(planes) == 6
        assert np.all(plane_of[-3:] == -1)
        assert np.mean(plane_of[:-3] == hit) > 0.99
