"""A real head's walk against the simulator's synthetic walk (docs/scenarios.md).

    .venv/bin/python tools/compare_head_motion.py [--data DIR]

Prints slam.sim.head_stats for the Aria glasses' walk (0.5-8.5 s of the recording, the
walking part), for its replay in the simulator (walk_aria), and for the synthetic walk
at its default pace and at the real walk's pace (a 15 s straight leg of walk_flat_100m).
"""

from __future__ import annotations

import argparse

from slam.datasets import aria, data_dir
from slam.sim.head_stats import HeadStats, head_stats
from slam.sim.run import simulate
from slam.sim.scenario import Scenario, load_scenario


def _at_pace(base: Scenario, speed: float) -> Scenario:
    walk = base.motion.phases[0].model_copy(update={"speed_m_s": speed})
    return base.model_copy(update={"motion": base.motion.model_copy(update={"phases": [walk]})})


def _row(name: str, s: HeadStats) -> str:
    g = ", ".join(f"{v:.2f}" for v in s.gait_rms_deg)
    y = ", ".join(f"{v:.1f}" for v in s.yaw_rate_rms_deg_s)
    return (
        f"{name:28s} {s.speed_m_s:5.2f} {s.step_hz:5.2f} {100 * s.bob_pp_m:5.1f} {s.pitch_range_deg:6.1f} "
        f"{s.roll_range_deg:6.1f} {s.yaw_vs_travel_rms_deg:6.1f} {g:>17s} {y:>15s}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="the real-data folder (default: HULIDAR_DATA)")
    args = parser.parse_args()
    folder = data_dir(args.data)
    rows = [("Aria glasses (real)", head_stats(aria.head_trajectory(folder), 0.5, 8.5))]
    rows.append(
        (
            "walk_aria (replayed)",
            head_stats(simulate(load_scenario("walk_aria"), ideal=True).truth, 2.0, 10.0),
        )
    )
    base = load_scenario("walk_flat_100m")
    for speed in (1.1, 0.71):
        truth = simulate(_at_pace(base, speed), ideal=True).truth
        rows.append((f"synthetic walk {speed} m/s", head_stats(truth, 5.0, 20.0)))
    print(
        f"{'':28s} {'m/s':>5s} {'stepHz':>5s} {'bob':>5s} {'pitch':>6s} {'roll':>6s} {'yaw-':>6s} "
        f"{'gait-band RMS deg':>17s} {'yaw rate RMS':>15s}"
    )
    print(
        f"{'':28s} {'':>5s} {'':>5s} {'cm pp':>5s} {'5-95%':>6s} {'5-95%':>6s} {'travel':>6s} "
        f"{'yaw, pitch, roll':>17s} {'<.7,.7-3,>3 Hz':>15s}"
    )
    for name, stats in rows:
        print(_row(name, stats))


if __name__ == "__main__":
    main()
