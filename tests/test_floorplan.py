"""Floor plan geometry against hand-computed hits and distances."""

import json

import numpy as np
import pytest

from slam.errors import InputError
from slam.floorplan import (
    Box,
    FloorPlan,
    FloorRegion,
    Hit,
    distance,
    load_floorplan,
    raycast,
    save_floorplan,
)
from slam.sim.scenario import PLAN_DIR


def _rect(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


@pytest.fixture
def room() -> FloorPlan:
    """A 10 x 4 m room, a 5 cm step up at x = 6 and a 5 % ramp region beyond x = 8."""
    walls = [[[0, 0], [10, 0]], [[10, 0], [10, 4]], [[10, 4], [0, 4]], [[0, 4], [0, 0]]]
    floors = [
        FloorRegion(0.0, _rect(0, 0, 6, 4)),
        FloorRegion(0.05, _rect(6, 0, 8, 4)),
        FloorRegion(0.05, _rect(8, 0, 10, 4), (0.05, 0.0)),
    ]
    return FloorPlan(np.array(walls, dtype=float), floors, 2.5, (1.0, 2.0, 0.0))


def _cast(plan, origin, direction, objects=None):
    d = np.asarray(direction, dtype=float)
    r, n, k = raycast(plan, np.array([origin], dtype=float), np.array([d / np.linalg.norm(d)]), objects)
    return r[0], n[0], int(k[0])


def test_wall_at_known_distance(room):
    r, n, k = _cast(room, (1.0, 2.0, 1.5), (0, 1, 0))
    assert k == Hit.WALL and r == pytest.approx(2.0)
    np.testing.assert_allclose(n, (0, -1, 0), atol=1e-12)
    # 30 degrees off the wall normal: 2 / cos(30)
    r, _, _ = _cast(room, (1.0, 2.0, 1.5), (np.sin(np.radians(30)), -np.cos(np.radians(30)), 0))
    assert r == pytest.approx(2.0 / np.cos(np.radians(30)))


def test_floor_under_pitched_beam(room):
    pitch = np.radians(40)
    r, n, k = _cast(room, (1.0, 2.0, 1.7), (np.cos(pitch), 0, -np.sin(pitch)))
    assert k == Hit.FLOOR and r == pytest.approx(1.7 / np.sin(pitch))
    np.testing.assert_allclose(n, (0, 0, 1), atol=1e-12)


def test_riser_and_step_tread(room):
    # level beam 2 cm above the lower floor meets the riser at x = 6
    r, n, k = _cast(room, (5.0, 2.0, 0.02), (1, 0, 0))
    assert k == Hit.RISER and r == pytest.approx(1.0)
    np.testing.assert_allclose(n, (-1, 0, 0), atol=1e-12)
    # straight down onto the raised tread
    r, _, k = _cast(room, (7.0, 2.0, 1.0), (0, 0, -1))
    assert k == Hit.FLOOR and r == pytest.approx(0.95)
    # the riser is the only one: the ramp joins the tread without a height change
    assert np.count_nonzero(room.surfaces().vertical.kind == Hit.RISER) == 1


def test_ramp_floor_height(room):
    np.testing.assert_allclose(
        room.floor_z(np.array([[1, 1], [7, 1], [9, 1], [11, 1]])), [0, 0.05, 0.1, np.nan]
    )
    r, n, k = _cast(room, (9.0, 2.0, 1.0), (0, 0, -1))
    assert k == Hit.FLOOR and r == pytest.approx(0.9)
    np.testing.assert_allclose(n, np.array([-0.05, 0, 1]) / np.hypot(0.05, 1))


def test_ceiling(room):
    r, n, k = _cast(room, (1.0, 2.0, 1.7), (0, 0, 1))
    assert k == Hit.CEILING and r == pytest.approx(0.8)
    np.testing.assert_allclose(n, (0, 0, -1), atol=1e-12)


def test_box_and_miss(room):
    box = Box((4.0, 2.0, 0.5), (1.0, 1.0, 1.0))
    r, n, k = _cast(room, (1.0, 2.0, 0.5), (1, 0, 0), [box])
    assert k == Hit.OBJECT and r == pytest.approx(2.5)
    np.testing.assert_allclose(n, (-1, 0, 0), atol=1e-12)
    turned = Box((4.0, 2.0, 0.5), (1.0, 1.0, 1.0), 45.0)  # a corner faces the ray
    r, _, _ = _cast(room, (1.0, 2.0, 0.5), (1, 0, 0), [turned])
    assert r == pytest.approx(3.0 - np.sqrt(0.5))
    # out of the room through the floor's edge: nothing
    r, _, k = _cast(room, (1.0, 2.0, 1.0), (0, 0, -1), None)
    assert k == Hit.FLOOR
    r, _, k = _cast(FloorPlan(np.zeros((0, 2, 2)), room.floors, 2.5), (20.0, 2.0, 1.0), (1, 0, 0))
    assert k == Hit.NONE and np.isinf(r)


def test_distance(room):
    pts = np.array([[1.0, 2.0, 1.7], [1.0, 0.3, 1.0], [5.9, 2.0, 0.02], [3.0, 2.0, 0.5]])
    d, k = distance(room, pts, [Box((3.0, 2.0, 0.5), (1.0, 1.0, 0.4))])
    np.testing.assert_allclose(d, [0.8, 0.3, 0.02, 0.2], atol=1e-12)
    assert k.tolist() == [Hit.CEILING, Hit.WALL, Hit.FLOOR, Hit.OBJECT]


def test_round_trip_and_transform(room, tmp_path):
    path = tmp_path / "plan.json"
    save_floorplan(room, path)
    back = load_floorplan(path)
    assert back.floors[2].slope == (0.05, 0.0) and back.start == room.start
    moved = back.transformed(np.pi / 2, (1.0, 0.0, -1.7))
    # the ramp point (9, 1) lands at (-1 + 1, 9) = (0, 9) and keeps its height minus 1.7
    assert moved.floor_z(np.array([[0.0, 9.0]]))[0] == pytest.approx(0.1 - 1.7)


def test_bad_files(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InputError, match=r"bad\.json"):
        load_floorplan(bad)
    bad.write_text(json.dumps({"walls": [], "ceiling_z": 2.6}))
    with pytest.raises(InputError, match="floor"):
        load_floorplan(bad)


@pytest.mark.parametrize("path", sorted(PLAN_DIR.glob("*.json")), ids=lambda p: p.stem)
def test_bundled_plans_are_closed_where_they_should_be(path):
    """From the start, a level ring of rays meets a wall or nothing (an opening)."""
    plan = load_floorplan(path)
    x, y, _ = plan.start
    z = plan.floor_z(np.array([[x, y]]))[0] + 1.7
    a = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    r, _, k = raycast(plan, np.tile([x, y, z], (360, 1)), np.column_stack([np.cos(a), np.sin(a), 0 * a]))
    assert np.all((k == Hit.WALL) | (k == Hit.NONE))
    assert np.isfinite(r).mean() > 0.5


@pytest.mark.parametrize("name", ["step_corridor", "office", "ramp"])
def test_every_hit_lies_on_a_surface(name):
    """Random rays from inside: each hit point is at zero distance from the plan, and
    nothing is closer along the ray than the hit."""
    plan = load_floorplan(PLAN_DIR / f"{name}.json")
    rng = np.random.default_rng(1)
    x, y, _ = plan.start
    origins = np.tile([x, y, 0.0], (2000, 1)) + rng.uniform(-0.4, 0.4, (2000, 3))
    origins[:, 2] = plan.floor_z(origins[:, :2]) + rng.uniform(0.2, 2.0, 2000)
    dirs = rng.standard_normal((2000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    r, _, _ = raycast(plan, origins, dirs)
    hit = np.isfinite(r)
    assert hit.mean() > 0.9
    d, _ = distance(plan, origins[hit] + r[hit, None] * dirs[hit])
    np.testing.assert_allclose(d, 0.0, atol=1e-9)
    halfway, _ = distance(plan, origins[hit] + 0.5 * r[hit, None] * dirs[hit])
    assert np.all(halfway > 0.0)
