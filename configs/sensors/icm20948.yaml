# TDK InvenSense ICM-20948 (Waveshare 10-DOF IMU (D)), DS-000189 v1.3 and SENSORS.md.
# Densities are continuous-time. Bias random walks are not in the datasheet. Measured on
# real consumer IMUs (tools/check_real_imu.py, docs/real_data.md): the bias's change
# between still stretches minutes apart gives 3e-6 (myon, BROAD/VQF) to 2.5e-5 (x-io, gyro
# noise 16.6 mdps/rtHz like this chip's 15) rad/s^2/rtHz, and the x-io's Allan deviation
# allows at most 7.7e-5; the accelerometer's drift along gravity 3e-5 to 7e-4 m/s^3/rtHz.
# The values below sit at the noisy end of that: kept, as conservative priors.
name: ICM-20948
rate_hz: 375.0                   # 1125 Hz / (1 + GYRO_SMPLRT_DIV=2)
gyro_range_dps: 500.0
accel_range_g: 4.0
gyro_noise_density: 2.618e-4     # 0.015 dps/sqrt(Hz) [S29]
accel_noise_density: 2.256e-3    # 230 ug/sqrt(Hz) [S28]
gyro_bias_random_walk: 3.0e-5    # rad/s^2/sqrt(Hz), real consumer IMUs: 3e-6..2.5e-5
accel_bias_random_walk: 5.0e-4   # m/s^3/sqrt(Hz), real consumer IMUs: 3e-5..7e-4
gyro_bias_initial: 0.0873        # +-5 dps zero-rate output [S29]
accel_bias_initial: 0.245        # +-25 mg component [S28]
gyro_scale_error: 0.005
accel_scale_error: 0.005
timestamp_jitter_s: 2.0e-4
gyro_lsb: 2.6646e-4              # 65.5 LSB/dps at +-500 dps, in rad/s
accel_lsb: 1.19710e-3            # 8192 LSB/g at +-4 g, in m/s^2
