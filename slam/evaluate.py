"""How good a processed walk is, against a floor plan or a simulated walk's truth.

Map: the distance of every map point to the nearest surface of the plan (clutter boxes
count as surfaces, so a point on a box is judged against the box). Trajectory: position
and yaw error at the result's own pose times. The noise floor: the same walk mapped with
the true beam poses and the measured ranges, the simulator's outlier rays left out; a
map cannot be better than that. Steps: detected steps are matched one to one to the true
ones of the same direction by their position along the path (the distance the head has
walked, on the true path, up to the step's time), within ``MATCH_M``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slam.errors import InputError
from slam.floorplan import Box, FloorPlan, Hit, distance, load_clutter, load_floorplan
from slam.outputs import LABEL_NAMES, read_steps_csv
from slam.result import Label, ProcessResult, Step
from slam.trajectory import Trajectory, read_tum
from slam.walk import F64, Walk

MATCH_M = 0.5  # a detected step further than this along the path from a true one is a false alarm


@dataclass
class Truth:
    """What is known about a walk: its plan, and for a simulated walk everything else."""

    plan: FloorPlan
    boxes: list[Box] = field(default_factory=list)
    trajectory: Trajectory | None = None
    steps: list[Step] | None = None
    lidar: dict[str, NDArray] | None = None  # lidar_truth.npz
    info: dict[str, Any] = field(default_factory=dict)  # truth.json
    root: Path | None = None

    @property
    def t0_ns(self) -> int:
        return int(self.info.get("t0_ns", 0))


def load_truth(simdir: str | Path, t0_ns: int | None = None) -> Truth:
    """A simulator's folder (INTERFACE.md, "A simulated walk"), times relative to
    ``t0_ns`` (give the walk's: a bag reader's time origin, the first IMU stamp, need
    not be the simulator's)."""
    root = Path(simdir)
    if not (root / "floorplan.json").is_file():
        raise InputError(f"{root}: not a simulated walk (no floorplan.json); see `hulidar simulate`")
    info = json.loads((root / "truth.json").read_text()) if (root / "truth.json").is_file() else {}
    sim_t0_ns = int(info.get("t0_ns", 0))
    t0_ns = sim_t0_ns if t0_ns is None else t0_ns
    info["t0_ns"] = t0_ns
    truth = Truth(load_floorplan(root / "floorplan.json"), info=info, root=root)
    if (root / "clutter.json").is_file():
        truth.boxes = load_clutter(root / "clutter.json")
    if (root / "gt.tum").is_file():
        truth.trajectory = read_tum(root / "gt.tum", t0_ns)
    if (root / "steps_gt.csv").is_file():
        truth.steps = read_steps_csv(root / "steps_gt.csv", t0_ns)
    if (root / "lidar_truth.npz").is_file():
        with np.load(root / "lidar_truth.npz") as data:
            truth.lidar = {k: data[k] for k in data.files}
        for key in ("t", "stamp"):  # relative to the simulator's t0
            truth.lidar[key] = truth.lidar[key] + (sim_t0_ns - t0_ns) * 1e-9
    return truth


def error_stats(dist_m: F64) -> dict[str, float]:
    """mean, median, p95 and max in cm, and the count."""
    d = np.asarray(dist_m, dtype=np.float64) * 100.0
    if len(d) == 0:
        return {
            "n": 0,
            "mean_cm": float("nan"),
            "median_cm": float("nan"),
            "p95_cm": float("nan"),
            "max_cm": float("nan"),
        }
    return {
        "n": len(d),
        "mean_cm": float(d.mean()),
        "median_cm": float(np.median(d)),
        "p95_cm": float(np.percentile(d, 95)),
        "max_cm": float(d.max()),
    }


def map_errors(points: F64, labels: NDArray[np.int32], truth: Truth) -> tuple[dict[str, Any], F64]:
    """Point-to-surface error statistics overall, per label and per true surface; and
    the per-point distances (m)."""
    dist, kind = distance(truth.plan, points, truth.boxes or None)
    per_label = {LABEL_NAMES[lab]: error_stats(dist[labels == lab]) for lab in Label if np.any(labels == lab)}
    per_surface = {Hit(k).name.lower(): error_stats(dist[kind == k]) for k in np.unique(kind)}
    return {"all": error_stats(dist), "per_label": per_label, "per_surface": per_surface}, dist


def _wrap(angle: F64) -> F64:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def trajectory_errors(estimate: Trajectory, truth: Trajectory) -> dict[str, float]:
    """Position and height (cm) and yaw (deg) error at the estimate's pose times."""
    rot, pos = truth.at(estimate.t)
    err = np.linalg.norm(estimate.position - pos, axis=1) * 100.0
    yaw_true = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
    yaw = np.abs(np.degrees(_wrap(estimate.yaw() - yaw_true)))
    height = np.abs(estimate.position[:, 2] - pos[:, 2]) * 100.0
    return {
        "height_mean_cm": float(height.mean()),
        "height_max_cm": float(height.max()),
        "position_mean_cm": float(err.mean()),
        "position_p95_cm": float(np.percentile(err, 95)),
        "position_max_cm": float(err.max()),
        "position_final_cm": float(err[-1]),
        "yaw_mean_deg": float(yaw.mean()),
        "yaw_max_deg": float(yaw.max()),
        "yaw_final_deg": float(yaw[-1]),
    }


def _truth_rows(walk: Walk, truth: Truth) -> NDArray[np.int64]:
    """For each lidar sample of the walk, its row in lidar_truth (by stamp)."""
    assert truth.lidar is not None
    stamps = truth.lidar["stamp"]
    if len(stamps) == len(walk.lidar) and np.array_equal(stamps, walk.lidar.t):
        return np.arange(len(walk.lidar))
    rows = np.clip(np.searchsorted(stamps, walk.lidar.t), 0, len(stamps) - 1)
    before = np.clip(rows - 1, 0, len(stamps) - 1)
    closer = np.abs(stamps[before] - walk.lidar.t) < np.abs(stamps[rows] - walk.lidar.t)
    return np.where(closer, before, rows)


def noise_floor_points(walk: Walk, truth: Truth) -> F64:
    """The walk's OK, non-outlier rays placed with the true beam poses."""
    if truth.lidar is None:
        raise InputError(f"{truth.root}: no lidar_truth.npz, so no noise floor")
    rows = _truth_rows(walk, truth)
    keep = walk.lidar.ok & ~truth.lidar["outlier"][rows].astype(bool)
    rows = rows[keep]
    return truth.lidar["origin"][rows] + walk.lidar.range[keep, None] * truth.lidar["direction"][rows]


def _present(values: F64, at: F64, tol: float = 1e-6) -> NDArray[np.bool_]:
    """For each of ``at``: whether ``values`` holds a time within ``tol`` of it."""
    if len(values) == 0:
        return np.zeros(len(at), dtype=bool)
    v = np.sort(values)
    i = np.clip(np.searchsorted(v, at), 1, max(len(v) - 1, 1))
    return np.minimum(np.abs(v[i] - at), np.abs(v[i - 1] - at)) < tol


def outlier_stamps(walk: Walk, truth: Truth) -> F64:
    """Stamps of the rays the simulator made outliers (those with an OK status)."""
    if truth.lidar is None:
        return np.zeros(0)
    rows = _truth_rows(walk, truth)
    return walk.lidar.t[walk.lidar.ok & truth.lidar["outlier"][rows].astype(bool)]


def outliers_kept(result: ProcessResult, stamps: F64) -> dict[str, float]:
    """How many of the outlier rays at ``stamps`` still have a point in the map."""
    kept = _present(result.point_t, stamps)
    return {
        "outliers": len(stamps),
        "kept": int(kept.sum()),
        "fraction": float(kept.mean()) if len(kept) else 0.0,
    }


def path_coordinate(truth: Trajectory, t: F64) -> F64:
    """The distance walked on the true path (horizontal, m) up to each time ``t``."""
    xy = truth.position[:, :2]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    return np.interp(t, truth.t, arc)


def step_errors(detected: list[Step], true: list[Step], path: Trajectory) -> dict[str, Any]:
    """Precision, recall, height and position errors of detected steps against true ones."""
    walked = float(path_coordinate(path, np.array([path.t[-1]]))[0])
    a_det = path_coordinate(path, np.array([s.t for s in detected]))
    a_true = path_coordinate(path, np.array([s.t for s in true]))
    pairs = [
        (abs(a_det[i] - a_true[j]), i, j)
        for i, d in enumerate(detected)
        for j, s in enumerate(true)
        if d.direction == s.direction and abs(a_det[i] - a_true[j]) <= MATCH_M
    ]
    match: dict[int, int] = {}  # true -> detected
    used: set[int] = set()
    for _, i, j in sorted(pairs):
        if i not in used and j not in match:
            match[j] = i
            used.add(i)
    found = sorted(match)
    height_err = np.array([detected[match[j]].height_m - true[j].height_m for j in found])
    along = np.array([a_det[match[j]] - a_true[j] for j in found])
    edge = np.array(
        [np.hypot(detected[match[j]].x - true[j].x, detected[match[j]].y - true[j].y) for j in found]
    )
    false_alarms = len(detected) - len(found)
    nan = float("nan")
    return {
        "true": len(true),
        "detected": len(detected),
        "matched": len(found),
        "precision": len(found) / len(detected) if detected else nan,
        "recall": len(found) / len(true) if true else nan,
        "height_error_mean_mm": float(np.abs(height_err).mean() * 1000) if found else nan,
        "height_bias_mm": float(height_err.mean() * 1000) if found else nan,
        "along_path_error_mean_m": float(np.abs(along).mean()) if found else nan,
        "along_path_error_max_m": float(np.abs(along).max()) if found else nan,
        "edge_error_mean_m": float(edge.mean()) if found else nan,
        "smallest_found_m": float(min(true[j].height_m for j in found)) if found else nan,
        "missed_heights_m": sorted(s.height_m for j, s in enumerate(true) if j not in match),
        "false_alarms": false_alarms,
        "walked_m": walked,
        "false_alarms_per_100m": false_alarms / walked * 100.0 if walked > 0 else nan,
    }


def evaluate_result(
    result: ProcessResult, truth: Truth, walk: Walk | None = None
) -> tuple[dict[str, Any], F64]:
    """Every figure for ``result``; the per-point errors (m) beside them."""
    figures: dict[str, Any] = {"method": result.method}
    figures["map"], dist = map_errors(result.points, result.labels, truth)
    if truth.trajectory is not None:
        figures["trajectory"] = trajectory_errors(result.trajectory, truth.trajectory)
    if truth.steps is not None and truth.trajectory is not None:
        # a walk over flat floor is scored too: its false alarms are the figure
        walks = any(p.get("kind") == "walk" for p in truth.info.get("phases", []))
        if truth.steps or result.steps or walks:
            figures["steps"] = step_errors(result.steps, truth.steps, truth.trajectory)
    if walk is not None and truth.lidar is not None:
        floor = error_stats(distance(truth.plan, noise_floor_points(walk, truth), truth.boxes or None)[0])
        figures["noise_floor"] = floor
        figures["ratio_to_noise_floor"] = figures["map"]["all"]["mean_cm"] / floor["mean_cm"]
        stamps = outlier_stamps(walk, truth)
        figures["outliers_in_map"] = outliers_kept(result, stamps)
        inlier = ~_present(stamps, result.point_t)
        figures["map"]["all_but_outliers"] = error_stats(dist[inlier])
        figures["ratio_to_noise_floor_outliers_out"] = (
            figures["map"]["all_but_outliers"]["mean_cm"] / floor["mean_cm"]
        )
    return figures, dist
