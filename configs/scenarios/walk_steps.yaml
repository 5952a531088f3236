description: Walking the step corridor (steps up and down of 1, 1.5, 2, 2.5, 5 and 10 cm) at 1.1 m/s, beam at the floor
plan: step_corridor
seed: 5
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02}
  mounting: {lidar_rpy_deg: [0.0, 25.0, 0.0]}   # lidar pitched down on the brim
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 1.0
  phases:
    - kind: walk
      waypoints: [[42.5, 1.0]]
      speed_m_s: 1.1
      bob_m: 0.04
      pitch_down_deg: 12   # with the 25 deg mounting: the beam 37 deg down, ~2.3 m ahead
