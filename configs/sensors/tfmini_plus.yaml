# Benewake TFmini Plus on UART 115200 8N1 (SENSORS.md section 2).
name: Benewake TFmini Plus
rate_hz: 1000.0                  # 1-1000 Hz, default 100 [S12]
min_range: 0.1                   # blind zone 0-10 cm [S12]
max_range: 12.0                  # 90 % reflectivity [S12]
sigma: 0.025                     # +-5 cm (0.1-5 m) [S12]
sigma_per_m: 0.005               # +-1 % (5-12 m) [S12]
resolution: 0.01                 # 9-byte cm format
field_of_view: 0.0628            # 3.6 deg [S12]
max_incidence_deg: 75.0
dropout_rate: 0.005
outlier_rate: 0.002
