"""The VQF test recording (vqf/, MIT; D. Laidig): 47 s of a myon IMU at 285.7 Hz, no truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.datasets import data_file
from slam.walk import ImuSamples

FOLDER = "vqf"


def read_imu(folder: str | Path | None = None) -> tuple[ImuSamples, float]:
    """The samples and the sampling rate (Hz)."""
    with np.load(data_file(folder, FOLDER, "imu_data.npz")) as d:
        rate = float(d["sampling_rate"])
        gyro, accel = d["gyr"].astype(np.float64), d["acc"].astype(np.float64)
    return ImuSamples(np.arange(len(gyro)) / rate, gyro, accel), rate
