"""BROAD trials (broad/, CC-BY-4.0; Laidig et al., Data 6(7), 2021): a myon aktos-t IMU
moved by hand at 285.7 Hz, with optical motion capture of its orientation.

``opt_quat`` is w, x, y, z, IMU to ENU, NaN while the markers are occluded; ``movement``
marks the samples of the trial's motion phase (the rest are still, at its ends).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
from numpy.typing import NDArray

from slam.datasets import data_file
from slam.walk import ImuSamples

F64 = NDArray[np.float64]
FOLDER = "broad"
TRIALS = (
    "03_undisturbed_slow_rotation_C",
    "07_undisturbed_fast_rotation_B",
    "30_disturbed_stationary_magnet_C",
)


@dataclass(frozen=True)
class BroadTrial:
    name: str
    imu: ImuSamples
    rate_hz: float
    quat_xyzw: F64  # (N, 4) optical orientation, ENU <- IMU; NaN rows while occluded
    movement: NDArray[np.bool_]


def read_trial(name: str, folder: str | Path | None = None) -> BroadTrial:
    path = data_file(folder, FOLDER, f"{name}.hdf5")
    with h5py.File(path, "r") as f:
        rate = float(f.attrs["sampling_rate"])
        gyro, accel = np.asarray(f["imu_gyr"]), np.asarray(f["imu_acc"])
        quat, movement = np.asarray(f["opt_quat"]), np.asarray(f["movement"], dtype=bool)
    t = np.arange(len(gyro)) / rate
    return BroadTrial(name, ImuSamples(t, gyro, accel), rate, quat[:, [1, 2, 3, 0]], movement)
