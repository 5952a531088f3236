description: sweep_office with furniture in the room (about 5 % of rays on clutter) and 1 % outliers
plan: office
seed: 3
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02, outlier_rate: 0.01}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 1.0
  phases:
    - kind: sweep
      duration_s: 99
      axis: mixed
clutter:
  - {min: [2.8, 6.3, 0.0], max: [4.6, 6.7, 2.0]}   # bookshelf, a hand off the north wall
  - {min: [3.6, 2.2, 0.0], max: [4.8, 2.9, 0.75]}  # desk
  - {min: [0.3, 5.6, 0.0], max: [0.8, 6.1, 1.3]}   # filing cabinet
  - {min: [1.2, 5.0, 0.0], max: [1.6, 5.4, 1.1]}   # pile of boxes
