description: Standing head sweeps in a real office (Willow Garage's map, walls by line extraction), 60 s
# The plan configs/plans/willow_office.json is derived from the BSD-licensed Willow Garage
# occupancy grid (turtlebot_apps, willow-2010-02-18-0.10.pgm) by tools/plan_from_willow.py;
# see configs/plans/README.md. The scenario itself needs no data folder.
plan: willow_office
seed: 12
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 1.0
  phases:
    - kind: sweep
      duration_s: 59
      axis: mixed
