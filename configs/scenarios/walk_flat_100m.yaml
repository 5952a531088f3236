description: 100 m round a loop corridor on a flat floor, four turns, head bob and sway
plan: loop_corridor
seed: 6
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
      waypoints: [[31.0, 1.0], [31.0, 21.0], [1.0, 21.0], [1.0, 1.0], [3.0, 1.0]]
      stops: {1: 2.0}
      speed_m_s: 1.1
      pitch_down_deg: 12
