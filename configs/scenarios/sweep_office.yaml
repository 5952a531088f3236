description: Standing head sweeps in a room of the office (paper Fig. 10), with a pillar and open doorways, 100 s
plan: office
seed: 3
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 1.0
  phases:
    - kind: sweep
      duration_s: 99
      axis: mixed
