"""The online estimator's floors over a stretch of a walk: which floor holds the head, how
level each one is, where it reaches, and the head's height error against the truth.

    .venv/bin/python tools/online_floor_trace.py WALK_FOLDER --start 28 --end 34
        [--every 0.5] [--cpu 1]

WALK_FOLDER is a `hulidar simulate` output (its walk/ and gt.tum). The walk is replayed
through the live session as fast as possible; every ``--every`` s of sample time within
[start, end] one line: the newest keyframe's time, its height and its height error
against the truth (cm), the floor under the head (the track its head-height prior is
tied to), and each floor (level or ramp) the beam met in the last 2 s as
``ident:tilt_x/tilt_y deg n<support> x<extent> z<height under the head>``, with ``L``
once its level prior is in and ``H`` while held level from its start. At the end, how
often the floor under the head changed within the stretch.

Why: the step watch's anchor is the window's estimate, and its false warnings on the
walks came where this shows the estimate's floors wrong: the first floor tilted 0.2 deg
over 30 m (walk_steps seed 2, the head 6 cm high), a floor beyond a step down taken for
the tread before it (seed 5), two floors 2 cm apart under the head in turn on a loop's
return (walk_flat_100m seed 3).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np


def _tilt_deg(model: np.ndarray) -> tuple[float, float]:
    """The floor's rise along x and along y, in degrees."""
    return (
        float(np.degrees(np.arctan2(-model[0], model[2]))),
        float(np.degrees(np.arctan2(-model[1], model[2]))),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--start", type=float, required=True)
    parser.add_argument("--end", type=float, required=True)
    parser.add_argument("--every", type=float, default=0.5)
    parser.add_argument("--cpu", type=int, default=None)
    args = parser.parse_args()
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from gtsam.symbol_shorthand import X

    from slam.config import load_config
    from slam.evaluate import load_truth
    from slam.io import load_walk
    from slam.online.planes import LEVEL_NORMAL_Z
    from slam.online.session import LiveSession
    from slam.online.sources import ReplaySource

    config = load_config()
    walk = load_walk(args.folder / "walk", config)
    truth = load_truth(args.folder, walk.t0_ns).trajectory
    session = LiveSession(ReplaySource(walk, None), config)
    est = session.estimator
    state = {"next": args.start, "under": [], "t": 0.0}

    def trace(_wall_s: float) -> None:
        if est._k < 0 or not est.estimate.exists(X(est._k)):
            return
        t = float(est._t_key)
        if not args.start <= t <= args.end or t < state["next"]:
            return
        state["next"] = t + args.every
        head = est.estimate.atPose3(X(est._k)).translation()
        error = (
            ""
            if truth is None
            else f" err {100 * (head[2] - np.interp(t, truth.t, truth.position[:, 2])):+5.1f}"
        )
        under = est._floor_under(head[:2])
        state["under"].append(-1 if under is None else under.ident)
        floors = []
        for tr in est.planes.tracks:
            if (
                not tr.active
                or not (tr.level or tr.ramp)
                or tr.last_seen < t - 2.0
                or abs(tr.model[2]) < LEVEL_NORMAL_Z
            ):
                continue
            ax, ay = _tilt_deg(tr.model)
            z = -(tr.model[3] + tr.model[:2] @ head[:2]) / tr.model[2]
            flags = "L" * tr.leveled + "H" * (tr.key in est._treads) + "R" * tr.ramp
            reach = f"x{tr.lo[0]:.1f}..{tr.hi[0]:.1f}"
            floors.append(f"{tr.ident}:{ax:+.2f}/{ay:+.2f} n{tr.support} {flags} {reach} z{z:.3f}")
        print(
            f"{t:7.2f} head {head[2]:+.3f}{error} under {'-' if under is None else under.ident} | "
            + " ; ".join(floors),
            flush=True,
        )

    est.on_update = trace
    session.run()
    under = np.array(state["under"])
    if len(under) > 1:
        changes = int(np.count_nonzero(np.diff(under)))
        print(f"floor under the head changed {changes} times in {len(under)} lines")


if __name__ == "__main__":
    main()
