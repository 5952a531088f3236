"""A thin I2C layer over smbus2: device URLs, bus opening with errors a user can act on,
and register reads as separate or combined transfers.

URLs are ``i2c:<bus>:<address>``, e.g. ``i2c:1:0x62`` for ``/dev/i2c-1`` at 0x62. The bus
object is anything with smbus2's ``i2c_rdwr``, ``write_byte_data`` and ``read_byte_data``;
it comes from a ``BusFactory`` so that tests hand in emulated devices.
"""

from __future__ import annotations

import errno
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from smbus2 import SMBus, i2c_msg

from drivers.errors import DeviceError


class Bus(Protocol):
    def i2c_rdwr(self, *msgs: i2c_msg) -> None: ...
    def write_byte_data(
        self, i2c_addr: int, register: int, value: int, force: bool | None = None
    ) -> None: ...
    def read_byte_data(self, i2c_addr: int, register: int, force: bool | None = None) -> int: ...


BusFactory = Callable[[int], Bus]

_URL = re.compile(r"^i2c:(\d+):(0x[0-9a-fA-F]{1,2}|\d{1,3})$")

# errnos of an address nobody answers (NACK): EREMOTEIO on most adapters, ENXIO on some
_NACK = {errno.EREMOTEIO, errno.ENXIO, errno.EIO}


@dataclass(frozen=True)
class I2CAddress:
    bus: int
    address: int

    def __str__(self) -> str:
        return f"i2c:{self.bus}:0x{self.address:02x}"


def parse_url(url: str, default_address: int | None = None) -> I2CAddress:
    """``i2c:1:0x62`` (or ``i2c:1`` when the device has a fixed address)."""
    if default_address is not None and re.fullmatch(r"i2c:\d+", url):
        url = f"{url}:0x{default_address:02x}"
    m = _URL.match(url)
    if not m:
        raise DeviceError(
            f"{url!r} is not an I2C device URL: write it as i2c:<bus>:<address>, e.g. i2c:1:0x68"
        )
    address = int(m.group(2), 0)
    if not 0x03 <= address <= 0x77:
        raise DeviceError(f"{url}: 7-bit I2C addresses are 0x03..0x77, got 0x{address:02x}")
    return I2CAddress(int(m.group(1)), address)


def open_bus(bus: int, factory: BusFactory = SMBus) -> Bus:
    """``/dev/i2c-<bus>`` (or whatever ``factory`` makes of the number: tests hand in
    emulated buses), with the errors of opening it explained."""
    try:
        return factory(bus)
    except FileNotFoundError:
        raise DeviceError(
            f"no /dev/i2c-{bus}: check the bus number, and that I2C is enabled "
            "(Raspberry Pi: raspi-config > Interface Options > I2C; then `ls /dev/i2c-*`)"
        ) from None
    except PermissionError:
        raise DeviceError(
            f"permission denied on /dev/i2c-{bus}: add your user to the i2c group "
            "(`sudo usermod -aG i2c $USER`, then log in again)"
        ) from None


class I2CDevice:
    """One device on a bus: register reads and writes that name the device on failure."""

    def __init__(self, bus: Bus, where: I2CAddress, name: str) -> None:
        self.bus = bus
        self.where = where
        self.name = name

    def _fail(self, exc: OSError, doing: str) -> DeviceError:
        if exc.errno in _NACK:
            return DeviceError(
                f"{self.name} at {self.where}: no answer (NACK) while {doing}: check its wiring and power "
                f"and the address (`i2cdetect -y {self.where.bus}` lists the devices present)"
            )
        return DeviceError(f"{self.name} at {self.where}: I2C error while {doing} ({exc.strerror or exc})")

    def write(self, register: int, value: int) -> None:
        """One ``START addr reg data STOP`` transaction."""
        try:
            self.bus.write_byte_data(self.where.address, register, value)
        except OSError as exc:
            raise self._fail(exc, f"writing register 0x{register:02x}") from None

    def read_byte(self, register: int) -> int:
        try:
            return self.bus.read_byte_data(self.where.address, register)
        except OSError as exc:
            raise self._fail(exc, f"reading register 0x{register:02x}") from None

    def read(self, register: int, length: int) -> bytes:
        """A burst read with a repeated start (write register, read ``length`` bytes)."""
        wr = i2c_msg.write(self.where.address, [register])
        rd = i2c_msg.read(self.where.address, length)
        try:
            self.bus.i2c_rdwr(wr, rd)
        except OSError as exc:
            raise self._fail(exc, f"reading {length} bytes from 0x{register:02x}") from None
        return bytes(rd)

    def read_split(self, register: int, length: int, nack_ok: bool = False) -> bytes | None:
        """A burst read as two transactions, each ending in STOP, for devices that do not
        support repeated starts (the LIDAR-Lite). With ``nack_ok``, a device that does not
        answer (busy) gives None instead of an error."""
        wr = i2c_msg.write(self.where.address, [register])
        rd = i2c_msg.read(self.where.address, length)
        try:
            self.bus.i2c_rdwr(wr)
            self.bus.i2c_rdwr(rd)
        except OSError as exc:
            if nack_ok and exc.errno in _NACK:
                return None
            raise self._fail(exc, f"reading {length} bytes from 0x{register:02x}") from None
        return bytes(rd)


def check_id(device: I2CDevice, register: int, expected: dict[int, str]) -> str:
    """Read an ID register and return the chip name it identifies; a wrong ID is an error
    that says what was read and what was expected."""
    got = device.read_byte(register)
    if got in expected:
        return expected[got]
    want = " or ".join(f"0x{v:02x} ({n})" for v, n in expected.items())
    raise DeviceError(
        f"{device.name} at {device.where}: ID register 0x{register:02x} reads 0x{got:02x}, expected {want}: "
        "check the driver named in the config and the address"
    )
