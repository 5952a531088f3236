description: Standing before a stair of two 15 cm steps down, sweeping the head up and down (paper Fig. 14), 40 s
plan: stair_down
start: {x: 4.6, y: 0.8, yaw_deg: 0.0}
seed: 10
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 1.0
  phases:
    - kind: sweep
      duration_s: 39
      axis: pitch
      elevation_deg: [-65.0, 10.0]
      pitch_yaw_deg: [-10.0, 10.0]
