"""A simulated walk on disk: a standard bag that reads back whole, the truth beside it,
and the same seed giving the same bytes."""

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner
from rosbags.highlevel import AnyReader

from slam.bag import read_walk
from slam.cli import main
from slam.cli.simulate import command
from slam.errors import InputError
from slam.floorplan import load_floorplan
from slam.sim.run import simulate
from slam.sim.scenario import bundled_scenarios, load_scenario
from slam.sim.writer import write_sim
from slam.trajectory import read_tum

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    result = simulate(load_scenario("demo"))
    out = write_sim(result, tmp_path_factory.mktemp("demo"))
    return result, out


def test_bag_has_standard_types_and_every_sample(demo):
    result, out = demo
    with AnyReader([out / "walk"]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert types == {
        "/imu/data_raw": "sensor_msgs/msg/Imu",
        "/lidar/range": "sensor_msgs/msg/Range",
        "/tf_static": "tf2_msgs/msg/TFMessage",
    }
    walk = read_walk(out / "walk", result.config)
    assert counts["/imu/data_raw"] == len(walk.imu) == len(result.walk.imu)
    assert counts["/lidar/range"] == len(walk.lidar) == len(result.walk.lidar)
    # same absolute stamps to the ns, same values
    shift = (walk.t0_ns - result.walk.t0_ns) * 1e-9
    np.testing.assert_allclose(walk.imu.t + shift, result.walk.imu.t, atol=1e-9)
    np.testing.assert_array_equal(walk.imu.gyro, result.walk.imu.gyro)
    np.testing.assert_array_equal(walk.lidar.status, result.walk.lidar.status)
    ok = walk.lidar.ok
    np.testing.assert_allclose(walk.lidar.range[ok], result.walk.lidar.range[ok], atol=1e-6)  # float32
    assert walk.calibration.source == "tf_static"
    np.testing.assert_allclose(walk.calibration.lidar_translation, result.walk.calibration.lidar_translation)


def test_truth_files(demo):
    result, out = demo
    gt = read_tum(out / "gt.tum", result.walk.t0_ns)
    assert len(gt) == len(result.walk.imu)
    # the world frame is the first IMU pose: origin there, heading zero
    np.testing.assert_allclose(gt.position[0], 0.0, atol=1e-6)
    assert abs(gt.yaw()[0]) < 1e-6
    plan = load_floorplan(out / "floorplan.json")
    assert plan.floor_z(np.zeros((1, 2)))[0] == pytest.approx(-1.70)
    truth = json.loads((out / "truth.json").read_text())
    assert np.linalg.norm(truth["gyro_bias_start"]) == pytest.approx(np.radians(0.5))
    assert truth["phases"][0]["kind"] == "sweep"
    with (out / "steps_gt.csv").open() as f:
        assert next(csv.reader(f)) == ["t", "x", "y", "z", "height_m", "direction"]
    lt = np.load(out / "lidar_truth.npz")
    assert len(lt["true_range"]) == len(result.walk.lidar)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_same_seed_same_bag(tmp_path, storage):
    runner = CliRunner()
    for name in ("a", "b"):
        res = runner.invoke(
            command, ["demo", "--out", str(tmp_path / name), "--seed", "3", "--storage", storage]
        )
        assert res.exit_code == 0, res.output
    other = runner.invoke(
        command, ["demo", "--out", str(tmp_path / "c"), "--seed", "4", "--storage", storage]
    )
    assert other.exit_code == 0
    files = sorted(p.name for p in (tmp_path / "a" / "walk").iterdir())
    assert files == sorted(p.name for p in (tmp_path / "b" / "walk").iterdir())
    for name in files:
        assert (tmp_path / "a" / "walk" / name).read_bytes() == (tmp_path / "b" / "walk" / name).read_bytes()
    for name in ("gt.tum", "steps_gt.csv", "truth.json", "floorplan.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    db = next(p.name for p in (tmp_path / "a" / "walk").iterdir() if p.suffix != ".yaml")
    assert (tmp_path / "a" / "walk" / db).read_bytes() != (tmp_path / "c" / "walk" / db).read_bytes()


def test_list_names_every_bundled_scenario():
    res = CliRunner().invoke(command, ["--list"])
    assert res.exit_code == 0
    for name, description in bundled_scenarios().items():
        assert name in res.output and description in res.output
        assert description


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["simulate", "no_such_scenario", "--out", "x"], "no scenario named 'no_such_scenario'"),
        (["simulate", "bad.yaml", "--out", "x"], "bad.yaml: motion: Field required"),
        (["simulate", "demo"], "give a SCENARIO and --out DIR"),
    ],
)
def test_cli_errors_are_one_line(args, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.yaml").write_text("description: no motion\nplan: u_shape\n")
    monkeypatch.setattr("sys.argv", ["hulidar", *args])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code != 0
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_existing_walk_is_not_overwritten(demo, tmp_path):
    result, out = demo
    with pytest.raises(InputError, match="already exists"):
        write_sim(result, out)


def test_a_scenario_file_with_its_own_plan(tmp_path):
    """A user's scenario next to a user's plan (a 3 x 3 m room), named relative to it."""
    (tmp_path / "room.json").write_text(
        '{"walls": [[[0, 0], [3, 0]], [[3, 0], [3, 3]], [[3, 3], [0, 3]], [[0, 3], [0, 0]]],'
        ' "floor": [{"z": 0.0, "polygon": [[0, 0], [3, 0], [3, 3], [0, 3]]}], "ceiling_z": 2.5,'
        ' "start": {"x": 1.5, "y": 1.5, "yaw_deg": 0}}'
    )
    (tmp_path / "mine.yaml").write_text(
        "description: my room\nplan: room.json\nmotion:\n  phases:\n"
        "    - {kind: still, duration_s: 2}\n    - {kind: walk, waypoints: [[2.5, 1.5]], speed_m_s: 0.5}\n"
    )
    r = simulate(load_scenario(tmp_path / "mine.yaml"))
    assert r.scenario.name == "mine"
    assert r.truth.position[-1, 0] > 0.8  # walked about 1 m
    hit = r.lidar_truth["true_range"]
    assert np.all(np.isfinite(hit)) and hit.max() < 5.0  # a closed room
