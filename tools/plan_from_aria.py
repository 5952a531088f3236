"""A floor plan around the Aria sample's walk: the room as a rectangle from its points.

    .venv/bin/python tools/plan_from_aria.py [--data DIR] [--out configs/plans/aria_room.json]

The room's walls are taken square to its dominant direction (the turn that makes the
points' x and y histograms sharpest), at the 2nd and 98th percentiles of the points
between knee and head height; the floor is the densest level of the lowest points and
becomes z = 0; the plan's start is the replayed helmet's first pose (slam.sim.replay,
with the scenario's ``pitch_down_deg``), so the replay lands in the room unturned. Prints
the IMU height over the floor for the scenario's ``imu_height_m``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from slam.datasets import aria
from slam.floorplan import FloorPlan, FloorRegion, save_floorplan
from slam.sim.replay import load_recording
from slam.sim.scenario import ReplayPhase

BIN_M = 0.05
MARGIN_M = 0.5  # the walk keeps at least this far from every wall


def floor_level(z: np.ndarray) -> float:
    """The densest 2 cm level among the lowest third of the points."""
    low = z[z <= np.percentile(z, 30)]
    hist, edges = np.histogram(low, bins=np.arange(low.min(), low.max() + 0.02, 0.02))
    k = int(np.argmax(hist))
    return float((edges[k] + edges[k + 1]) / 2)


def dominant_turn(xy: np.ndarray) -> float:
    """The turn (rad, 0..90 deg) that lines the points up best with the axes."""
    angles = np.radians(np.arange(0.0, 90.0, 0.5))
    best, score = 0.0, -1.0
    for a in angles:  # 180 turns of a few 10^4 points: vectorised inside
        c, s = np.cos(a), np.sin(a)
        u = xy @ np.array([[c, -s], [s, c]])
        total = 0.0
        for k in range(2):
            h = np.bincount(np.floor((u[:, k] - u[:, k].min()) / BIN_M).astype(int))
            total += float(np.sum(h.astype(np.float64) ** 2))
        if total > score:
            best, score = float(a), total
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="the real-data folder (default: HULIDAR_DATA)")
    parser.add_argument("--out", type=Path, default=Path("configs/plans/aria_room.json"))
    parser.add_argument("--pitch-down-deg", type=float, default=12.0, help="as in the scenario's replay")
    args = parser.parse_args()

    points = aria.read_points(args.data).xyz
    head = aria.head_trajectory(args.data)
    floor = floor_level(points[:, 2])
    band = points[(points[:, 2] > floor + 0.3) & (points[:, 2] < floor + 2.0), :2]
    turn = dominant_turn(band)
    c, s = np.cos(turn), np.sin(turn)
    rot = np.array([[c, -s], [s, c]])  # room axes -> world
    u, path = band @ rot, head.position[:, :2] @ rot
    lo = np.minimum(np.percentile(u, 2, axis=0), path.min(axis=0) - MARGIN_M)
    hi = np.maximum(np.percentile(u, 98, axis=0), path.max(axis=0) + MARGIN_M)
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]) @ rot.T
    walls = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1).round(3)
    ceiling = float(np.percentile(points[:, 2], 98) - floor)
    first = load_recording(ReplayPhase(data=args.data, pitch_down_deg=args.pitch_down_deg))
    start, yaw = first.position[0], float(np.degrees(first.angles[0, 0]))
    plan = FloorPlan(
        walls,
        [FloorRegion(0.0, corners.round(3))],
        round(ceiling, 2),
        (round(float(start[0]), 3), round(float(start[1]), 3), round(yaw, 2)),
    )
    save_floorplan(plan, args.out)
    size = hi - lo
    print(f"wrote {args.out}: room {size[0]:.2f} x {size[1]:.2f} m turned {np.degrees(turn):.1f} deg, ")
    print(f"ceiling {ceiling:.2f} m; floor at z = {floor:.3f} m in the recording's frame")
    print(f"imu_height_m: {start[2] - floor:.3f}")


if __name__ == "__main__":
    main()
