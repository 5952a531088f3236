description: Standing head sweeps in the U-shaped space for a long time (the online benchmark's memory run; tools/bench_online.py --long sets the duration)
plan: u_shape
seed: 7
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 1.0
  phases:
    - kind: sweep
      duration_s: 1799
      axis: mixed
