"""What the InvenSense IMUs (MPU-9255, ICM-20948) and their AKM magnetometers share:
full-scale settings, scaling to SI, the magnetometer axes (SENSORS.md section 3)."""

from __future__ import annotations

import math

import numpy as np

from drivers.errors import DeviceError

G = 9.80665
DEG = math.pi / 180.0

# full-scale range -> (FS_SEL bits, LSB per unit) [S27][S28]
GYRO_FS: dict[int, tuple[int, float]] = {250: (0, 131.0), 500: (1, 65.5), 1000: (2, 32.8), 2000: (3, 16.4)}
ACCEL_FS: dict[int, tuple[int, float]] = {2: (0, 16384.0), 4: (1, 8192.0), 8: (2, 4096.0), 16: (3, 2048.0)}
MAG_T_PER_LSB = 0.15e-6  # 0.15 uT/LSB, 16-bit output

# The magnetometer dies are mounted in other axes than the accel/gyro die; these take
# magnetometer-frame vectors into the IMU frame (REP-145: one frame for all the data).
AK09916_TO_IMU = np.diag([1.0, -1.0, -1.0])  # ICM-20948: Y and Z negated [S20]
AK8963_TO_IMU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # x<->y, z negated [S23]


def full_scale(device: str, gyro_dps: float, accel_g: float) -> tuple[int, float, int, float]:
    """(gyro FS bits, rad/s per LSB, accel FS bits, m/s^2 per LSB) for the named ranges."""
    if int(gyro_dps) not in GYRO_FS or int(accel_g) not in ACCEL_FS:
        raise DeviceError(
            f"{device}: ranges gyro {gyro_dps:g} dps / accel {accel_g:g} g are not available: "
            f"use gyro {sorted(GYRO_FS)} dps and accel {sorted(ACCEL_FS)} g"
        )
    gbits, gsens = GYRO_FS[int(gyro_dps)]
    abits, asens = ACCEL_FS[int(accel_g)]
    return gbits, DEG / gsens, abits, G / asens


def temperature_c(raw: int) -> float:
    """Die temperature: raw/333.87 + 21 degC [S27]."""
    return raw / 333.87 + 21.0
