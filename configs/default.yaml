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
  keyframe_hz: 50.0
  max_iterations: 30
  association_rounds: 4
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
devices:                         # for `hulidar record` / `hulidar calibrate`; none by default, e.g.
  lidar: null                    #   {driver: tfmini_plus, url: /dev/ttyUSB0, rate_hz: 500}
  imu: null                      #   {driver: icm20948, url: "i2c:1:0x68", magnetometer: true}
  barometer: null                #   {driver: bmp280, url: "i2c:1:0x77"}
imu_calibration:                 # written by `hulidar calibrate imu --write FILE`
  gyro_bias: [0.0, 0.0, 0.0]     # rad/s, subtracted by the recorder
  accel_offset: [0.0, 0.0, 0.0]  # m/s^2, subtracted by the recorder
  note: ""
