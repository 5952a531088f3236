# Garmin LIDAR-Lite v3 on I2C 0x62 (SENSORS.md section 1).
name: Garmin LIDAR-Lite v3
rate_hz: 500.0                   # 500 Hz max repetition rate [S8]
min_range: 0.05
max_range: 40.0                  # 70 % reflective target [S8]
sigma: 0.02                      # +-2.5 cm typical below 5 m [S8]
sigma_per_m: 0.0015              # grows to +-10 cm beyond 5 m [S8]
resolution: 0.01                 # 1 cm, FULL_DELAY in cm [S1]
field_of_view: 0.008             # 8 mrad divergence [S8]
max_incidence_deg: 80.0
dropout_rate: 0.002
outlier_rate: 0.001
