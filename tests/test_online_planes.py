"""Which online plane a ray meets (slam.online.planes.PlaneMap.associate): beyond a
level plane's points only at the plane's height where they end, not at its tilt
carried on. walk_steps seed 5 with the first floor held
level (main at 034922f but for that): the 10 cm tread's landmark, tilted 0.5 deg, met
the floor 4 m past its points at the floor's height, took its rays, each one carrying
its extent on, tilted further under them, and the head slid 2 m ahead at 38.9 s."""

from __future__ import annotations

import numpy as np
import pytest
from online_replays import height_errors, replayed

from slam.datasets import find_data_dir
from slam.online.planes import PlaneMap, PlaneSettings, PlaneTrack

needs_data = pytest.mark.skipif(
    find_data_dir() is None, reason="the real-data folder is absent (HULIDAR_DATA)"
)


def _floor(ident: int, model: list[float], x0: float, x1: float) -> PlaneTrack:
    model_ = np.array(model) / np.linalg.norm(model[:3])
    z = -model_[3] / model_[2]
    lo, hi = np.array([x0, -0.5, z - 0.02]), np.array([x1, 0.5, z + 0.02])
    return PlaneTrack(ident, ident, model_, lo, hi, support=1000, level=True)


def _rays(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The beam 37 deg down from a head 1.7 m over the floor, 2.3 m behind each point."""
    origin = points + np.array([-2.3, 0.0, 1.7])
    offset = points - origin
    ranges = np.linalg.norm(offset, axis=1)
    return origin, offset / ranges[:, None], ranges


def _map(*tracks: PlaneTrack) -> PlaneMap:
    return PlaneMap(PlaneSettings(), lambda i: i, list(tracks))


def test_a_tilted_tread_does_not_take_the_floor_beyond_its_points() -> None:
    # a tread 10 cm up over x 33-36, its landmark tilted 1.4 deg down along x: at
    # x = 38.5, within its 3 m margin, it meets the floor below at -1.70
    slope = 0.025
    tread = _floor(0, [slope, 0.0, 1.0, 1.60 - slope * 34.5], 33.0, 36.0)
    floor_points = np.array([[38.5, 0.0, -1.70], [38.8, 0.1, -1.705]])
    assert _map(tread).associate(*_rays(floor_points)).tolist() == [-1, -1]
    # on it, and just past its points at its height there, it still takes them
    on = np.array([[35.0, 0.0, -1.6125], [36.5, 0.0, -1.6375 - 0.0125]])
    assert _map(tread).associate(*_rays(on)).tolist() == [0, 0]


def test_floors_are_merged_by_their_heights_where_their_points_are() -> None:
    # walk_steps seed 1: the first floor, tilted a quarter of a degree along the path,
    # at the world's origin as high as the 10 cm tread 34 m on (15 cm over the floor
    # there): merged into it, the tread was gone 0.5 s after it was found
    slope = -np.tan(np.radians(0.25))
    floor = _floor(0, [-slope, 0.0, 1.0, 1.604], 0.0, 30.0)
    floor.support = 11000
    tread = _floor(1, [0.0, 0.0, 1.0, 1.604], 33.0, 36.0)
    plane_map = _map(floor, tread)
    assert plane_map.merge_converged() == []
    assert tread.active and tread.alias < 0
    # a copy of the tread, 5 mm under it where both are, is one with it
    copy = _floor(2, [0.0, 0.0, 1.0, 1.609], 34.0, 37.0)
    plane_map.tracks.append(copy)
    assert plane_map.merge_converged() == [tread] and tread.alias == 2


@needs_data
@pytest.mark.slow
def test_a_real_heads_walk_online_keeps_its_first_floor_level_and_the_head_over_it() -> None:
    """walk_aria (a head-worn walk replayed, its bundled seed 8): the first floor, found
    0.5 s into the walk from a strip of rays along the path, tilted 7.8 deg within half
    a second when free, was never held level (over LEVEL_TILT_DEG at its 1000th ray),
    and the head climbed 28 cm with it in 5 s (main at 034922f: height error up to
    38 cm, map 22.0 cm, the batch's 10.3 cm). Held level at once: within 5 cm, 5.6 cm."""
    sim, session = replayed("walk_aria")
    height = height_errors(sim, session)
    first = next(tr for tr in session.estimator.planes.tracks if tr.level)
    assert np.degrees(np.arccos(min(1.0, first.model[2]))) < 0.5
    assert height.max() < 0.10, height.max()


def _wall_pool(x: float, turn_deg: float, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rays from the origin onto a wall at ``x`` (at y = 0), turned ``turn_deg`` about
    the vertical, over 0.6 m of it and 1.1 m of height."""
    rng = np.random.default_rng(seed)
    y = rng.uniform(-0.3, 0.3, 400)
    z = rng.uniform(-0.9, 0.2, 400)
    points = np.column_stack([x + np.tan(np.radians(turn_deg)) * y + rng.normal(0.0, 0.005, 400), y, z])
    ranges = np.linalg.norm(points, axis=1)
    return np.zeros_like(points), points / ranges[:, None], ranges


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_known_walls_rays_pooled_a_few_centimetres_off_are_no_new_wall(seed: int) -> None:
    """demo seed 7: rays of the wall found at 5.1 s, pooled before it was, placed 3-5 cm
    off it, were found 0.5 s later as a wall of their own turned 6 deg (88 % of its
    points within 5 cm of the first), and the two took the gyro's z scale to 2.6 %
    (true -0.04 %) and the map to 1.62x the batch's. Turned 4 deg (over same_plane's 3),
    4 cm off: no new plane; the same 0.8 m further on is one."""
    known = PlaneTrack(
        0, 0, np.array([1.0, 0.0, 0.0, -1.3]), np.array([1.28, -1.0, -0.9]), np.array([1.32, 1.0, 0.2])
    )
    known.support = 2000
    for x, new in ((1.26, 0), (2.06, 1)):
        plane_map = _map(known)
        t = np.zeros(400)
        plane_map.pool(t, *_wall_pool(x, 4.0, seed))
        found = plane_map.discover(1.0, 0.0)
        assert len(found) == new, (x, [tr.model for tr in found])


def _walking_at_a_wall(
    offset: np.ndarray, seed: int, seconds: float = 0.2
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A head walking at 1 m/s towards a wall at x = 3, its beam 35 deg down and yawing a
    few degrees, 500 rays a second (2 cm noise), each placed ``offset`` short of the wall
    by a head estimated that far behind: beam origins, directions, ranges, times."""
    rng = np.random.default_rng(seed)
    n = round(500 * seconds)
    t = np.linspace(0.0, seconds, n)
    yaw = np.radians(3.0) * np.sin(2 * np.pi * 1.8 * t)
    pitch = np.radians(35.0)
    direction = np.column_stack(
        [np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), -np.full(n, np.sin(pitch))]
    )
    true_origin = np.column_stack([1.0 + t, np.zeros(n), np.zeros(n)])
    ranges = (3.0 - true_origin[:, 0]) / direction[:, 0] + rng.normal(0.0, 0.02, n)
    return true_origin - np.c_[offset, np.zeros((n, 2))], direction, ranges, t


def _settled_wall() -> PlaneTrack:
    wall = PlaneTrack(
        0, 0, np.array([-1.0, 0.0, 0.0, 3.0]), np.array([2.99, -2.0, -1.7]), np.array([3.01, 2.0, 1.0])
    )
    wall.support, wall.leveled, wall.plumb = 5000, True, True
    return wall


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_walls_rays_that_agree_on_one_offset_beyond_the_gate_are_tied_to_it(seed: int) -> None:
    """sweep_then_walk seed 4 at 36.1-37.2 s: the head, 0.16-0.24 m behind the wearer
    walking to the door (the pace learned 0.86-0.89 m/s against 1.0), put the rays on the
    wall the sweep mapped 16-25 cm short of it (their median absolute deviation 0.4-2.1
    cm), beyond the 10 cm gate, and the wall could not pull the head back (the map there
    15.7-23.7 cm; 2.0 cm tied). Rays off by as much but not alike, or too few, are not."""
    plane_map = _map(_settled_wall())
    origin, direction, ranges, t = _walking_at_a_wall(np.full(100, 0.2), seed)
    free = plane_map.associate(origin, direction, ranges)
    assert (free == -1).all()
    newest = t > 0.18
    which = plane_map.agree(origin, direction, ranges, t, free, newest)
    assert (which[newest] == 0).mean() > 0.95 and (which[~newest] == -1).all()
    # offsets scattered over 5-35 cm: no agreement
    scattered = np.random.default_rng(seed).uniform(0.05, 0.35, 100)
    origin, direction, ranges, t = _walking_at_a_wall(scattered, seed)
    assert (plane_map.agree(origin, direction, ranges, t, free, newest) == -1).all()
    # alike, but only 0.05 s of them
    origin, direction, ranges, t = _walking_at_a_wall(np.full(25, 0.2), seed, 0.05)
    newest = t > 0.03
    assert (plane_map.agree(origin, direction, ranges, t, free[:25], newest) == -1).all()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rays_from_behind_a_wall_do_not_agree_with_its_near_face(seed: int) -> None:
    """A wall seen from one side (its face at x = 3), met later from behind: the rays on
    its far face, 12 cm on (its thickness), agree on their offset as the rays of a head
    12 cm behind would, but their beams come from the other side, and are not its rays."""
    wall = _settled_wall()
    plane_map = _map(wall)
    origin, direction, ranges, t = _walking_at_a_wall(np.zeros(100), seed)
    seen = plane_map.associate(origin, direction, ranges)
    assert (seen == 0).all()
    plane_map.observe(seen, origin, origin + ranges[:, None] * direction, 0.2, 0.0)
    assert wall.side == 100
    # the same walk mirrored about x = 3.06: from x = 5.12 towards the far face at 3.12
    behind, back = origin * [-1, 1, 1] + [6.12, 0.0, 0.0], direction * [-1, 1, 1]
    free = plane_map.associate(behind, back, ranges)
    assert (free == -1).all()
    newest = t > 0.18
    assert (plane_map.agree(behind, back, ranges, t, free, newest) == -1).all()
    # the near face's side unknown, they were tied to it
    wall.side = 0
    assert (plane_map.agree(behind, back, ranges, t, free, newest)[newest] == 0).mean() > 0.95
    # a wall 6 cm thick: its far face within the gate
    wall.side = 100
    behind = origin * [-1, 1, 1] + [6.06, 0.0, 0.0]
    assert (plane_map.associate(behind, back, ranges) == -1).all()
    wall.side = 0
    assert (plane_map.associate(behind, back, ranges) == 0).mean() > 0.9


def _stripes(corners: list[tuple[float, float]], seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rays from the origin onto plumb stripes (a pitch sweep at one yaw each) at the
    plan points ``corners``, 0.04 m wide and 1.1 m high, 300 points each."""
    rng = np.random.default_rng(seed)
    points = np.vstack(
        [
            np.column_stack(
                [
                    x + rng.uniform(-0.02, 0.02, 300),
                    y + rng.uniform(-0.02, 0.02, 300),
                    rng.uniform(-0.9, 0.2, 300),
                ]
            )
            for x, y in corners
        ]
    )
    ranges = np.linalg.norm(points, axis=1)
    return np.zeros_like(points), points / ranges[:, None], ranges


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_plane_through_stripes_on_two_walls_is_no_wall(seed: int) -> None:
    """sweep_then_walk seed 4: the head pitching at one yaw drew plumb stripes on two
    walls, and a plumb plane through them, 38 deg off the room's walls (its 1287 points
    in two clusters 3.6 m apart), was found as a wall and took the gyro's z scale to
    -4.2 per mille (true +4.9). Two stripes 2.1 m apart are no wall; the same with the
    wall between them seen is one."""
    plane_map = _map()
    plane_map.pool(np.zeros(600), *_stripes([(3.0, 1.5), (1.5, 3.0)], seed))
    assert plane_map.discover(1.0, 0.0) == []
    whole = [(3.0 - s, 1.5 + s) for s in np.linspace(0.0, 1.5, 8)]
    plane_map = _map()
    plane_map.pool(np.zeros(2400), *_stripes(whole, seed))
    found = plane_map.discover(1.0, 0.0)
    assert len(found) == 1
    assert abs(abs(found[0].model[0]) - np.sqrt(0.5)) < 0.01  # the diagonal wall


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_wall_seen_on_both_sides_of_a_wide_doorway_is_found(seed: int) -> None:
    """A wall at x = 3 with a doorway 1.4 m wide (wider than max_gap_m): its stripes on
    both sides are one wall, found by its longer side. The beam pitched down (no level
    beams, whose lines find a wall by the plan's lines too)."""
    left = [(3.0, y) for y in np.linspace(-2.0, -0.7, 6)]
    right = [(3.0, y) for y in np.linspace(0.7, 1.5, 4)]
    origin, direction, ranges = _stripes(left + right, seed)
    points = direction * ranges[:, None] - [0.0, 0.0, 0.6]
    ranges = np.linalg.norm(points, axis=1)
    plane_map = _map()
    plane_map.pool(np.zeros(3000), origin, points / ranges[:, None], ranges)
    found = plane_map.discover(1.0, 0.0)
    assert len(found) == 1
    assert abs(abs(found[0].model[0]) - 1.0) < 0.01 and abs(abs(found[0].model[3]) - 3.0) < 0.02
    assert found[0].hi[1] < -0.6  # the longer side's points only


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_plane_leaning_5_deg_from_plumb_is_no_wall(seed: int) -> None:
    """sweep_u seed 1, once slices of stripes were no walls: at 11.3 s a slice leaning
    8.7 deg was found instead, and the map came out 2.2x the batch's; sweep_t seed 1's
    slices leaned 3.3-6.4 deg. Walls lean within max_tilt_deg (3 deg); 2 deg is one."""
    for lean_deg, new in ((5.0, 0), (2.0, 1)):
        origin, direction, ranges = _wall_pool(2.0, 0.0, seed)
        points = direction * ranges[:, None]
        points[:, 0] += np.tan(np.radians(lean_deg)) * points[:, 2]
        ranges = np.linalg.norm(points, axis=1)
        plane_map = _map()
        plane_map.pool(np.zeros(len(ranges)), origin, points / ranges[:, None], ranges)
        assert len(plane_map.discover(1.0, 0.0)) == new, lean_deg
