description: Standing head sweeps in the U-shaped space (paper Fig. 8), yaw and pitch mixed, 90 s
plan: u_shape
seed: 1
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 1.0
  phases:
    - kind: sweep
      duration_s: 89
      axis: mixed
