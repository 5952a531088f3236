# InvenSense MPU-9255 (MPU-9250 register map; Waveshare 10-DOF IMU (B)/(C)),
# PS-MPU-9250A-01 pp. 8-9 and SENSORS.md. Bias random walks: not in the datasheet; within
# what real consumer IMUs show (gyro 3e-6..2.5e-5 rad/s^2/rtHz, Allan bound up to 7.7e-5;
# accelerometer 3e-5..7e-4 m/s^3/rtHz: tools/check_real_imu.py, docs/real_data.md), kept.
name: MPU-9255
rate_hz: 500.0                   # 1 kHz / (1 + SMPLRT_DIV=1), DLPF on
gyro_range_dps: 500.0
accel_range_g: 4.0
gyro_noise_density: 1.745e-4     # 0.01 dps/sqrt(Hz) [S27]
accel_noise_density: 2.942e-3    # 300 ug/sqrt(Hz) [S27]
gyro_bias_random_walk: 4.0e-5
accel_bias_random_walk: 6.0e-4
gyro_bias_initial: 0.0873        # +-5 dps initial ZRO [S27]
accel_bias_initial: 0.588        # +-60 mg X/Y [S27]
gyro_scale_error: 0.01
accel_scale_error: 0.01
timestamp_jitter_s: 2.0e-4
gyro_lsb: 2.6646e-4              # 65.5 LSB/dps at +-500 dps
accel_lsb: 1.19710e-3            # 8192 LSB/g at +-4 g
