"""`hulidar demo`: simulate, process and evaluate the bundled demo walk."""

from __future__ import annotations

import subprocess
import sys

import matplotlib.image as mpimg
import numpy as np
import open3d as o3d
import pytest


@pytest.mark.slow
def test_demo_leaves_a_readable_ply_and_a_top_view(tmp_path):
    out = tmp_path / "demo"
    for _ in range(2):  # a second run replaces the first's simulation
        res = subprocess.run(
            [sys.executable, "-m", "slam", "demo", "--out", str(out)],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert res.returncode == 0, res.stderr
    print(res.stdout)
    ply, png = out / "out" / "map.ply", out / "out" / "top.png"
    assert str(ply) in res.stdout and str(png) in res.stdout
    assert "map error mean (cm)" in res.stdout
    cloud = o3d.t.io.read_point_cloud(str(ply))
    assert len(cloud.point.positions) > 10_000
    assert {"t", "label", "colors"} <= set(cloud.point)
    image = mpimg.imread(png)
    assert image.shape[0] > 500 and image.shape[1] > 500
    assert np.std(image[..., :3]) > 0.05  # not a blank canvas
    assert (out / "out" / "evaluation.json").is_file() and (out / "out" / "eval_top.png").is_file()
