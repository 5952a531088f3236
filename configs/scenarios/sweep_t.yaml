description: Standing head sweeps at the junction of the T-shaped corridors (paper Fig. 9), 80 s
plan: t_shape
seed: 2
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 1.0
  phases:
    - kind: sweep
      duration_s: 79
      axis: mixed
