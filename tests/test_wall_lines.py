"""Wall segments from points: a room's outline with a doorway comes back as its walls."""

import numpy as np
import pytest

from slam.wall_lines import LineSettings, dominant_direction, square_to_dominant, wall_segments


def _points_along(a, b, spacing, rng, sigma):
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = int(np.linalg.norm(b - a) / spacing) + 1
    s = np.linspace(0.0, 1.0, n)[:, None]
    return a + s * (b - a) + rng.normal(0.0, sigma, (n, 2))


def _turn(xy, deg):
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.asarray(xy) @ np.array([[c, s], [-s, c]])


def test_a_turned_room_with_a_doorway_gives_its_five_walls():
    rng = np.random.default_rng(1)
    walls = [((0, 0), (6, 0)), ((6, 0), (6, 4)), ((6, 4), (3.0, 4)), ((2.0, 4), (0, 4)), ((0, 4), (0, 0))]
    turned = [tuple(_turn(np.array(w), 30.0)) for w in walls]
    pts = np.vstack([_points_along(a, b, 0.1, rng, 0.02) for a, b in turned])
    pts = np.vstack([pts, rng.uniform(-2, 6, (40, 2))])  # clutter: too sparse for a wall
    found = wall_segments(pts, LineSettings(min_points=8))
    assert len(found) == 5
    assert np.degrees(dominant_direction(found)) == pytest.approx(30.0, abs=0.3)
    for a, b in turned:  # each true wall has a found one with both ends within 10 cm
        ends = np.array([a, b])
        d = np.minimum(
            np.linalg.norm(found - ends[None], axis=2).max(axis=1),
            np.linalg.norm(found - ends[None, ::-1], axis=2).max(axis=1),
        )
        assert d.min() < 0.10
    # the doorway stays open: no segment crosses the gap's middle
    door = _turn(np.array([[2.5, 4.0]]), 30.0)[0]
    mids = found.mean(axis=1)
    assert np.linalg.norm(mids - door, axis=1).min() > 0.8


def test_squaring_turns_near_walls_onto_the_axes_and_keeps_the_rest():
    seg = np.array([[[0, 0], [10, 0.2]], [[0, 0], [0.1, 5]], [[0, 0], [3, 3]]], float)
    out = square_to_dominant(seg, 3.0)
    d = out[:, 1] - out[:, 0]
    np.testing.assert_allclose(np.hypot(d[:, 0], d[:, 1]), np.hypot(*(seg[:, 1] - seg[:, 0]).T))
    angles = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    base = np.degrees(dominant_direction(seg))
    assert angles[0] == pytest.approx(base, abs=1e-9)
    assert angles[1] == pytest.approx(base + 90.0, abs=1e-9)
    assert angles[2] == pytest.approx(45.0, abs=1e-9)  # 45 deg off the axes: left alone
