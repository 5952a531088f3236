"""Ctrl-C during a live replay still leaves valid output files."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO

import numpy as np
import open3d as o3d
import pytest
from synthetic_walks import sweep_walk

from slam.bag import write_walk
from slam.config import load_config
from slam.trajectory import read_tum


def _replayed_until(stream: IO[str], t_s: float, timeout_s: float) -> float:
    """Reads the live status line until it shows ``t_s`` of the walk replayed (a fixed
    sleep replayed only 1 s on a loaded machine); the walk time it last showed."""
    deadline, shown, line = time.monotonic() + timeout_s, -1.0, ""
    while shown < t_s and time.monotonic() < deadline:
        char = stream.read(1)
        if not char:
            break
        line = "" if char in "\r\n" else line + char  # "\r" arrives as "\n" in text mode
        if (found := re.match(r"t\s+([0-9.]+) s ", line)) is not None:
            shown = float(found.group(1))
    return shown


@pytest.mark.slow
def test_sigint_during_replay_writes_every_file(tmp_path: Path) -> None:
    walk, _ = sweep_walk(duration=30.0, range_noise=0.01)
    bag = write_walk(walk, tmp_path / "walk", load_config())
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "slam",
            "live",
            "--source",
            f"bag:{bag}",
            "--rate",
            "1.0",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None
    shown = _replayed_until(proc.stderr, 3.0, timeout_s=90.0)
    assert shown >= 3.0 and proc.poll() is None
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    assert "interrupted" in stdout
    report = json.loads((out / "report.json").read_text())
    online = report["online"]
    assert online["interrupted"] is True
    assert 1.0 < report["duration_s"] < 25.0  # part of the walk
    for key in ("mean", "p50", "p95", "max"):
        assert np.isfinite(online["update_ms"][key])
    assert set(online["step_alert_latency_s"]) == {"mean", "p95", "n"}
    traj = read_tum(out / "trajectory.tum", walk.t0_ns)
    assert len(traj) == report["counts"]["keyframes"] > 10
    cloud = o3d.t.io.read_point_cloud(str(out / "map.ply"))
    assert len(cloud.point.positions) == report["counts"]["points"] > 100
    assert (out / "steps.csv").read_text().startswith("t,x,y,z,height_m,direction")


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--source", "nope"], "expected bag:PATH or device:CONFIG"),
        (["--source", "bag:{tmp}/missing"], "no such file or directory"),
        (["--source", "bag:{tmp}/walk", "--rate", "fast"], "a positive number or 'max'"),
        (["--source", "device:{tmp}/helmet.yaml"], "no lidar or imu under `devices:`"),
        (["--source", "bag:{tmp}/walk", "--out", "{tmp}/helmet.yaml"], "a file is there"),
    ],
)
def test_bad_input_is_one_error_line(tmp_path: Path, args: list[str], says: str) -> None:
    (tmp_path / "walk").mkdir()
    (tmp_path / "helmet.yaml").write_text("lidar_profile: tfmini_plus\n")
    args = [a.format(tmp=tmp_path) for a in args]
    if "--out" not in args:
        args += ["--out", str(tmp_path / "out")]
    proc = subprocess.run(
        [sys.executable, "-m", "slam", "live", *args, "--quiet"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0], proc.stderr
