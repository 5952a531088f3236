"""CARMEN laser scans with corrected poses -> a floor plan (INTERFACE.md JSON) of the building.

    .venv/bin/python tools/plan_from_carmen.py [--data DIR] [--log intel|aces]
        [--out configs/plans/intel_lab.json] [--plot PNG]

Every return becomes a world point (slam.datasets.carmen); the points are counted in
0.1 m cells and the cells hit at least --min-hits times (walls, not people walking by)
become wall segments (slam.wall_lines); the floor is the points' bounding rectangle at
z = 0 under a 2.6 m ceiling, the start the first scan's pose. The logs are research data
from Radish (Intel Research Lab: D. Haehnel; ACES: P. Beeson): attribute them.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from slam.datasets import carmen
from slam.floorplan import FloorPlan, FloorRegion, save_floorplan
from slam.wall_lines import LineSettings, wall_segments

CELL_M = 0.1
CEILING_M = 2.6


def occupied_cells(points: np.ndarray, min_hits: int) -> np.ndarray:
    """Centres (M, 2) of the CELL_M cells hit at least ``min_hits`` times."""
    lo = points.min(axis=0)
    ij = np.floor((points - lo) / CELL_M).astype(np.int64)
    cells, hits = np.unique(ij, axis=0, return_counts=True)
    return lo + (cells[hits >= min_hits] + 0.5) * CELL_M


def plan_from_scans(scans: carmen.Scans, min_hits: int) -> FloorPlan:
    cells = occupied_cells(scans.points(), min_hits)
    walls = wall_segments(cells, LineSettings(max_gap_m=0.6, min_points=8, min_length_m=0.6))
    lo, hi = cells.min(axis=0) - 0.5, cells.max(axis=0) + 0.5
    floor = FloorRegion(
        0.0, np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]).round(2)
    )
    x, y, theta = (float(v) for v in scans.pose[0])
    return FloorPlan(
        walls.round(3), [floor], CEILING_M, (round(x, 3), round(y, 3), round(np.degrees(theta), 2))
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="the real-data folder (default: HULIDAR_DATA)")
    parser.add_argument("--log", default="intel", help="intel or aces (<log>-corrected.log.gz)")
    parser.add_argument("--min-hits", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("configs/plans/intel_lab.json"))
    parser.add_argument("--plot", type=Path, help="draw the plan over the laser points")
    args = parser.parse_args()
    scans = carmen.read_scans(args.log, args.data)
    plan = plan_from_scans(scans, args.min_hits)
    save_floorplan(plan, args.out)
    length = np.hypot(*(plan.walls[:, 1] - plan.walls[:, 0]).T).sum()
    print(f"wrote {args.out}: {len(scans.t)} scans, {len(plan.walls)} wall segments, {length:.1f} m of wall")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        pts = scans.points()
        fig, ax = plt.subplots(figsize=(10, 10))
        ax.plot(pts[::5, 0], pts[::5, 1], ".", ms=0.5, color="0.6")
        for w in plan.walls:
            ax.plot(w[:, 0], w[:, 1], "r-", lw=1.2)
        ax.plot(scans.pose[:, 0], scans.pose[:, 1], "b-", lw=0.5)
        ax.set_aspect("equal")
        fig.savefig(args.plot, dpi=90)


if __name__ == "__main__":
    main()
