description: A 30 s head sweep in an office room, then a walk out of the door and down the corridor
plan: office
seed: 4
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 1.0
  phases:
    - kind: sweep
      duration_s: 30
      axis: mixed
    - kind: walk
      waypoints: [[3.95, 2.6], [3.95, 0.9], [11.0, 0.9]]
      stops: {1: 1.0}
      speed_m_s: 1.0
      pitch_down_deg: 35
