# hulidar's defaults. A config file given with --config is laid over this one; sensor
# profiles are named by their file under configs/sensors/ (or given inline, optionally
# with `base: <name>` to start from a file).
topics:
  imu: /imu/data_raw
  lidar: /lidar/range
  mag: /imu/mag
  pressure: /imu/pressure
  tf_static: /tf_static
imu_profile: icm20948
lidar_profile: lidarlite_v3
mounting:                        # lidar relative to the IMU; /tf_static wins when present
  imu_frame: imu_link
  lidar_frame: lidar_link
  lidar_xyz: [0.10, 0.0, 0.03]   # on the front brim, ahead of the IMU
  lidar_rpy_deg: [0.0, 0.0, 0.0] # beam along the IMU's x axis
head:
  pivot_in_imu: [-0.12, 0.0, -0.15]  # neck pivot behind and below the IMU (prior)
  pivot_sigma_m: 0.05
smoother:
  batch_keyframe_hz: 25.0         # the batch smoother's; rays inside an interval are placed by the gyro
  max_iterations: 30
  association_rounds: 5           # sweep_willow seed 6 settles in the 5th
  robust_loss: huber
  robust_k: 2.0
  association_gate_m: 0.10
  stationary_gyro_rad_s: 0.02
  stationary_min_s: 0.5
paper:
  window_s: 0.5
  gradient_threshold_m: 0.02
  tilt_time_constant_s: 5.0      # gyro tilt pulled toward gravity with this time constant
  tilt_gate_m_s2: 0.5            # ... only while | |f| - g | is below this
  h2_highpass_hz: 0.05           # head height: double integral high-passed here (drift)
steps:                           # the virtual cane's step detector (slam/floor_profile.py)
  min_depression_deg: 5.0        # floor rays point at least this far below the horizontal
  min_drop_m: 0.5                # ... and hit at least this far below the beam origin
  max_riser_m: 0.3               # points higher than this over the running floor level: not floor
  max_heading_deg: 15.0          # ... and point within this of the direction of travel (not across a turn)
  bin_m: 0.02                    # footprints gathered in bins this long along the path
  min_segment_m: 0.10            # shortest floor segment
  min_segment_rays: 8            # fewest rays in a floor segment
  penalty_scale: 1.0             # penalty per change, in units of 3 log(n) (BIC, 3 parameters)
  min_step_m: 0.007              # smaller jumps are no step
  significance: 5.0              # a step's jump over its standard error
  slope_significance: 4.0        # a segment's slope is kept above this t value (ramps)
  outlier_sigmas: 4.0            # rays further off their segment's fit are dropped (risers)
  kink_m: 0.10                   # two fits that meet this near their boundary make a kink, no step
  max_slope: 0.15                # steeper segments are no floor (a riser's face, a wall ahead)
  label_radius_m: 0.15           # map points this near an edge are labelled as the step
devices:                         # for `hulidar record` / `hulidar calibrate`; none by default, e.g.
  lidar: null                    #   {driver: tfmini_plus, url: /dev/ttyUSB0, rate_hz: 500}
  imu: null                      #   {driver: icm20948, url: "i2c:1:0x68", magnetometer: true}
  barometer: null                #   {driver: bmp280, url: "i2c:1:0x77"}
imu_calibration:                 # written by `hulidar calibrate imu --write FILE`
  gyro_bias: [0.0, 0.0, 0.0]     # rad/s, subtracted by the recorder
  accel_offset: [0.0, 0.0, 0.0]  # m/s^2, subtracted by the recorder
  note: ""
walking:                         # the walking graph (slam/walk_graph.py)
  keyframe_hz: 20.0              # keyframes while walking
  prior_hz: 10.0                 # keyframes that carry the gait priors
  rounds: 3                      # solves on the segmented floor after the one on a flat floor
  speed_sigma_m_s: 0.15          # horizontal speed about the stretch's own pace
  side_sigma_m_s: 0.15           # sideways velocity (sway, small head turns)
  vertical_sigma_m_s: 0.3        # vertical velocity (the bob: the head's height varies slowly)
  head_height_sigma_m: 0.03      # the head's height over the floor under the wearer (the bob)
  level_sigma_deg: 0.1           # a level floor's normal about vertical
online:                          # `hulidar live` (slam/online/estimator.py)
  keyframe_hz: 50.0              # keyframes (on IMU samples)
  lag_s: 0.5                     # the fixed-lag smoother's window (NOTES-gtsam.md: 2 s costs 2-3x the update time)
  factorization: QR              # QR or CHOLESKY, the incremental solver's
  startup_s: 1.0                 # IMU gathered for gravity and the biases before the first keyframe
  imu_gap_s: 0.25                # longer without IMU is a silence: keyframes go on at lidar time (shorter: integrated across)
  discover_every_s: 0.5          # the rays on no plane are searched for new planes this often
  ray_delay_s: 0.1               # rays are tied to the planes (and frozen) this long after their keyframe
  finalise_after_s: 0.45         # a keyframe this old is final: its map points go out (inside the lag)
  pivot_confirm_s: 0.4           # a standing keyframe's pivot once the detector still says standing this long after (inside the lag)
  new_plane_sigma: [0.3, 0.3, 1.0]          # rad, rad, m: a new plane's weak prior (the batch's)
  found_point_sigma_m: 0.05      # a new wall from a level sweep's line holds the points that found it,
  found_points: 25               # ... each this far from it, worth this many at most (they are seconds old)
  returning_plane_sigma: [0.002, 0.002, 0.005]  # rad, rad, m: a retired plane seen again, at its last estimate
  bridge_rate_sigma: [2.0, 1.0]  # rad/s, m/s per s: the motion prior while the IMU is silent
  bridge_max_s: 0.3              # a longer IMU silence is not bridged: the orientation is found again
  reacquire_s: 1.0               # ... on the planes from this much of the samples after it
  level_sigma_deg: 0.1           # a level floor's normal about vertical, once its rays settle it (the batch: walking.*)
  gait_hz: 25.0                  # walking: keyframes that carry the gait priors (config.walking's sigmas)
  gait_vertical_sigma_m_s: 0.1   # walking: vertical velocity (online nothing later holds the drift)
  gait_turn_rate_rad_s: 0.5      # walking: a yaw rate over this is a turn, where the gait holds the
  gait_turn_hold_s: 1.0          # ... velocity at the pace and does not move the pace, till this long after
