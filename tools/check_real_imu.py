"""Real IMUs against the bundled profiles, and the start-up and gyro integration on BROAD.

    .venv/bin/python tools/check_real_imu.py [--data DIR] [--json FILE]

(a) Noise: the still stretches (slam.stationary) of the VQF, x-io and BROAD recordings,
    their Allan deviation pooled over stretches (slam.allan): the white noise density N
    on the -1/2 slope (0.1-1 s), the bias instability, the largest rate random walk K
    the deviation allows, and the K that explains the bias's change from the first still
    stretch to the last; the bundled profiles (configs/sensors/) beside them.
(b) BROAD, with optical truth: slam.init's start-up from the still start (gyro bias,
    gravity's tilt against the optical one), then the gyro integrated over windows of
    2-60 s in the motion phase against the optical rotation (slam.orientation_check),
    raw, less the start-up bias, and with the optical clock's lag fitted as well.
Needs the real-data folder (HULIDAR_DATA, docs/real_data.md).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from slam.allan import still_noise
from slam.config import load_config
from slam.datasets import broad, data_dir, vqf, xio
from slam.init import start_up
from slam.orientation_check import best_lag_s, delayed, tilt_error_deg, window_errors_deg
from slam.walk import ImuSamples

G = 9.80665
WINDOWS_S = (2.0, 5.0, 10.0, 30.0, 60.0)
PROFILES = ("icm20948", "mpu9255")


def recordings(folder: Path) -> list[tuple[str, ImuSamples]]:
    out = [("vqf", vqf.read_imu(folder)[0]), ("x-io", xio.read_imu(folder))]
    out += [(f"broad {name[:2]}", broad.read_trial(name, folder).imu) for name in broad.TRIALS]
    return out


def print_noise(rows: dict[str, dict[str, float]]) -> None:
    print("(a) noise of the still stretches (Allan deviation; K bound: the largest the deviation allows)")
    head = (
        f"{'recording':14s} {'still s':>8s} {'gyro N':>9s} {'gyro BI':>8s} {'gyro K<=':>9s} "
        f"{'gyro K drift':>12s} {'acc N':>7s} {'acc BI':>7s} {'acc K<=':>8s} {'acc K drift':>11s}"
    )
    print(head)
    print(
        f"{'':14s} {'':>8s} {'mdps/rtHz':>9s} {'deg/h':>8s} {'rad/s2/rtHz':>9s} {'rad/s2/rtHz':>12s} "
        f"{'ug/rtHz':>7s} {'mg':>7s} {'m/s3/rtHz':>8s} {'m/s3/rtHz':>11s}"
    )
    for name, f in rows.items():
        print(
            f"{name:14s} {f['still_s']:8.1f} {np.degrees(f['gyro_density']) * 1e3:9.2f} "
            f"{np.degrees(f['gyro_instability']) * 3600:8.2f} {f['gyro_walk_bound']:9.2e} "
            f"{f['gyro_walk_drift']:12.2e} {f['accel_density'] / G * 1e6:7.0f} "
            f"{f['accel_instability'] / G * 1e3:7.3f} {f['accel_walk_bound']:8.2e} "
            f"{f['accel_walk_drift']:11.2e}"
        )
    for name in PROFILES:
        p = load_config(overrides={"imu_profile": name}).imu_profile
        print(
            f"{'profile ' + name:14s} {'':>8s} {np.degrees(p.gyro_noise_density) * 1e3:9.2f} {'':>8s} "
            f"{p.gyro_bias_random_walk:9.2e} {'':>12s} {p.accel_noise_density / G * 1e6:7.0f} {'':>7s} "
            f"{p.accel_bias_random_walk:8.2e}"
        )


def broad_figures(folder: Path) -> dict[str, dict[str, object]]:
    config = load_config()
    out: dict[str, dict[str, object]] = {}
    for name in broad.TRIALS:
        trial = broad.read_trial(name, folder)
        imu = trial.imu
        su = start_up(imu, config)
        assert su.still is not None, f"{name}: no still start"
        in_still = (imu.t >= su.still[0]) & (imu.t <= su.still[1])
        first = int(np.flatnonzero(in_still & np.isfinite(trial.quat_xyzw).all(axis=1))[0])
        dt = 1.0 / trial.rate_hz
        lag, _ = best_lag_s(
            imu.t, imu.gyro, su.gyro_bias, trial.quat_xyzw, trial.movement, np.arange(-10, 31) * 0.1 * dt
        )
        lagged = delayed(imu.t, trial.quat_xyzw, lag)
        windows = {}
        for w in WINDOWS_S:
            errs = [
                window_errors_deg(imu.t, imu.gyro, bias, ref, trial.movement, w)
                for bias, ref in (
                    (np.zeros(3), trial.quat_xyzw),
                    (su.gyro_bias, trial.quat_xyzw),
                    (su.gyro_bias, lagged),
                )
            ]
            windows[f"{w:g}"] = {
                "n": len(errs[0]),
                "raw_median_deg": float(np.median(errs[0])) if len(errs[0]) else float("nan"),
                "bias_median_deg": float(np.median(errs[1])) if len(errs[1]) else float("nan"),
                "bias_lag_median_deg": float(np.median(errs[2])) if len(errs[2]) else float("nan"),
                "bias_lag_p95_deg": float(np.percentile(errs[2], 95)) if len(errs[2]) else float("nan"),
            }
        whole = window_errors_deg(imu.t, imu.gyro, np.zeros(3), trial.quat_xyzw, np.ones(len(imu), bool), 2.0)
        out[name] = {
            "still_s": list(su.still),
            "gyro_bias_dps": np.degrees(su.gyro_bias).round(4).tolist(),
            "tilt_error_deg": tilt_error_deg(su.rotation, trial.quat_xyzw[first]),
            "accel_bias_along_gravity_m_s2": float(np.linalg.norm(su.accel_bias)),
            "optical_lag_ms": lag * 1e3,
            "whole_trial_raw_2s_median_deg": float(np.median(whole)),
            "windows": windows,
        }
    return out


def print_broad(rows: dict[str, dict[str, object]]) -> None:
    print("\n(b) BROAD: start-up (slam.init) from the still start, against the optical orientation")
    print(
        f"{'trial':32s} {'still s':>8s} {'gyro bias dps':>26s} {'tilt err deg':>12s} "
        f"{'|f|-g m/s2':>10s} {'lag ms':>7s}"
    )
    for name, r in rows.items():
        bias = ", ".join(f"{v:+.3f}" for v in r["gyro_bias_dps"])  # type: ignore[union-attr]
        still = r["still_s"]
        print(
            f"{name:32s} {still[1] - still[0]:8.1f} {bias:>26s} {r['tilt_error_deg']:12.3f} "  # type: ignore[index]
            f"{r['accel_bias_along_gravity_m_s2']:10.4f} {r['optical_lag_ms']:7.2f}"
        )
    print("\n    gyro integrated over windows in the motion phase vs optical: median error (deg)")
    print(f"{'trial':32s} {'window s':>8s} {'n':>5s} {'raw':>6s} {'-bias':>6s} {'-bias,lag':>9s} {'p95':>6s}")
    for name, r in rows.items():
        for w, e in r["windows"].items():  # type: ignore[union-attr]
            print(
                f"{name:32s} {w:>8s} {e['n']:5d} {e['raw_median_deg']:6.2f} {e['bias_median_deg']:6.2f} "
                f"{e['bias_lag_median_deg']:9.2f} {e['bias_lag_p95_deg']:6.2f}"
            )
        print(f"{'':32s} whole trial, raw, 2 s windows: median {r['whole_trial_raw_2s_median_deg']:.2f} deg")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="the real-data folder (default: HULIDAR_DATA)")
    parser.add_argument("--json", type=Path, help="write every figure here")
    args = parser.parse_args()
    folder = data_dir(args.data)
    noise = {name: still_noise(imu) for name, imu in recordings(folder)}
    print_noise(noise)
    trials = broad_figures(folder)
    print_broad(trials)
    if args.json:
        args.json.write_text(json.dumps({"noise": noise, "broad": trials}, indent=1) + "\n")


if __name__ == "__main__":
    main()
