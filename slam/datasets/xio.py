"""The x-io Fusion example recording (xio_fusion/, MIT; x-io Technologies): 135 s of an
x-io IMU at about 100 Hz with jittery stamps, gyro in deg/s and accelerometer in g."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.datasets import data_file
from slam.walk import ImuSamples

FOLDER = "xio_fusion"
G = 9.80665


def read_imu(folder: str | Path | None = None) -> ImuSamples:
    data = np.loadtxt(data_file(folder, FOLDER, "sensor_data.csv"), delimiter=",", skiprows=1)
    return ImuSamples(data[:, 0] - data[0, 0], np.radians(data[:, 1:4]), data[:, 4:7] * G)
