"""A simulated walk on disk, in the layout INTERFACE.md gives ("A simulated walk")."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Literal

import numpy as np

from slam.bag import write_walk
from slam.errors import InputError
from slam.floorplan import boxes_to_json, save_floorplan
from slam.sim.run import SimResult
from slam.trajectory import write_tum

STEP_COLUMNS = ("t", "x", "y", "z", "height_m", "direction")


def write_steps(path: Path, result: SimResult) -> None:
    """steps_gt.csv: the steps.csv columns, t in absolute seconds like the other outputs."""
    t0 = result.walk.t0_ns * 1e-9
    with path.open("w", newline="") as f:
        out = csv.writer(f)
        out.writerow(STEP_COLUMNS)
        for s in result.steps:
            out.writerow(
                [
                    f"{t0 + s.t:.6f}",
                    f"{s.x:.4f}",
                    f"{s.y:.4f}",
                    f"{s.z:.4f}",
                    f"{s.height_m:.4f}",
                    s.direction,
                ]
            )


def write_sim(
    result: SimResult, out_dir: str | Path, storage: Literal["sqlite3", "mcap"] = "sqlite3"
) -> Path:
    """DIR/walk/ (the bag), gt.tum, floorplan.json, steps_gt.csv, clutter.json,
    truth.json and lidar_truth.npz. ``out_dir`` may exist but must not hold a walk."""
    out = Path(out_dir)
    if (out / "walk").exists():
        raise InputError(f"{out / 'walk'}: already exists; choose another --out or remove it")
    out.mkdir(parents=True, exist_ok=True)
    write_walk(result.walk, out / "walk", result.config, storage)
    write_tum(out / "gt.tum", result.truth, result.walk.t0_ns)
    save_floorplan(result.plan, out / "floorplan.json")
    write_steps(out / "steps_gt.csv", result)
    (out / "clutter.json").write_text(json.dumps(boxes_to_json(result.boxes), indent=1) + "\n")
    (out / "truth.json").write_text(json.dumps(result.info, indent=1) + "\n")
    np.savez_compressed(out / "lidar_truth.npz", **result.lidar_truth)
    return out
