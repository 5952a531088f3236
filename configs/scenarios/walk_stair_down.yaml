description: Walking down a stair of two 15 cm steps, pausing at the top
plan: stair_down
seed: 8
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
      waypoints: [[4.8, 0.8], [12.0, 0.8]]
      stops: {0: 1.5}
      speed_m_s: 0.9
      pitch_down_deg: 15
