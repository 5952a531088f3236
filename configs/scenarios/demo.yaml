description: The quick demo, a 35 s head sweep of the U-shaped space (what `hulidar demo` runs)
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
      duration_s: 34
      axis: mixed
