description: A real head's walk replayed (Project Aria glasses, 7.7 m in 11.4 s, looking about, crouching at the end) in its room; needs the real-data folder (HULIDAR_DATA)
# The motion is the closed-loop trajectory of aria_mps_sample/ (Apache-2.0), read from the
# real-data folder at simulation time; the plan (configs/plans/aria_room.json) is the
# room's rectangle from the same sample's points (tools/plan_from_aria.py).
plan: aria_room
seed: 8
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02}
  mounting: {lidar_rpy_deg: [0.0, 25.0, 0.0]}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  imu_height_m: 1.488           # the glasses over the room's floor (tools/plan_from_aria.py)
  still_s: 1.0
  phases:
    - kind: replay
      recording: aria
      pitch_down_deg: 12
