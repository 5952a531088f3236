"""Emulated sensors for the tests: byte-level models that the drivers talk to through the
same calls they make on hardware (a pseudo-terminal for the UART lidars, an
``smbus2.SMBus``-compatible bus of register models for the I2C devices), optionally fed
from a simulated Walk so that a recording can be checked against its source."""
