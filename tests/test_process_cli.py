"""`hulidar process` end to end on a bag, and its errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import open3d as o3d
import pytest
from synthetic_walks import ROOM, sweep_walk

from slam.bag import write_walk
from slam.config import load_config


def _hulidar(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "slam", *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    walk, _ = sweep_walk(20.0, pitch_amp=0.9, range_noise=0.01)
    path = tmp_path_factory.mktemp("bags") / "sweep"
    write_walk(walk, path, load_config())
    return path


@pytest.mark.slow
def test_process_writes_every_output(bag, tmp_path):
    out = tmp_path / "out"
    res = _hulidar("process", str(bag), "--out", str(out), "--method", "paper")
    assert res.returncode == 0, res.stderr
    assert str(out / "map.ply") in res.stdout and "paper:" in res.stdout
    for name in ("map.ply", "trajectory.tum", "steps.csv", "report.json", "top.png"):
        assert (out / name).stat().st_size > 0
    cloud = o3d.t.io.read_point_cloud(str(out / "map.ply"))
    points = cloud.point.positions.numpy()
    assert len(points) > 9000 and {"t", "label", "colors"} <= set(cloud.point)
    assert np.mean(ROOM.distance(points)) < 0.02  # 1 cm range noise, no gyro error
    labels = cloud.point["label"].numpy()[:, 0]
    assert {1, 2, 3} <= set(np.unique(labels))  # floor, walls and ceiling seen
    report = json.loads((out / "report.json").read_text())
    assert report["method"] == "paper" and report["duration_s"] == pytest.approx(20.0, abs=0.01)
    assert report["processing_s"] > 0
    assert {"load", "estimate", "map", "write"} <= set(report["timings_s"])
    assert (out / "steps.csv").read_text().splitlines()[0] == "t,x,y,z,height_m,direction"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["process", "/nonexistent/bag", "--out", "OUT"],
            "error: /nonexistent/bag: no such file or directory",
        ),
        (
            ["process", "BAG", "--out", "OUT", "--detector", "smoother", "--method", "paper"],
            "needs --method smoother",
        ),
        (["process", "BAG", "--out", "OUT", "--config", "CONFIG"], "paper.window: unknown key"),
    ],
)
def test_process_errors_are_one_line(bag, tmp_path, args, message):
    config = tmp_path / "bad.yaml"
    config.write_text("paper:\n  window: 0.5\n")
    args = [
        a.replace("BAG", str(bag)).replace("OUT", str(tmp_path / "o")).replace("CONFIG", str(config))
        for a in args
    ]
    res = _hulidar(*args)
    assert res.returncode == 1
    assert message in res.stderr
    assert "Traceback" not in res.stderr
