"""`hulidar info BAG`: what a recording holds, and what had to be repaired to read it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click
import numpy as np
from scipy.spatial.transform import Rotation

from slam.bag import bag_topics
from slam.config import load_config
from slam.io import load_walk, resolve
from slam.repair import find_gaps
from slam.stationary import stationary_intervals
from slam.walk import F64, RangeStatus, Walk


def _rate(t: F64) -> float:
    """The nominal rate, from the median interval (gaps and jitter do not move it)."""
    if len(t) < 2:
        return 0.0
    dt = float(np.median(np.diff(t)))
    return 1.0 / dt if dt > 0 else 0.0


def summarize(path: Path, config_file: Path | None) -> dict[str, Any]:
    """Everything `info` shows, as plain data (the --json output)."""
    config = load_config(config_file)
    kind, target = resolve(path)
    walk = load_walk(path, config)
    topics = config.topics
    streams: dict[str, F64] = {topics.imu: walk.imu.t, topics.lidar: walk.lidar.t}
    if walk.mag is not None:
        streams[topics.mag] = walk.mag.t
    if walk.pressure is not None:
        streams[topics.pressure] = walk.pressure.t
    if kind == "csv":
        names = {
            topics.imu: "imu.csv",
            topics.lidar: "lidar.csv",
            topics.mag: "mag.csv",
            topics.pressure: "pressure.csv",
        }
        listing = [(names[name], "csv", len(t)) for name, t in streams.items()]
        streams = {names[name]: t for name, t in streams.items()}
    else:
        listing = bag_topics(target)
    if kind == "rosbag2":
        kind += ", mcap" if any(target.glob("*.mcap")) else ", sqlite3"
    return {
        "path": str(path),
        "kind": kind,
        "t0_ns": walk.t0_ns,
        "duration_s": walk.duration_s,
        "topics": [
            {
                "name": name,
                "type": msgtype,
                "count": count,
                "rate_hz": _rate(streams[name]) if name in streams else None,
            }
            for name, msgtype, count in listing
        ],
        "gaps": {name: _gaps(t) for name, t in streams.items()},
        "stationary": _stationary(
            walk, config.smoother.stationary_gyro_rad_s, config.smoother.stationary_min_s
        ),
        "range_status": {s.name.lower(): int(np.count_nonzero(walk.lidar.status == s)) for s in RangeStatus},
        "repairs": [
            {"topic": r.topic, "kind": r.kind, "count": r.count, "detail": r.detail} for r in walk.repairs
        ],
        "calibration": _calibration(walk),
    }


def _gaps(t: F64) -> dict[str, Any]:
    starts, lengths = find_gaps(t)
    i = int(np.argmax(lengths)) if len(lengths) else -1
    return {
        "count": len(starts),
        "longest_s": float(lengths[i]) if i >= 0 else 0.0,
        "at_s": float(starts[i]) if i >= 0 else None,
    }


def _stationary(walk: Walk, gyro: float, min_s: float) -> dict[str, Any]:
    periods = stationary_intervals(walk.imu, gyro_thresh_rad_s=gyro, min_duration_s=min_s)
    return {
        "count": len(periods),
        "total_s": float(sum(b - a for a, b in periods)),
        "periods": [[a, b] for a, b in periods],
    }


def _calibration(walk: Walk) -> dict[str, Any]:
    cal = walk.calibration
    return {
        "source": cal.source,
        "imu_frame": cal.imu_frame,
        "lidar_frame": cal.lidar_frame,
        "lidar_xyz": [float(v) for v in cal.lidar_translation],
        "lidar_rpy_deg": [
            float(v) for v in Rotation.from_quat(cal.lidar_quaternion).as_euler("xyz", degrees=True)
        ],
        "min_range": cal.min_range,
        "max_range": cal.max_range,
        "field_of_view": cal.field_of_view,
    }


def render(info: dict[str, Any]) -> str:
    """The readable table."""
    lines = [
        f"{info['path']}  ({info['kind']})",
        f"duration {info['duration_s']:.3f} s from t0 = {info['t0_ns'] / 1e9:.9f} s",
        "",
    ]
    rows = [("topic", "type", "count", "rate Hz")] + [
        (t["name"], t["type"], str(t["count"]), "-" if t["rate_hz"] is None else f"{t['rate_hz']:.1f}")
        for t in info["topics"]
    ]
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    for r in rows:
        lines.append(f"{r[0]:<{widths[0]}}  {r[1]:<{widths[1]}}  {r[2]:>{widths[2]}}  {r[3]:>{widths[3]}}")
    lines.append("")
    gaps = [
        f"{name}: {g['count']}, longest {g['longest_s']:.3f} s at t={g['at_s']:.3f} s"
        for name, g in info["gaps"].items()
        if g["count"]
    ]
    lines.append("gaps: " + ("; ".join(gaps) if gaps else "none"))
    st = info["stationary"]
    shown = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in st["periods"][:6])
    more = f", ... ({st['count'] - 6} more)" if st["count"] > 6 else ""
    lines.append(
        f"stationary: {st['count']} period(s), {st['total_s']:.2f} s in all"
        + (f": {shown}{more}" if shown else "")
    )
    counts = info["range_status"]
    total = max(1, sum(counts.values()))
    lines.append(
        "ranges: "
        + ", ".join(f"{k.replace('_', ' ')} {v} ({100 * v / total:.1f} %)" for k, v in counts.items())
    )
    repairs = info["repairs"]
    lines.append("repairs: " + ("none" if not repairs else f"{len(repairs)}"))
    for r in repairs:
        lines.append(
            f"  {r['topic']}: {r['kind']} x{r['count']}" + (f" ({r['detail']})" if r["detail"] else "")
        )
    cal = info["calibration"]
    xyz = ", ".join(f"{v:.3f}" for v in cal["lidar_xyz"])
    rpy = ", ".join(f"{v:.1f}" for v in cal["lidar_rpy_deg"])
    lines.append(
        f"calibration ({cal['source']}): {cal['lidar_frame']} in {cal['imu_frame']}"
        f" at ({xyz}) m, rpy ({rpy}) deg;"
        f" range {cal['min_range']:.3g}-{cal['max_range']:.3g} m, fov {cal['field_of_view'] * 1e3:.1f} mrad"
    )
    return "\n".join(lines)


@click.command("info")
@click.argument("bag", type=click.Path(path_type=Path))
@click.option(
    "--config", "config_file", type=click.Path(path_type=Path), help="config YAML laid over the defaults"
)
@click.option("--json", "as_json", is_flag=True, help="print machine-readable JSON instead of the table")
def command(bag: Path, config_file: Path | None, as_json: bool) -> None:
    """Show what the recording BAG holds: topics, counts, rates, duration, gaps,
    stationary periods, range statuses, repairs and the calibration used.

    BAG is a rosbag2 directory (sqlite3 or mcap), a ROS 1 .bag, a .mcap file or a CSV
    folder (docs/csv_format.md)."""
    info = summarize(bag, config_file)
    click.echo(json.dumps(info, indent=2) if as_json else render(info))
