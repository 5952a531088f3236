"""Device drivers: hardware and byte formats in, timestamped SI samples out.

Nothing here knows about estimation. Each driver module covers one device family over
``smbus2`` (I2C) or ``pyserial`` (UART) and yields the sample types of ``drivers.samples``.
"""
