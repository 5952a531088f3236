"""The files processing a walk writes (INTERFACE.md): map.ply, trajectory.tum,
steps.csv and report.json, the same whichever method made the result."""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slam.errors import InputError, ProcessingError
from slam.result import Label, ProcessResult, Step
from slam.trajectory import read_tum, write_tum
from slam.walk import Walk

# RGB per label: steps up red and down green as in the paper's figures; surfaces in
# colours that stay apart from those two.
LABEL_COLOURS: dict[Label, tuple[int, int, int]] = {
    Label.OTHER: (150, 150, 150),
    Label.FLOOR: (70, 110, 200),
    Label.WALL: (240, 160, 40),
    Label.CEILING: (150, 90, 200),
    Label.STEP_UP: (230, 20, 20),
    Label.STEP_DOWN: (20, 190, 40),
}
LABEL_NAMES = {label: label.name.lower() for label in Label}


def label_colours(labels: NDArray[np.int32]) -> NDArray[np.uint8]:
    """(N, 3) uint8 colours of the labels."""
    table = np.zeros((len(Label), 3), dtype=np.uint8)
    for label, rgb in LABEL_COLOURS.items():
        table[label] = rgb
    return table[np.asarray(labels, dtype=np.int64)]


def write_map_ply(path: Path, walk: Walk, result: ProcessResult) -> None:
    """Binary PLY: x y z (float64), t (float64 absolute s), label (int32), RGB (uint8)."""
    import open3d as o3d

    if len(result.points) == 0:
        raise ProcessingError(f"{walk.source or path}: the map is empty (no lidar sample with a range)")
    cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(np.ascontiguousarray(result.points, dtype=np.float64)))
    cloud.point["t"] = o3d.core.Tensor(walk.absolute(result.point_t).reshape(-1, 1))
    cloud.point["label"] = o3d.core.Tensor(np.asarray(result.labels, dtype=np.int32).reshape(-1, 1))
    cloud.point.colors = o3d.core.Tensor(label_colours(result.labels))
    if not o3d.t.io.write_point_cloud(str(path), cloud, write_ascii=False):
        raise OSError(f"{path}: Open3D could not write the point cloud")


def write_steps_csv(path: Path, walk: Walk, result: ProcessResult) -> None:
    with path.open("w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(["t", "x", "y", "z", "height_m", "direction"])
        for s in result.steps:
            t_abs = float(walk.absolute(np.array([s.t]))[0])
            out.writerow(
                [f"{t_abs:.6f}", f"{s.x:.4f}", f"{s.y:.4f}", f"{s.z:.4f}", f"{s.height_m:.4f}", s.direction]
            )


def label_counts(labels: NDArray[np.int32]) -> dict[str, int]:
    counts = np.bincount(np.asarray(labels, dtype=np.int64), minlength=len(Label))
    return {LABEL_NAMES[label]: int(counts[label]) for label in Label}


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def write_outputs(
    out_dir: str | Path,
    walk: Walk,
    result: ProcessResult,
    extra_report: dict[str, Any] | None = None,
    started: float | None = None,
) -> dict[str, Any]:
    """Write every output of ``result`` into ``out_dir`` and return the report.

    ``started`` is the ``time.perf_counter()`` at which the command began: the report's
    ``processing_s`` runs from it to the writing of report.json (else it is taken from
    ``extra_report``, or the write time alone)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_write = time.perf_counter()
    write_map_ply(out / "map.ply", walk, result)
    write_tum(out / "trajectory.tum", result.trajectory, walk.t0_ns)
    write_steps_csv(out / "steps.csv", walk, result)
    report: dict[str, Any] = {
        "method": result.method,
        "source": walk.source,
        "duration_s": walk.duration_s,
        "counts": {
            "imu_samples": len(walk.imu),
            "lidar_samples": len(walk.lidar),
            "lidar_ok": int(np.count_nonzero(walk.lidar.ok)),
            "points": len(result.points),
            "keyframes": len(result.trajectory),
            "steps": len(result.steps),
            "labels": label_counts(result.labels),
        },
        "repairs": [
            {"topic": r.topic, "kind": r.kind, "count": r.count, "detail": r.detail} for r in walk.repairs
        ],
        **result.report,
        **(extra_report or {}),
    }
    timings = {**result.report.get("timings_s", {}), **(extra_report or {}).get("timings_s", {})}
    timings["write"] = time.perf_counter() - t_write
    report["timings_s"] = timings
    now = time.perf_counter()
    if started is not None:
        report["processing_s"] = now - started
    report.setdefault("processing_s", timings["write"])
    (out / "report.json").write_text(json.dumps(_jsonable(report), indent=2) + "\n")
    return report


def read_steps_csv(path: str | Path, t0_ns: int = 0) -> list[Step]:
    """Steps from a steps.csv (or a simulator's steps_gt.csv), times relative to ``t0_ns``."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
        return [
            Step(
                float(r["t"]) - t0_ns * 1e-9,
                float(r["x"]),
                float(r["y"]),
                float(r["z"]),
                float(r["height_m"]),
                r["direction"].strip(),
            )
            for r in rows
        ]
    except FileNotFoundError:
        raise InputError(f"{path}: no such steps file") from None
    except (KeyError, ValueError) as exc:
        raise InputError(
            f"{path}: not a steps table with columns t,x,y,z,height_m,direction ({exc})"
        ) from None


def read_outputs(out_dir: str | Path, t0_ns: int | None = None) -> tuple[ProcessResult, dict[str, Any]]:
    """A processed walk read back from its folder (map.ply, trajectory.tum, steps.csv,
    report.json); times relative to ``t0_ns`` (default: the first trajectory stamp's
    whole second, as good as any origin when no walk is at hand)."""
    import open3d as o3d

    out = Path(out_dir)
    for name in ("map.ply", "trajectory.tum", "report.json"):
        if not (out / name).is_file():
            raise InputError(f"{out / name}: missing; is {out} the output folder of `hulidar process`?")
    report = json.loads((out / "report.json").read_text())
    if t0_ns is None:
        first = np.loadtxt(out / "trajectory.tum", max_rows=1, ndmin=2)
        t0_ns = int(np.floor(first[0, 0])) * 1_000_000_000 if first.size else 0
    cloud = o3d.t.io.read_point_cloud(str(out / "map.ply"))
    if "positions" not in cloud.point or "label" not in cloud.point or "t" not in cloud.point:
        raise InputError(f"{out / 'map.ply'}: a map needs x y z, t and label per point")
    points = cloud.point.positions.numpy().astype(np.float64)
    point_t = cloud.point["t"].numpy().reshape(-1).astype(np.float64) - t0_ns * 1e-9
    labels = cloud.point["label"].numpy().reshape(-1).astype(np.int32)
    trajectory = read_tum(out / "trajectory.tum", t0_ns)
    steps = read_steps_csv(out / "steps.csv", t0_ns) if (out / "steps.csv").is_file() else []
    result = ProcessResult(str(report.get("method", "")), trajectory, points, point_t, labels, steps, report)
    return result, report
