"""Which factors pull the online window's newest state, and how hard, at chosen times.

    .venv/bin/python tools/online_window_shares.py WALK_FOLDER --times 6,8,10
        [--set online.lag_s=1.0 ...] [--cpu 1]

WALK_FOLDER is a `hulidar simulate` output (its walk/ and gt.tum). The walk is replayed
through the live session; at each time the smoother's factors are linearised where iSAM2
holds them (its linearisation point, with its delta on top) and grouped by kind (IMU, bias
walk, rays, gait, head height, gyro, plane priors, pivots, priors, the marginal left by
the keys that left the window). Printed per group: its cost at the estimate and its pull
on the newest keyframe's velocity and position, H^-1 (g_i - H_i delta): how far they would
move, to first order, without that group (the pulls sum to zero at iSAM2's solution).

The marginal's LinearContainerFactor has no linearisation point of its own (GTSAM's
ISAM2::marginalizeLeaves), so its keys are never relinearised again; it must be read at
the smoother's own point, as here, not at the estimate.
"""

from __future__ import annotations

import argparse
import os
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml


def config_overrides(items: list[str]) -> dict:
    """``section.key=value`` items (values in YAML) as load_config's overrides."""
    out: dict = {}
    for item in items:
        key, value = item.split("=", 1)
        section, name = key.split(".")
        out.setdefault(section, {})[name] = yaml.safe_load(value)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--times", required=True, help="comma-separated sample times, s")
    parser.add_argument("--set", action="append", default=[], help="section.key=value")
    parser.add_argument("--cpu", type=int, default=1)
    args = parser.parse_args()
    os.sched_setaffinity(0, {args.cpu})
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import gtsam

    from slam.config import load_config
    from slam.evaluate import load_truth
    from slam.io import load_walk
    from slam.online.estimator import OnlineEstimator
    from slam.online.session import LiveSession
    from slam.online.sources import ReplaySource

    def letters(factor: gtsam.NonlinearFactor) -> str:
        return "".join(sorted({chr(gtsam.Symbol(k).chr()) for k in factor.keys()}))  # noqa: SIM118 (a KeyVector)

    def kind(factor: gtsam.NonlinearFactor) -> str:
        name, keys = type(factor).__name__, letters(factor)
        if name == "ImuFactor":
            return "imu"
        if name.startswith("BetweenFactorConstantBias"):
            return "bias walk"
        if name.startswith("ReferenceFrameFactor"):
            return "pivot"
        if name.startswith("Prior"):
            return f"prior {keys}"
        if name != "LinearContainerFactor":
            return f"{name} {keys}"
        return {
            "elx": "head height",
            "lx": "rays",
            "l": "plane priors",
            "svx": "gait",
            "vx": "held gait",
        }.get(keys, "gyro" if set(keys) <= {"g", "x"} else f"linear {keys}")

    config = load_config()
    walk = load_walk(args.folder / "walk", config)
    truth = load_truth(args.folder, walk.t0_ns)
    session = LiveSession(ReplaySource(walk, None), load_config(overrides=config_overrides(args.set) or None))
    times = sorted(float(t) for t in args.times.split(","))
    kinds: dict[int, tuple[str, tuple[int, ...]]] = {}  # factor slot -> (kind, keys) as added

    def report(est: OnlineEstimator) -> None:
        smoother = est._smoother
        theta, delta = smoother.getLinearizationPoint(), smoother.getDelta()
        zero = theta.zeroVectors()
        offset, n = {}, 0
        for key in theta.keys():  # noqa: SIM118 (a KeyVector)
            offset[key], n = n, n + zero.at(key).shape[0]
        d = np.zeros(n)
        for key, o in offset.items():
            d[o : o + zero.at(key).shape[0]] = delta.at(key)
        groups: dict[str, list] = defaultdict(lambda: [np.zeros((n, n)), np.zeros(n), 0.0])
        factors = smoother.getFactors()
        for i in range(factors.size()):
            f = factors.at(i)
            if f is None:
                continue
            name, keys = kinds.get(i, ("marginal", ()))
            name = name if tuple(f.keys()) == keys else "marginal"
            aug = f.linearize(theta).augmentedInformation()
            idx = np.concatenate([np.arange(offset[k], offset[k] + zero.at(k).shape[0]) for k in f.keys()])  # noqa: SIM118
            g = groups[name]
            g[0][np.ix_(idx, idx)] += aug[:-1, :-1]
            g[1][idx] += aug[:-1, -1]
            g[2] += 0.5 * aug[-1, -1]
        H_inv = np.linalg.pinv(sum(g[0] for g in groups.values()))
        k = est._k
        v_at, x_at = offset[int(gtsam.symbol("v", k))], offset[int(gtsam.symbol("x", k))] + 3
        pose = est.estimate.atPose3(gtsam.symbol("x", k))
        _, true_p = truth.trajectory.at(np.array([est._t_key - 0.02, est._t_key, est._t_key + 0.02]))
        v = est.estimate.atVector(gtsam.symbol("v", k))
        print(
            f"t={est._t_key:.2f} v {np.round(v, 2)} (true {np.round((true_p[2] - true_p[0]) / 0.04, 2)})"
            f" position error {np.round(pose.translation() - true_p[1], 2)} m"
        )
        pivot, calibration = gtsam.symbol("p", 0), gtsam.symbol("g", 0)
        if est.estimate.exists(pivot):
            print(f"   pivot in the IMU frame {np.round(est.estimate.atPoint3(pivot), 3)} m")
        if est.estimate.exists(calibration):
            print(f"   gyro calibration {np.round(est.estimate.atVector(calibration) * 1e3, 2)} e-3")
        for name, (H, g, cost) in sorted(groups.items()):
            pull = H_inv @ (g - H @ d)
            cost_now = cost - g @ d + 0.5 * d @ H @ d
            dv, dp = pull[v_at : v_at + 3], pose.rotation().rotate(pull[x_at : x_at + 3])
            print(f"   {name:14s} cost {cost_now:9.2f}  pull v {np.round(dv, 3)}  position {np.round(dp, 3)}")

    class Tagging(OnlineEstimator):
        def _update(self, graph, values, stamps):  # type: ignore[no-untyped-def]
            added = [kind(graph.at(i)) for i in range(graph.size())]
            super()._update(graph, values, stamps)
            held = self._smoother.getFactors()
            for i, name in zip(self._smoother.getISAM2Result().getNewFactorsIndices(), added, strict=False):
                kinds[int(i)] = (name, tuple(held.at(int(i)).keys()))
            if times and self._t_key >= times[0]:
                times.pop(0)
                report(self)
                session.stop_requested = not times

    session.estimator.__class__ = Tagging
    session.run()


if __name__ == "__main__":
    main()
