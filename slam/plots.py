"""PNG figures of a processed walk (matplotlib, Agg): the map seen from above over the
floor plan (the paper's Figs 8-10), a 3-D view (Fig 11) and the floor profile along
the path with the steps marked (Figs 15-16)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from slam.mapper import FLOOR_LABELS
from slam.outputs import LABEL_COLOURS, LABEL_NAMES
from slam.result import Label, ProcessResult

if TYPE_CHECKING:
    from slam.floorplan import FloorPlan

_MAX_POINTS = 60_000  # drawn; larger maps are thinned evenly


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _thin(n: int) -> NDArray[np.int64]:
    return np.arange(n) if n <= _MAX_POINTS else np.linspace(0, n - 1, _MAX_POINTS).astype(np.int64)


def _extent(points: NDArray, plan: FloorPlan | None) -> tuple[NDArray, NDArray]:
    """Axis limits (lo, hi) for the view: the plan with a margin, else the bulk of the
    points, so that a few far outliers do not shrink the map to a dot."""
    if plan is not None and len(plan.walls):
        xy = plan.walls.reshape(-1, 2)
        z = [min(f.z for f in plan.floors), plan.ceiling_z]
        lo, hi = np.array([*xy.min(axis=0), z[0]]), np.array([*xy.max(axis=0), z[1]])
    elif len(points):
        lo, hi = np.percentile(points, 0.5, axis=0), np.percentile(points, 99.5, axis=0)
    else:
        lo, hi = -np.ones(3), np.ones(3)
    margin = 0.05 * np.max(hi - lo) + 0.2
    return lo - margin, hi + margin


def _rgb(label: Label) -> tuple[float, float, float]:
    r, g, b = LABEL_COLOURS[label]
    return (r / 255, g / 255, b / 255)


def _scatter_labels(ax, points: NDArray, labels: NDArray, dims: tuple[int, ...], size: float) -> None:
    # steps last, so the few red and green points stay on top
    for label in (Label.OTHER, Label.CEILING, Label.FLOOR, Label.WALL, Label.STEP_UP, Label.STEP_DOWN):
        sel = labels == label
        if sel.any():
            coords = [points[sel, d] for d in dims]
            ax.scatter(
                *coords, s=size, color=_rgb(label), label=f"{LABEL_NAMES[label]} ({sel.sum()})", linewidths=0
            )


def top_view(
    path: str | Path,
    result: ProcessResult,
    plan: FloorPlan | None = None,
    title: str = "",
    values: NDArray[np.float64] | None = None,
    values_label: str = "",
) -> Path:
    """The map from above: points by label (or coloured by ``values``, e.g. their error),
    the trajectory, and the plan's walls over it."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 8), dpi=110)
    keep = _thin(len(result.points))
    pts = result.points[keep]
    if values is not None:
        top = float(np.percentile(values, 98)) if len(values) else 1.0  # a few outliers would wash it out
        sc = ax.scatter(
            pts[:, 0], pts[:, 1], c=values[keep], s=2, cmap="viridis", vmin=0.0, vmax=top, linewidths=0
        )
        fig.colorbar(sc, ax=ax, shrink=0.7, label=values_label, extend="max")
    else:
        _scatter_labels(ax, pts, result.labels[keep], (0, 1), 2)
    if plan is not None and len(plan.walls):
        for (x1, y1), (x2, y2) in plan.walls:
            ax.plot([x1, x2], [y1, y2], color="black", lw=1.2)
        ax.plot([], [], color="black", lw=1.2, label="floor plan")
    pos = result.trajectory.position
    ax.plot(pos[:, 0], pos[:, 1], color="crimson", lw=1.0, label="trajectory")
    ax.plot(pos[:1, 0], pos[:1, 1], "k^", ms=3, label="start")
    lo, hi = _extent(result.points, plan)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8, markerscale=4)
    ax.set_title(title or f"map, top view ({result.method})")
    return _save(fig, plt, path)


def view_3d(path: str | Path, result: ProcessResult, title: str = "", plan: FloorPlan | None = None) -> Path:
    """The labelled map in 3-D, seen from above and to the side (points beyond the plan,
    or beyond the bulk of the map, left out)."""
    plt = _pyplot()
    fig = plt.figure(figsize=(9, 7), dpi=110)
    ax = fig.add_subplot(projection="3d")
    lo, hi = _extent(result.points, plan)
    inside = np.flatnonzero(np.all((result.points >= lo) & (result.points <= hi), axis=1))
    keep = inside[_thin(len(inside))]
    _scatter_labels(ax, result.points[keep], result.labels[keep], (0, 1, 2), 1.5)
    pos = result.trajectory.position
    ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], color="crimson", lw=1.0, label="trajectory")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=35, azim=-60)
    ax.legend(loc="upper left", fontsize=8, markerscale=4)
    ax.set_title(title or f"map, 3-D ({result.method})")
    return _save(fig, plt, path)


def floor_profile(path: str | Path, result: ProcessResult, window_s: float = 0.5, title: str = "") -> Path:
    """Floor height under the beam against time, its sliding-window mean, and the steps
    (up red, down green)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(11, 4.5), dpi=110)
    floor = np.isin(result.labels, FLOOR_LABELS)
    order = np.argsort(result.point_t[floor], kind="stable")
    t = result.point_t[floor][order]
    z = result.points[floor, 2][order]
    if len(t):
        ax.plot(t, z, ".", ms=1.5, color="0.6", label="floor under the beam")
        cs = np.concatenate([[0.0], np.cumsum(z)])
        lo = np.searchsorted(t, t - 0.5 * window_s)
        hi = np.searchsorted(t, t + 0.5 * window_s, side="right")
        ax.plot(
            t, (cs[hi] - cs[lo]) / np.maximum(hi - lo, 1), color="black", lw=1.0, label=f"{window_s:g} s mean"
        )
    for step in result.steps:
        colour = _rgb(Label.STEP_UP if step.direction == "up" else Label.STEP_DOWN)
        ax.axvline(step.t, color=colour, lw=1.2, alpha=0.8)
        ax.annotate(f"{step.height_m * 100:.1f} cm", (step.t, step.z), color=colour, fontsize=7, rotation=90)
    ax.plot([], [], color=_rgb(Label.STEP_UP), label="step up")
    ax.plot([], [], color=_rgb(Label.STEP_DOWN), label="step down")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("floor height z (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8, markerscale=4)
    ax.set_title(title or f"floor profile and steps ({result.method})")
    return _save(fig, plt, path)


def _save(fig, plt, path: str | Path) -> Path:
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
