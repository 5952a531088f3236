"""The files a processed walk is written as, read back with Open3D and our readers."""

from __future__ import annotations

import csv
import json

import numpy as np
import open3d as o3d
import pytest
from synthetic_walks import sweep_walk

from slam import paper
from slam.config import load_config
from slam.outputs import LABEL_COLOURS, read_outputs, write_outputs
from slam.result import Label, Step


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    walk, _ = sweep_walk(8.0)
    result = paper.run(walk, load_config())
    result.labels[:50] = Label.STEP_UP
    result.labels[50:90] = Label.STEP_DOWN
    result.steps = [Step(3.25, 1.0, 2.0, -1.5, 0.05, "up"), Step(5.5, 2.0, 2.0, -1.5, 0.03, "down")]
    out = tmp_path_factory.mktemp("out")
    report = write_outputs(out, walk, result, {"extra_key": 7}, started=0.0)
    return walk, result, out, report


def test_map_ply_reads_back_in_open3d_with_every_field(written):
    walk, result, out, _ = written
    cloud = o3d.t.io.read_point_cloud(str(out / "map.ply"))
    assert cloud.point.positions.dtype == o3d.core.float64
    assert cloud.point["t"].dtype == o3d.core.float64
    assert cloud.point["label"].dtype == o3d.core.int32
    assert cloud.point.colors.dtype == o3d.core.uint8
    np.testing.assert_array_equal(cloud.point.positions.numpy(), result.points)
    np.testing.assert_array_equal(cloud.point["t"].numpy()[:, 0], walk.t0_ns * 1e-9 + result.point_t)
    np.testing.assert_array_equal(cloud.point["label"].numpy()[:, 0], result.labels)
    colours = cloud.point.colors.numpy()
    assert tuple(colours[0]) == LABEL_COLOURS[Label.STEP_UP] == (230, 20, 20)
    assert tuple(colours[60]) == LABEL_COLOURS[Label.STEP_DOWN] == (20, 190, 40)
    assert len({LABEL_COLOURS[lab] for lab in Label}) == len(Label)


def test_steps_csv_trajectory_and_report(written):
    walk, result, out, report = written
    rows = list(csv.reader((out / "steps.csv").open()))
    assert rows[0] == ["t", "x", "y", "z", "height_m", "direction"]
    assert float(rows[1][0]) == pytest.approx(walk.t0_ns * 1e-9 + 3.25, abs=1e-6)
    assert rows[1][4:] == ["0.0500", "up"] and rows[2][5] == "down"
    tum = np.loadtxt(out / "trajectory.tum")
    assert tum.shape == (len(result.trajectory), 8)
    on_disk = json.loads((out / "report.json").read_text())
    assert on_disk == json.loads(json.dumps(report))
    assert on_disk["duration_s"] == pytest.approx(walk.duration_s)
    assert on_disk["processing_s"] > 0
    assert on_disk["method"] == "paper" and on_disk["extra_key"] == 7
    assert on_disk["counts"]["points"] == len(result.points)
    assert on_disk["counts"]["labels"]["step_up"] == 50
    assert {"estimate", "map", "write"} <= set(on_disk["timings_s"])


def test_outputs_read_back_into_a_result(written):
    walk, result, out, _ = written
    back, _ = read_outputs(out, walk.t0_ns)
    np.testing.assert_array_equal(back.points, result.points)
    np.testing.assert_array_equal(back.labels, result.labels)
    np.testing.assert_allclose(back.point_t, result.point_t, atol=1e-6)
    np.testing.assert_allclose(back.trajectory.position, result.trajectory.position, atol=1e-6)
    assert [(s.direction, s.height_m) for s in back.steps] == [("up", 0.05), ("down", 0.03)]
    assert back.steps[0].t == pytest.approx(3.25, abs=1e-6)
    assert back.method == "paper"
