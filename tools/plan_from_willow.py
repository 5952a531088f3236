"""The Willow Garage occupancy grid -> a floor plan (INTERFACE.md JSON) of an office crop.

    .venv/bin/python tools/plan_from_willow.py [--data DIR] [--crop X0 Y0 X1 Y1]
        [--out configs/plans/willow_office.json] [--plot PNG]

The occupied cells of the crop (grey level below 150) become points, the points wall
segments (slam.wall_lines: sequential Hough lines, split at gaps, squared to the
building's axes); the floor is the crop's rectangle at z = 0 under a 2.6 m ceiling, and
the start the free cell farthest from anything not free (the middle of a room). The map
is BSD (turtlebot_apps, Willow Garage, 2010): the plan is derived data of it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.ndimage import distance_transform_edt

from slam.datasets import willow
from slam.floorplan import FloorPlan, FloorRegion, save_floorplan
from slam.wall_lines import LineSettings, dominant_direction, wall_segments

DEFAULT_CROP = (18.0, 11.0, 42.0, 30.5)  # m: offices and a corridor in the south-west wing
CEILING_M = 2.6


def plan_from_grid(grid: willow.OccupancyGrid, crop: tuple[float, float, float, float]) -> FloorPlan:
    x0, y0, x1, y1 = crop
    pts = grid.centres(grid.occupied())
    inside = (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)
    walls = wall_segments(pts[inside], LineSettings(max_gap_m=0.8, min_points=6, min_length_m=0.5))
    free = grid.free()
    clearance = distance_transform_edt(free) * grid.resolution
    centres = grid.centres(np.ones_like(free))
    in_crop = (centres[:, 0] > x0 + 1) & (centres[:, 0] < x1 - 1) & (centres[:, 1] > y0 + 1)
    in_crop &= centres[:, 1] < y1 - 1
    best = int(np.argmax(np.where(in_crop, clearance.ravel(), -1.0)))
    sx, sy = centres[best]
    yaw = np.degrees(dominant_direction(walls))
    floor = FloorRegion(0.0, np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
    return FloorPlan(
        walls.round(3), [floor], CEILING_M, (round(float(sx), 2), round(float(sy), 2), round(float(yaw), 2))
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="the real-data folder (default: HULIDAR_DATA)")
    parser.add_argument("--crop", type=float, nargs=4, default=DEFAULT_CROP, metavar=("X0", "Y0", "X1", "Y1"))
    parser.add_argument("--out", type=Path, default=Path("configs/plans/willow_office.json"))
    parser.add_argument("--plot", type=Path, help="draw the plan over the occupied cells")
    args = parser.parse_args()
    grid = willow.read_map(args.data)
    plan = plan_from_grid(grid, tuple(args.crop))
    save_floorplan(plan, args.out)
    length = np.hypot(*(plan.walls[:, 1] - plan.walls[:, 0]).T).sum()
    print(f"wrote {args.out}: {len(plan.walls)} wall segments, {length:.1f} m of wall; start {plan.start}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        pts = grid.centres(grid.occupied())
        fig, ax = plt.subplots(figsize=(9, 9))
        ax.plot(pts[:, 0], pts[:, 1], ",", color="0.5")
        for w in plan.walls:
            ax.plot(w[:, 0], w[:, 1], "r-", lw=1.5)
        ax.plot(*plan.start[:2], "b*", ms=12)
        x0, y0, x1, y1 = args.crop
        ax.set_xlim(x0 - 1, x1 + 1)
        ax.set_ylim(y0 - 1, y1 + 1)
        ax.set_aspect("equal")
        fig.savefig(args.plot, dpi=90)


if __name__ == "__main__":
    main()
