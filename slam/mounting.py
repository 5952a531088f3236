"""The lidar's mounting on the IMU as the config states it (before a bag's /tf_static)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from slam.config import Config
from slam.walk import Calibration


def calibration_from_config(config: Config) -> Calibration:
    """Calibration from ``config.mounting`` (REP-103 roll-pitch-yaw, fixed axes) and the
    lidar profile's range limits; readers replace parts of it with what a recording says."""
    m = config.mounting
    quat = Rotation.from_euler("xyz", m.lidar_rpy_deg, degrees=True).as_quat()
    return Calibration(
        imu_frame=m.imu_frame,
        lidar_frame=m.lidar_frame,
        lidar_translation=np.array(m.lidar_xyz, dtype=np.float64),
        lidar_quaternion=np.asarray(quat, dtype=np.float64),
        min_range=config.lidar_profile.min_range,
        max_range=config.lidar_profile.max_range,
        field_of_view=config.lidar_profile.field_of_view,
        source="config",
    )
