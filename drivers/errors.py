"""The one error type of the drivers: a device that cannot be used, and what to check."""

from __future__ import annotations

from slam.errors import HulidarError


class DeviceError(HulidarError):
    """A sensor that is missing, unreadable or not what the config says; the message names
    the device and its URL and says what to check."""
