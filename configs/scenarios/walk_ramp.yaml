description: Walking up a 5 % ramp between two flat floors (a slope, not a step)
plan: ramp
seed: 9
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02}
  mounting: {lidar_rpy_deg: [0.0, 25.0, 0.0]}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 1.0
  phases:
    - kind: walk
      waypoints: [[28.0, 1.0]]
      speed_m_s: 1.1
      pitch_down_deg: 12
